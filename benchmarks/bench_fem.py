"""Benchmark: the finite-element check of the seed machine on the shipped mesh.

One nonlinear static solve of the sector (no load, warm caches) next to a linear solve of the
same mesh (one factorisation: the baseline, in the same process), the flux-linkage maps
(11 x 11 currents, 2 rotor positions each, on the machine's cores up to 4) and the cogging
curve (24 positions). Exits 1 when a solve takes 1 s or more, or the maps 2 minutes or more
(issue 17's targets on 2 cores). Run: python benchmarks/bench_fem.py
"""

from __future__ import annotations

import dataclasses
import os
import sys
import time
from pathlib import Path

import numpy as np

from motor_design.fem.magnetostatics import solve, steel_curve
from motor_design.fem.mesh import sector_mesh
from motor_design.fem.study import FEMSettings, _band_segments, _Machine, _map_row, _problem, _whole_steps
from motor_design.pipeline import run_design
from motor_design.spec import load_spec

ROOT = Path(__file__).resolve().parents[1]


def main() -> int:
    spec, _ = load_spec(ROOT / "examples" / "seed_48V.yaml")
    res = run_design(spec, stop_after="geometry")
    g, lay, e = res.geometry, res.layout, res.parameters
    st = FEMSettings()
    t0 = time.perf_counter()
    mesh = sector_mesh(g, gap_layers=st.gap_layers, n_band=_band_segments(g, lay, st))
    t_mesh = time.perf_counter() - t0
    problem = _problem(res.sizing_inputs.magnet, 20.0, steel_curve(spec.motor.steel_material(), res.sizing_inputs.stacking_factor))
    linear = dataclasses.replace(problem, curve=None, mu_iron=1e4)
    solve(mesh, problem)  # warm: the B-H table
    t0 = time.perf_counter()
    for _ in range(3):
        solve(mesh, linear)
    t_lin = (time.perf_counter() - t0) / 3
    t0 = time.perf_counter()
    for _ in range(3):
        sol = solve(mesh, problem)
    t_nl = (time.perf_counter() - t0) / 3
    m = _Machine(mesh, problem, lay, e.turns_per_coil, e.parallel_paths, np.radians(-60.0))
    t0 = time.perf_counter()
    pos = _whole_steps(mesh, 2 * np.pi / (g.poles * g.slots // np.gcd(g.poles, g.slots)), 24)
    a0 = None
    for k in pos:
        s, _, _ = m.solve(int(k), a0=a0)
        a0 = s.A
    t_cog = time.perf_counter() - t0
    from concurrent.futures import ProcessPoolExecutor

    workers = min(os.cpu_count() or 1, 4)
    i_d = np.linspace(-e.i_max, 0.0, 11)
    i_q = np.linspace(-e.i_max, e.i_max, 11)
    mpos = [int(k) for k in _whole_steps(mesh, 2 * np.pi / lay.pole_pairs / 6, st.map_positions)]
    t0 = time.perf_counter()
    with ProcessPoolExecutor(workers) as ex:
        list(ex.map(_map_row, [(m, mpos, float(d), i_q) for d in i_d]))
    t_maps = time.perf_counter() - t0
    print(f"mesh: {mesh.triangles.shape[1]} triangles, {mesh.points.shape[1]} nodes, built in {t_mesh:.2f} s")
    print(f"linear solve (baseline):  {t_lin:.3f} s")
    print(f"nonlinear solve:          {t_nl:.3f} s  ({t_nl / t_lin:.1f} x the linear, {sol.iterations} Newton steps)")
    print(f"cogging, 24 positions:    {t_cog:.1f} s  ({t_cog / 24 / t_lin:.1f} x a linear solve each, warm-started)")
    print(f"flux maps 11 x 11 x {len(mpos)}: {t_maps:.1f} s on {workers} processes "
          f"({t_maps * workers / (121 * len(mpos)) / t_lin:.1f} x a linear solve per point and core)")  # fmt: skip
    ok = t_nl < 1.0 and t_maps < 120.0
    if not ok:
        print("target missed: a solve under 1 s and the maps under 2 minutes (issue 17)")
    return 0 if ok else 1


if __name__ == "__main__":
    sys.exit(main())
