"""Benchmark: a 200 x 200 operating map plus the envelopes of 20 current densities.

Prints operating points per second of the field-weakening solver (bracketed roots, CasADi derivatives) next to a plain numpy grid search
(minimum current over a 400 x 400 grid of the current disc for each point), run in the same
process on a sample of the same points. Run: python benchmarks/bench_maps.py
"""

from __future__ import annotations

import time
from pathlib import Path

import numpy as np

from motor_design.field_weakening import envelope, operating_points
from motor_design.pipeline import dq_machine_from_params
from motor_design.spec import load_spec

ROOT = Path(__file__).resolve().parents[1]


def grid_search(m, speed, torque, n=400):
    """Baseline: for each point, the smallest current on an n x n grid of the disc that gives
    the torque (within half a grid step of torque) and meets the voltage limit."""
    i_d = np.linspace(-m.i_max, m.i_max, n)[:, None]
    i_q = np.linspace(-m.i_max, m.i_max, n)[None, :]
    T = 1.5 * m.pole_pairs * (m.psi_m * i_q + (m.L_d - m.L_q) * i_d * i_q)
    cur = np.hypot(i_d, i_q)
    tol = 1.5 * m.pole_pairs * m.psi_m * (2 * m.i_max / n)
    out = np.empty(len(speed))
    for k, (w, t) in enumerate(zip(speed, torque)):
        we = m.pole_pairs * w
        v2 = (m.R_s * i_d - we * m.L_q * i_q) ** 2 + (m.R_s * i_q + we * (m.L_d * i_d + m.psi_m)) ** 2
        ok = (np.abs(T - t) <= tol) & (v2 <= m.V_max**2) & (cur <= m.i_max)
        out[k] = cur[ok].min() if ok.any() else np.nan
    return out


def main():
    spec, _ = load_spec(ROOT / "examples" / "seed_table_3_10.yaml")
    m = dq_machine_from_params(spec)
    speed = np.linspace(0, m.speed_max, 200)
    torque = np.linspace(-93, 93, 200)
    currents = m.i_max * np.linspace(0.025, 1.0, 20)
    W, T = np.meshgrid(speed, torque, indexing="ij")
    S, I = np.meshgrid(speed, currents)

    t0 = time.perf_counter()
    operating_points(m, W[:2], T[:2])  # builds and caches the kernels (first call)
    envelope(m, S[:2], I[:2])
    t_build = time.perf_counter() - t0

    runs = []
    for _ in range(3):
        t0 = time.perf_counter()
        op = operating_points(m, W, T)
        e1 = envelope(m, S, I, sign=1)
        e2 = envelope(m, S, I, sign=-1)
        runs.append(time.perf_counter() - t0)
    n_points = W.size + S.size * 2
    best = min(runs)
    rate = n_points / best

    rng = np.random.default_rng(0)
    sample = rng.choice(W.size, 200, replace=False)
    t0 = time.perf_counter()
    ref = grid_search(m, W.ravel()[sample], T.ravel()[sample])
    t_ref = time.perf_counter() - t0
    rate_ref = len(sample) / t_ref
    both = np.isfinite(ref) & op.feasible.ravel()[sample]
    err = np.nanmax(np.abs(op.current.ravel()[sample][both] - ref[both]) / m.i_max)

    print(f"points: {W.size} map + {2 * S.size} envelope = {n_points}")
    print(f"kernel build (first call): {t_build:.3f} s")
    print(f"field-weakening solver: {best:.3f} s  ->  {rate:,.0f} points/s (best of {len(runs)})")
    print(f"numpy grid search (400 x 400 disc), {len(sample)} points: {t_ref:.3f} s  ->  {rate_ref:,.0f} points/s")
    print(f"ratio: {rate / rate_ref:,.0f} x faster; grid-search current differs by at most {err:.2%} of i_max")
    print(f"envelope points feasible: {np.mean(e1.mode > 0):.1%} motoring, {np.mean(e2.mode > 0):.1%} generating")


if __name__ == "__main__":
    main()
