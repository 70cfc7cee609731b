"""A 2D finite-element check of the analytic machine (issue 17): the sector's mesh
(:mod:`.mesh`), nonlinear magnetostatics in A_z (:mod:`.magnetostatics`) and what a motor
engineer reads from it (flux linkage, torque)."""
