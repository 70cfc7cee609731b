"""The finite-element check of a designed machine: what the field solution says beside what
the analytic pipeline uses (issue 17).

- **No load** over one electrical period: the phases' flux linkage, its fundamental (psi_m,
  and the electrical angle of phase A's axis, which fixes the dq frame of everything after),
  the back-EMF's harmonics, and the cogging torque over one cogging period (the least common
  multiple of slots and poles).
- **Load**: torque against the current angle at the continuous and the peak current; at the
  peak current's maximum-torque angle, the torque ripple over a sixth of an electrical period
  (the 6th harmonic's period in a 3-phase machine) by Arkkio's method and by the Maxwell
  stress.
- **Flux-linkage maps** psi_d(i_d, i_q), psi_q(i_d, i_q) over i_d in [-I, 0], i_q in [-I, I]
  (I the peak current), each point the mean over ``map_positions`` rotor positions across a
  sixth of an electrical period; hence the apparent inductances (psi_d - psi_m) / i_d and
  psi_q / i_q and the incremental ones (the maps' gradients), and the torque
  1.5 p (psi_d i_q - psi_q i_d) beside Arkkio's mean at the same points.

Frame: amplitude-invariant dq (the pipeline's), the d axis on the magnets' north pole; the
currents are peak phase values. Rotor positions are whole steps of the sliding interface
(:mod:`.mesh`); the no-load period is sampled at whole steps too.
"""

from __future__ import annotations

import dataclasses
import math
import os
from concurrent.futures import ProcessPoolExecutor
from dataclasses import dataclass, field

import numpy as np

from thermal.ratings import remanence_at

from . import post
from .magnetostatics import BHCurve, Problem, element_areas, solve
from .mesh import SectorMesh, sector_mesh

__all__ = ["FEMSettings", "FEMResult", "run_fem", "compared"]


@dataclass(frozen=True)
class FEMSettings:
    """``size``: element size in the iron and slots [m] (None: slot pitch / 12); ``gap_layers``:
    elements across the air gap; ``no_load_positions``: rotor positions over an electrical
    period; ``cogging_positions``: over a cogging period; ``angles``: current angles of the
    torque curves; ``ripple_positions``: over a sixth of an electrical period; ``map_points``:
    the flux maps' currents per axis; ``map_positions``: positions averaged per map point;
    ``workers``: processes for the maps (None: the machine's cores, at most 4);
    ``magnetisation``: the magnets' 'radial' or 'parallel' (to each magnet's centre line)."""

    size: float | None = None
    gap_layers: int = 2  # the mesh-convergence study: within 0.1 % of 8 layers
    no_load_positions: int = 24
    cogging_positions: int = 24
    angles: int = 13
    ripple_positions: int = 12
    map_points: int = 11
    map_positions: int = 2
    workers: int | None = None
    magnetisation: str = "radial"

    def __post_init__(self):
        if self.map_points % 2 == 0:
            raise ValueError(f"fem.map_points = {self.map_points}: must be odd (i_q = 0 on the grid)")
        if self.magnetisation not in ("radial", "parallel"):
            raise ValueError(f"fem.magnetisation = {self.magnetisation!r}; allowed: radial, parallel")


@dataclass(eq=False)
class FEMResult:
    mesh: SectorMesh
    psi_m: float  # Wb, fundamental of the no-load phase flux linkage
    theta_a: float  # rad (electrical), phase A's axis from the d axis at rotor position 0
    no_load: dict  # theta_e [rad], psi_abc (n, 3) [Wb], torque (n,) [N m]
    emf_harmonics: dict  # order -> amplitude relative to the fundamental
    cogging: dict  # theta_mech [rad], torque [N m], peak_to_peak
    torque_angle: dict  # current [A] -> {beta [rad], torque [N m]}
    ripple: dict  # theta_e, arkkio, maxwell, mean, peak_to_peak, current, beta
    maps: dict  # i_d, i_q (n,), psi_d, psi_q, torque_arkkio, torque_dq (n, n)
    inductance: dict  # apparent and incremental L_d, L_q [H]
    timings: dict = field(default_factory=dict)
    problem: Problem | None = None  # what was solved (materials, magnets)
    layout: object = None
    turns: int = 1
    paths: int = 1


def _problem(magnet, temperature_C: float, curve: BHCurve, magnetisation: str = "radial") -> Problem:
    b_rem = remanence_at(magnet.remanence, magnet.temp_coeff_Br, temperature_C)
    return Problem(curve=curve, b_rem=b_rem, mu_rec=magnet.recoil_permeability, magnetisation=magnetisation)


class _Machine:
    """The mesh, the field problem and the winding: one solve per (position, i_d, i_q)."""

    def __init__(self, mesh, problem, layout, turns, paths, theta_a=0.0):
        self.mesh, self.problem, self.layout, self.turns, self.paths = mesh, problem, layout, turns, paths
        self.p = layout.pole_pairs
        self.theta_a = theta_a
        self._area = element_areas(mesh)

    def theta_e(self, position):
        return self.p * position * self.mesh.band_step

    def currents(self, position, i_d, i_q):
        _, inv = post.park(self.theta_e(position) - self.theta_a)
        return inv @ np.array([i_d, i_q])

    def solve(self, position, i_d=0.0, i_q=0.0, a0=None):
        J = None
        if i_d or i_q:
            J = post.current_density(self.mesh, self.layout, self.turns, self.paths, self.currents(position, i_d, i_q), self._area)
        sol = solve(self.mesh, self.problem, J, position=position, a0=a0)
        psi = post.flux_linkage(self.mesh, sol, self.layout, self.turns, self.paths)
        P, _ = post.park(self.theta_e(position) - self.theta_a)
        return sol, psi, P @ psi

    def point(self, position, i_d, i_q, a0=None):
        sol, psi, dq = self.solve(position, i_d, i_q, a0)
        return sol, dq, post.torque_arkkio(self.mesh, sol)


def _no_load(m: _Machine, pos):
    """The no-load sweep over ``pos`` (one electrical period, evenly): the phases' flux
    linkages (n, 3), the Arkkio torque (n,) and psi_m, the fundamental's amplitude; sets
    ``m.theta_a``, phase A's axis, from the fundamental's phase (psi_a = psi_m cos(theta_e -
    theta_a)). Raises if phase B does not lag phase A by 120 degrees."""
    psi_abc, torque, a0 = [], [], None
    for k in pos:
        sol, psi, _ = m.solve(int(k), a0=a0)
        a0 = sol.A
        psi_abc.append(psi)
        torque.append(post.torque_arkkio(m.mesh, sol))
    psi_abc = np.array(psi_abc)
    c1 = 2 * np.mean(psi_abc * np.exp(-1j * m.theta_e(pos))[:, None], axis=0)  # psi_k = |c1_k| cos(theta_e + arg c1_k)
    m.theta_a = float(-np.angle(c1[0]))
    lag = np.angle(c1[1] / c1[0])
    if abs(lag + 2 * np.pi / 3) > 0.05:
        raise RuntimeError(f"run_fem: phase B's flux linkage is {np.degrees(lag):.1f} deg from phase A's, not -120 deg "
                           "(the winding's phase sequence against the rotor's counter-clockwise turn)")
    return psi_abc, np.array(torque), float(abs(c1[0]))


def _map_row(args):
    machine, positions, i_d, i_q_row = args
    out = []
    a0 = {}
    for i_q in i_q_row:
        acc = np.zeros(3)
        for k in positions:
            sol, dq, t = machine.point(k, i_d, i_q, a0.get(k))
            a0[k] = sol.A
            acc += np.r_[dq, t]
        out.append(acc / len(positions))
    return np.array(out)


def _whole_steps(mesh: SectorMesh, span: float, n: int) -> np.ndarray:
    """``n`` rotor positions (band steps) evenly over ``span`` [rad, mechanical]: whole steps
    when the span holds a multiple of n steps, else the nearest."""
    steps = span / mesh.band_step
    return np.round(np.arange(n) * steps / n).astype(int)


def run_fem(geom, layout, turns_per_coil: int, parallel_paths: int, magnet, curve: BHCurve, i_peak: float,
            i_cont: float, settings: FEMSettings = FEMSettings(), magnet_temperature_C: float = 20.0,
            progress=None) -> FEMResult:  # fmt: skip
    """The field solution's view of the machine ``geom`` (see the module's text)."""
    import time

    say = progress or (lambda *_: None)
    timings = {}
    p = layout.pole_pairs
    t0 = time.perf_counter()
    mesh = sector_mesh(geom, size=settings.size, gap_layers=settings.gap_layers,
                       n_band=_band_segments(geom, layout, settings))  # fmt: skip
    timings["mesh_s"] = time.perf_counter() - t0
    problem = _problem(magnet, magnet_temperature_C, curve, settings.magnetisation)
    m = _Machine(mesh, problem, layout, turns_per_coil, parallel_paths)
    # no load over one electrical period
    say("no load")
    t0 = time.perf_counter()
    pos = _whole_steps(mesh, 2 * np.pi / p, settings.no_load_positions)
    psi_abc, torque, psi_m = _no_load(m, pos)
    timings["solve_s"] = (time.perf_counter() - t0) / len(pos)
    th = m.theta_e(pos)
    # the EMF is d psi / dt: its h-th harmonic is h times psi's (the sweep covers one period)
    spec_psi = np.abs(np.fft.rfft(psi_abc[:, 0]))
    # below the sampling's Nyquist order only (24 positions: up to the 11th; higher orders alias)
    emf_h = {int(h): float(h * spec_psi[h] / spec_psi[1]) for h in range(2, (len(pos) + 1) // 2)}
    # cogging over one cogging period
    say("cogging")
    period = 2 * np.pi / math.lcm(geom.slots, geom.poles)
    cpos = _whole_steps(mesh, period, settings.cogging_positions)
    cog, a0 = [], None
    for k in cpos:
        sol, _, _ = m.solve(int(k), a0=a0)
        a0 = sol.A
        cog.append(post.torque_arkkio(mesh, sol))
    cog = np.array(cog)
    # torque against the current angle (i_d = -I sin beta, i_q = I cos beta), each the mean
    # over the map positions (a single position would carry its share of the ripple)
    say("torque against the current angle")
    mpos = [int(k) for k in _whole_steps(mesh, 2 * np.pi / p / 6, settings.map_positions)]
    betas = np.linspace(-np.pi / 2, np.pi / 2, settings.angles)
    curves = {}
    for current in (i_cont, i_peak):
        t, a0 = [], {}
        for b in betas:
            acc = 0.0
            for k in mpos:
                sol, _, tq = m.point(k, -current * np.sin(b), current * np.cos(b), a0.get(k))
                a0[k] = sol.A
                acc += tq
            t.append(acc / len(mpos))
        curves[float(current)] = {"beta": betas, "torque": np.array(t), "positions": mpos}
    b_best = float(betas[int(np.argmax(curves[float(i_peak)]["torque"]))])
    # ripple at the peak current's best angle
    say("torque ripple")
    rpos = _whole_steps(mesh, 2 * np.pi / p / 6, settings.ripple_positions)
    ark, mxw, a0 = [], [], None
    for k in rpos:
        sol, _, tq = m.point(int(k), -i_peak * np.sin(b_best), i_peak * np.cos(b_best), a0)
        a0 = sol.A
        ark.append(tq)
        mxw.append(post.torque_maxwell(mesh, sol))
    ark, mxw = np.array(ark), np.array(mxw)
    ripple = {"theta_e": m.theta_e(rpos), "arkkio": ark, "maxwell": mxw, "mean": float(ark.mean()),
              "maxwell_mean": float(mxw.mean()), "peak_to_peak": float(ark.max() - ark.min()), "current": float(i_peak),
              "beta": b_best}  # fmt: skip
    # flux-linkage maps
    say("flux-linkage maps")
    t0 = time.perf_counter()
    n = settings.map_points
    i_d = np.linspace(-i_peak, 0.0, n)
    i_q = np.linspace(-i_peak, i_peak, n)  # n odd: i_q = 0 is a grid line
    jobs = [(m, mpos, float(d), i_q) for d in i_d]
    workers = settings.workers or min(os.cpu_count() or 1, 4)
    if workers > 1:
        with ProcessPoolExecutor(workers) as ex:
            rows = list(ex.map(_map_row, jobs))
    else:
        rows = [_map_row(j) for j in jobs]
    grid = np.array(rows)  # (n_d, n_q, 3): psi_d, psi_q, torque
    timings["maps_s"] = time.perf_counter() - t0
    psi_d, psi_q, t_ark = grid[..., 0], grid[..., 1], grid[..., 2]
    D, Q = np.meshgrid(i_d, i_q, indexing="ij")
    t_dq = 1.5 * p * (psi_d * Q - psi_q * D)
    maps = {"i_d": i_d, "i_q": i_q, "psi_d": psi_d, "psi_q": psi_q, "torque_arkkio": t_ark, "torque_dq": t_dq,
            "positions": mpos}  # fmt: skip
    j0 = int(np.argmin(np.abs(i_q)))
    assert i_q[j0] == 0.0, "an odd number of map points puts i_q = 0 on the grid"
    psi_d0 = psi_d[-1, j0]  # i_d = i_q = 0: the maps' own psi_m (averaged positions)
    L_d_app = float((psi_d[0, j0] - psi_d0) / i_d[0])
    L_q_app = float(psi_q[-1, -1] / i_q[-1])
    dpsi_d = np.gradient(psi_d, i_d, axis=0, edge_order=2)  # at i_d = 0 (the grid's edge): second order
    dpsi_q = np.gradient(psi_q, i_q, axis=1)
    # the same machine with linear iron (mu_r 1e4): what the analytic model assumes, so the
    # gap between the two is the steel's saturation
    lin = _Machine(mesh, dataclasses.replace(problem, curve=None, mu_iron=1e4), layout, turns_per_coil, parallel_paths, m.theta_a)
    half = 0.5 * i_peak
    lin_psi = [np.mean([lin.solve(k, i_d_, i_q_)[2] for k in mpos], axis=0) for i_d_, i_q_ in ((0, 0), (-half, 0), (0, half))]
    linear = {"psi_m": float(lin_psi[0][0]), "L_d": float((lin_psi[1][0] - lin_psi[0][0]) / -half),
              "L_q": float((lin_psi[2][1] - lin_psi[0][1]) / half)}  # fmt: skip
    inductance = {"L_d_apparent_peak": L_d_app, "L_q_apparent_peak": L_q_app,
                  "L_d_incremental_zero": float(dpsi_d[-1, j0]), "L_q_incremental_zero": float(dpsi_q[-1, j0]),
                  "psi_d_zero_current": float(psi_d0), "linear_iron": linear}  # fmt: skip
    return FEMResult(mesh, psi_m, m.theta_a, {"theta_e": th, "psi_abc": psi_abc, "torque": torque}, emf_h,
                     {"theta_mech": cpos * mesh.band_step, "torque": cog, "peak_to_peak": float(cog.max() - cog.min())},
                     curves, ripple, maps, inductance, timings, problem, layout, turns_per_coil, parallel_paths)  # fmt: skip


def _band_segments(geom, layout, settings: FEMSettings) -> int:
    """Interface segments: about the gap's element size, and a multiple of the positions
    every sweep needs, so that each lands on whole steps."""
    from .mesh import sector_angle

    angle, _ = sector_angle(geom.slots, layout.pole_pairs)
    p = layout.pole_pairs
    r_band = geom.R_ro + geom.g / 2
    target = angle * r_band / (geom.g / settings.gap_layers)
    # steps per electrical period = n angle_e... need: (2 pi / p) / step a multiple of the
    # no-load count, (2 pi / lcm) / step of the cogging count, (2 pi / 6 p) / step of both
    # the ripple's and the maps' counts
    periods = [(2 * np.pi / p, settings.no_load_positions), (2 * np.pi / math.lcm(geom.slots, geom.poles), settings.cogging_positions),
               (2 * np.pi / p / 6, settings.ripple_positions), (2 * np.pi / p / 6, settings.map_positions)]  # fmt: skip
    base = 1
    for span, count in periods:
        # n_band must be a multiple of count * angle / span (an integer for these spans)
        f = count * angle / span
        fi = int(round(f))
        if abs(f - fi) > 1e-9 or fi < 1:
            raise ValueError(f"{count} rotor positions over {np.degrees(span):g} deg do not fall on whole steps of the "
                             f"{np.degrees(angle):g}-deg sector's interface")  # fmt: skip
        base = math.lcm(base, fi)
    return int(math.ceil(target / base) * base)


def compared(fem: float, analytic: float) -> dict:
    """One compared quantity as fem.json holds it (SI)."""
    return {"fem": float(fem), "analytic": float(analytic), "rel_diff": float(fem / analytic - 1) if analytic else None}


SEED_TABLE_3_10 = {"psi_m": 0.0281, "L_d_seed_frame": 0.017e-3}  # Wb, H (seed Table 3.10, COMSOL, power-invariant dq)


def seed_table_3_14(inputs, layout, conductor, args: dict, curve: BHCurve, settings: FEMSettings = FEMSettings(),
                    progress=None) -> dict:  # fmt: skip
    """The seed's final machine (Table 3.14: D_ro 72 mm, D_so 144 mm, L 200 mm, g 0.5 mm,
    N = 2) built from the spec's sizing inputs at R_ro = 36 mm, its magnet lengthened by
    eq 3.88 as the pipeline does; psi_m and L_d by the field solution beside the analytic
    values and Table 3.10 (L_d there in the seed's power-invariant frame: x 3/2 in ours,
    seed-guide erratum 7)."""
    from ..parameters import electrical_parameters, optimise_magnet_length
    from ..sizing import machine_geometry

    say = progress or (lambda *_: None)
    geom = machine_geometry(inputs, 0.036, inputs.stack_length)
    inputs2, geom = optimise_magnet_length(inputs, geom, layout)
    e = electrical_parameters(geom, layout, 2, conductor=conductor, recoil_permeability=inputs2.magnet.recoil_permeability, **args)
    say("seed Table 3.14 machine")
    mesh = sector_mesh(geom, size=settings.size, gap_layers=settings.gap_layers, n_band=_band_segments(geom, layout, settings))
    m = _Machine(mesh, _problem(inputs2.magnet, 20.0, curve, settings.magnetisation), layout, 2, 1)
    pos = _whole_steps(mesh, 2 * np.pi / layout.pole_pairs, settings.no_load_positions)
    _, _, psi_m = _no_load(m, pos)
    # L_d: the d-axis flux linkage at -i_max / 2 and + i_max / 2 (the incremental L_d about no
    # load, saturation both ways), each the mean over the map positions
    mpos = [int(k) for k in _whole_steps(mesh, 2 * np.pi / layout.pole_pairs / 6, settings.map_positions)]
    psi_d = []
    for i_d in (-0.5 * e.i_max, 0.5 * e.i_max):
        psi_d.append(np.mean([m.solve(k, i_d, 0.0)[2][0] for k in mpos]))
    L_d = (psi_d[1] - psi_d[0]) / e.i_max
    seed_L = 1.5 * SEED_TABLE_3_10["L_d_seed_frame"]
    return {
        "geometry": {"D_ro_mm": 2e3 * geom.R_ro, "D_so_mm": 2e3 * geom.R_so, "L_mm": 1e3 * geom.L, "g_mm": 1e3 * geom.g,
                     "l_m_mm": 1e3 * geom.l_m, "turns_per_coil": 2},
        "psi_m": {"fem": psi_m, "analytic": float(e.psi_m), "seed_table_3_10": SEED_TABLE_3_10["psi_m"],
                  "rel_diff": float(psi_m / e.psi_m - 1), "rel_diff_seed": float(psi_m / SEED_TABLE_3_10["psi_m"] - 1)},
        # the analytic less its end winding, which the 2D field has not
        "L_d": {"fem": float(L_d), "analytic": float(e.L_d - e.inductance.end_winding), "seed_table_3_10": seed_L,
                "seed_table_3_10_seed_frame": SEED_TABLE_3_10["L_d_seed_frame"],
                "rel_diff": float(L_d / (e.L_d - e.inductance.end_winding) - 1),
                "rel_diff_seed": float(L_d / seed_L - 1),
                "analytic_parts": {k: float(v) for k, v in dataclasses.asdict(e.inductance).items()}},
    }  # fmt: skip
