"""Benchmark: the flux-map field weakening against the linear dq solver, same process.

The seed Table 3.10 machine (examples/seed_table_3_10.yaml) as a linear dq machine and as the
flux-map machine of its own tables (25 x 49 points; the splines reproduce linear tables
exactly, so both give the same maps): a 201 x 201 operating map plus the envelopes of 13 current
densities, both signs. Prints the times, their ratio and the largest difference of current
and torque (which should be rounding). Exits 1 when the flux-map map takes over 20 s.
Run: python benchmarks/bench_flux_map.py
"""

from __future__ import annotations

import sys
import time
from pathlib import Path

import numpy as np

from motor_design import field_weakening as fw
from motor_design import flux_map as fm
from motor_design.pipeline import dq_machine_from_params
from motor_design.spec import load_spec

ROOT = Path(__file__).resolve().parents[1]
TARGET_S = 20.0


def run(env, ops, m, W, T, S, I):
    t0 = time.perf_counter()
    op = ops(m, W, T)
    e1, e2 = env(m, S, I, sign=1), env(m, S, I, sign=-1)
    return time.perf_counter() - t0, op, e1, e2


def main() -> int:
    spec, _ = load_spec(ROOT / "examples" / "seed_table_3_10.yaml")
    m = dq_machine_from_params(spec)
    f = fm.flux_map_from_dq(m, positive_d=0.2)
    speed = np.linspace(0, m.speed_max, 201)
    top = float(np.max(fw.envelope(m, speed).torque))
    W, T = np.meshgrid(speed, np.linspace(-top, top, 201), indexing="ij")
    S, I = np.meshgrid(speed, m.i_max * np.linspace(0.04, 1.0, 13))
    run(fw.envelope, fw.operating_points, m, W[:2], T[:2], S[:2], I[:2])  # kernels built (first call)
    t0 = time.perf_counter()
    run(fm.envelope, fm.operating_points, f, W[:2], T[:2], S[:2], I[:2])
    t_build = time.perf_counter() - t0
    t_lin, a, ea, _ = min((run(fw.envelope, fw.operating_points, m, W, T, S, I) for _ in range(3)), key=lambda r: r[0])
    f2 = fm.flux_map_from_dq(m, positive_d=0.2)  # a fresh machine: no samples kept from the warm-up
    t_fm, b, eb, _ = run(fm.envelope, fm.operating_points, f2, W, T, S, I)
    ok = a.feasible & b.feasible
    n = W.size + 2 * S.size
    print(f"points: {W.size} map + {2 * S.size} envelope = {n}")
    print(f"linear dq solver:  {t_lin:.3f} s ({n / t_lin:,.0f} points/s, best of 3)")
    print(f"flux-map solver:   {t_fm:.3f} s ({n / t_fm:,.0f} points/s; its CasADi kernel built once before: {t_build:.2f} s)")
    print(f"ratio: the flux-map solver takes {t_fm / t_lin:.0f} x the linear one")
    print(f"feasibility differs at {int(np.sum(a.feasible != b.feasible))} points; current differs by at most "
          f"{np.max(np.abs(a.current[ok] - b.current[ok])) / m.i_max:.1e} of i_max, envelope by "
          f"{np.nanmax(np.abs(ea.torque - eb.torque)) / top:.1e} of the peak torque")  # fmt: skip
    if t_fm > TARGET_S:
        print(f"FAIL: flux-map map {t_fm:.1f} s > target {TARGET_S:.0f} s")
        return 1
    return 0


if __name__ == "__main__":
    sys.exit(main())
