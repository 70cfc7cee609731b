"""Benchmark: dynamic programming of the energy management (issue 18).

Ours: the DP on the WLTC class 3b at a 1 s step, SoC grid 20-90 % at 0.1 % (701 points, the
command's default) and at 0.05 % (the grid-convergence check: the fuel must change by less
than 0.5 %), 3 engine states, 18 controls, every stage a step of the forward kernel; and the
ECMS tuning (three rounds of 12 equivalence factors in one batch each). Issue 18's target: the
DP at the converged grid under 60 s on 2 cores; the script exits 1 if it is missed or the grid
has not converged.

Baseline in the same process: one forward run of the Simple Hybrid on the same trace (what
the DP evaluates about 3.8e7 times), so the ratio says how many forward runs a DP costs.

Run: python benchmarks/bench_optimal.py
"""

from __future__ import annotations

import time
from pathlib import Path

import numpy as np

from p4base.cycles import load_cycle
from vehicle.model import simulate
from vehicle.optimal.dp import reference_states, solve
from vehicle.optimal.study import SOC_RANGE, SOC_TOLERANCE, tune_ecms
from vehicle.run import resample
from vehicle.spec import build_configs, build_plant, load_vehicle_spec

ROOT = Path(__file__).resolve().parents[1]


def main():
    spec = load_vehicle_spec(ROOT / "examples" / "vehicle" / "c_suv_p4.yaml")
    plant = build_plant(spec)
    v = resample(load_cycle("wltc_class3b"), 1.0, 1)[1]
    sh = build_configs(spec, 1, strategy="simple_hybrid")
    pres = build_configs(spec, 1, strategy="prescribed")
    states = reference_states(plant, sh, v, None, 1.0)
    solve(plant, pres, v[:20], None, 1.0, np.linspace(0.5, 0.7, 11), states=(states[0][:20], states[1][:19]))  # compile
    simulate(plant, sh, v, dt=1.0)
    t0 = time.perf_counter()
    for _ in range(20):
        simulate(plant, sh, v, dt=1.0)
    base = (time.perf_counter() - t0) / 20
    print(f"baseline: one forward run of the Simple Hybrid on the WLTC at 1 s: {base * 1e3:.2f} ms")
    fuel, took = {}, {}
    for step in (0.001, 0.0005):
        grid = np.linspace(SOC_RANGE[0], SOC_RANGE[1], int(round((SOC_RANGE[1] - SOC_RANGE[0]) / step)) + 1)
        t0 = time.perf_counter()
        dp = solve(plant, pres, v, None, 1.0, grid, tolerance=SOC_TOLERANCE, states=states)
        took[step] = t = time.perf_counter() - t0
        fuel[step] = dp.fuel
        print(f"DP, SoC step {step:g} ({grid.size} points): {t:.1f} s ({t / base:.0f} forward runs), fuel {dp.fuel * 1e3:.2f} g")
    rel = fuel[0.001] / fuel[0.0005] - 1
    ok = abs(rel) < 0.005 and took[0.001] < 60.0
    print(f"grid convergence at 0.1 %: {100 * rel:+.3f} % (limit 0.5 %); DP at 0.1 %: {took[0.001]:.1f} s (target 60 s): "
          + ("met" if ok else "MISSED"))
    t0 = time.perf_counter()
    s0, err = tune_ecms(plant, spec, v, None, 1.0)
    t = time.perf_counter() - t0
    print(f"ECMS tuning (36 runs in 3 batches): {t:.2f} s ({t / base:.0f} forward runs), s0 = {s0:.3f}, SoC error {err:+.4f}")
    return 0 if ok else 1


if __name__ == "__main__":
    raise SystemExit(main())
