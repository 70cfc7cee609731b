"""Optimal energy management on a known cycle (issue 18): dynamic programming on the forward
model's own step (:mod:`vehicle.optimal.dp`), ECMS tuned for charge sustenance, and the
comparison with the rules (:mod:`vehicle.optimal.study`)."""
