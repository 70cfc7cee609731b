"""How far the rules are from the optimum (issue 18): the conventional car, the Simple Hybrid,
ECMS tuned for charge sustenance and the dynamic-programming optimum, each driven through the
same forward model (the DP's trajectory replayed by the ``prescribed`` strategy), so that every
fuel figure comes from the same bookkeeping.

Every strategy runs at the DP's step (1 s by default: the cycles are given at 1 Hz). Fuel is
reported as run and SoC-corrected (``vehicle.studies.battery_sizing.soc_corrected_fuel``); the
DP is charge-sustaining (final SoC >= SoC0 - ``SOC_TOLERANCE``), and is also solved at half
its SoC grid step to show its grid convergence.
"""

from __future__ import annotations

import time
from dataclasses import dataclass, field

import numpy as np

from p4base.cycles import load_cycle

from ..model import simulate
from ..run import resample, resample_grade
from ..spec import VehicleSpec, build_configs, build_plant
from ..studies.battery_sizing import soc_corrected_fuel
from .dp import reference_states, solve

__all__ = ["OptimalStudy", "SOC_TOLERANCE", "STRATEGIES", "run_optimal_study", "tune_ecms"]

STRATEGIES = ("conventional", "simple_hybrid", "ecms", "dp")
SOC_TOLERANCE = 0.005  # charge sustenance: the final SoC within 0.5 % (points) of the start, ECMS and the DP
SOC_RANGE = (0.20, 0.90)  # the DP's SoC grid: the deratings' ends (seed 4.3.1: traction to zero at 20 %, regeneration at 90 %)


@dataclass
class OptimalStudy:
    spec_name: str
    dt: float
    soc0: float
    soc_step: float
    charge_sustaining: bool = True
    results: dict = field(default_factory=dict)  # cycle -> strategy -> numbers
    traces: dict = field(default_factory=dict)  # cycle -> strategy -> {t, soc, p4_torque, mode, v}
    convergence: dict = field(default_factory=dict)  # cycle -> {step: fuel}
    dp_own: dict = field(default_factory=dict)  # cycle -> {cost, replay, rel}
    capacity: dict = field(default_factory=dict)  # pack Ah -> cycle -> strategy -> numbers (the sweep)
    motor_derating_C: tuple = (110.0, 130.0)  # the spec's motor derating (full, zero), degC


def tune_ecms(plant, spec: VehicleSpec, v, grade, dt: float, rounds: int = 3, width: int = 12):
    """ECMS's base equivalence factor s0 for charge sustenance on this trace: ``width`` values
    at once (one batch of the kernel), the sign change of the final SoC error bracketed and
    narrowed ``rounds`` times (a vectorised bisection). Returns (s0, final SoC error)."""
    lo, hi = 0.5, 8.0
    best = (np.nan, np.inf)
    for _ in range(rounds):
        s = np.linspace(lo, hi, width)
        cfg = build_configs(spec, width, strategy="ecms", ecms_s=s)
        err = simulate(plant, cfg, v, grade=grade, dt=dt).final["soc"] - spec.battery.soc_initial
        i = int(np.argmin(np.abs(err)))
        if abs(err[i]) < abs(best[1]):
            best = (float(s[i]), float(err[i]))
        up = np.flatnonzero((err[:-1] < 0) & (err[1:] >= 0))  # the SoC error rises with s (charging is worth more)
        if up.size:
            lo, hi = s[up[0]], s[up[0] + 1]
        else:
            lo, hi = s[max(i - 1, 0)], s[min(i + 1, width - 1)]
    return best


def _numbers(plant, energy, final, k, distance, runtime):
    last = {name: energy[name][k] for name in energy}
    corrected = float(soc_corrected_fuel(plant, last, distance))
    fuel = float(energy["fuel_mass"][k] / plant.fuel_density / (distance / 1e5))
    return {"fuel_l_100km": fuel, "fuel_soc_corrected_l_100km": corrected, "soc_final": float(final["soc"][k]),
            "fuel_kg": float(energy["fuel_mass"][k]), "runtime_s": runtime}  # fmt: skip


def _compare(plant, spec, name, dt, n_soc, soc_step, convergence, progress=None, charge_sustaining=True):
    """The four strategies on one cycle: (results, traces, DP's own cost check, convergence)."""
    cyc = load_cycle(name)
    t, v = resample(cyc, dt, 1)
    grade = resample_grade(cyc, dt, 1)
    distance_ref = float(np.trapezoid(v, t))
    res, tr = {}, {}
    t0 = time.perf_counter()
    base = build_configs(spec, 2, strategy=["conventional", "simple_hybrid"])
    r = simulate(plant, base, v, grade=grade, dt=dt, record=True)
    rt = (time.perf_counter() - t0) / 2
    fields = ("t", "v", "soc", "p4_torque", "mode", "engine_torque", "winding_rise")
    for k, s in enumerate(("conventional", "simple_hybrid")):
        res[s] = _numbers(plant, r.energy, r.final, k, r.energy["distance"][k], rt)
        tr[s] = {f: r.trace[f][k] for f in fields}
    t0 = time.perf_counter()
    s0, _ = tune_ecms(plant, spec, v, grade, dt)
    ecms = simulate(plant, build_configs(spec, 1, strategy="ecms", ecms_s=s0), v, grade=grade, dt=dt, record=True)
    res["ecms"] = _numbers(plant, ecms.energy, ecms.final, 0, ecms.energy["distance"][0], time.perf_counter() - t0)
    res["ecms"]["s0"] = s0
    tr["ecms"] = {f: ecms.trace[f][0] for f in fields}
    if progress:
        progress(f"{name}: dynamic programming")
    t0 = time.perf_counter()
    states = reference_states(plant, build_configs(spec, 1, strategy="simple_hybrid"), v, grade, dt)
    pres = build_configs(spec, 1, strategy="prescribed")
    grid = np.linspace(SOC_RANGE[0], SOC_RANGE[1], n_soc)
    dp = solve(plant, pres, v, grade, dt, grid, tolerance=SOC_TOLERANCE, states=states, charge_sustaining=charge_sustaining)
    dp_time = time.perf_counter() - t0
    rep = simulate(plant, pres, v, grade=grade, dt=dt, record=True, split=dp.split)
    res["dp"] = _numbers(plant, rep.energy, rep.final, 0, rep.energy["distance"][0], dp_time)
    tr["dp"] = {f: rep.trace[f][0] for f in fields}
    own = {"cost_kg": dp.cost, "replay_kg": float(rep.energy["fuel_mass"][0]), "rel": float(rep.energy["fuel_mass"][0] / dp.cost - 1),
           "rise_levels": int(dp.rise_grid.size)}  # fmt: skip
    conv = {}
    if convergence:  # the grid's own step against half of it (the finer grid holds every point of the coarser)
        fine = solve(plant, pres, v, grade, dt, np.linspace(grid[0], grid[-1], 2 * n_soc - 1), tolerance=SOC_TOLERANCE,
                     states=states, charge_sustaining=charge_sustaining)  # fmt: skip
        # the DP's fuel is its optimum's run (the closed-loop policy on the forward model); its
        # value (the cost-to-go at SoC0) carries the grid's interpolation error on top
        conv = {"fuel_kg": {f"{soc_step:g}": dp.fuel, f"{soc_step / 2:g}": fine.fuel}, "rel": float(dp.fuel / fine.fuel - 1),
                "value_kg": {f"{soc_step:g}": dp.cost, f"{soc_step / 2:g}": fine.cost}, "value_rel": float(dp.cost / fine.cost - 1)}  # fmt: skip
    for name_s, s in res.items():
        s["distance_reference_m"] = distance_ref
        s["winding_max_C"] = float(spec.coolant_temperature + np.max(tr[name_s]["winding_rise"]))
    return cyc.name, res, tr, own, conv


def run_optimal_study(spec: VehicleSpec, cycles=("nedc", "wltc_class3b", "ftp75", "artemis"), dt: float = 1.0,
                      soc_step: float = 0.001, convergence: bool = True, strings=(), progress=None,
                      charge_sustaining: bool = True) -> OptimalStudy:  # fmt: skip
    """The four strategies on each cycle for the spec's pack (see the module's text), and,
    for each number of parallel strings in ``strings``, the capacity sweep (without the
    convergence check)."""
    plant = build_plant(spec)
    study = OptimalStudy(spec.name, dt, spec.battery.soc_initial, soc_step, charge_sustaining,
                         motor_derating_C=tuple(spec.ems.motor_temperature))  # fmt: skip
    n_soc = int(round((SOC_RANGE[1] - SOC_RANGE[0]) / soc_step)) + 1
    steps = len(cycles) * (1 + len(strings))
    done = 0
    for name in cycles:
        if progress:
            progress(done, steps, f"{name}: rules and ECMS")
        key, res, tr, own, conv = _compare(plant, spec, name, dt, n_soc, soc_step, convergence,
                                           (lambda label: progress(done, steps, label)) if progress else None, charge_sustaining)  # fmt: skip
        study.results[key], study.traces[key], study.dp_own[key] = res, tr, own  # keyed by the cycle's name (a CSV's stem)
        if conv:
            study.convergence[key] = conv
        done += 1
    for n in strings:
        sized = spec.model_copy(update={"battery": spec.battery.model_copy(update={"n_parallel": int(n)})})
        ah = n * float(plant.c_capacity_Ah)
        study.capacity[ah] = {}
        for name in cycles:
            if progress:
                progress(done, steps, f"{ah:g} Ah, {name}")
            key, res, *_ = _compare(build_plant(sized), sized, name, dt, n_soc, soc_step, False, None, charge_sustaining)
            study.capacity[ah][key] = res
            done += 1
    if progress:
        progress(steps, steps, "done")
    return study
