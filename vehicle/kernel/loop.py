"""The time loop: one configuration, a batch in parallel, and the Python entry point."""

from __future__ import annotations

from pathlib import Path
from typing import NamedTuple

import numba as nb
import numpy as np

from .bookkeeping import battery_step, book_front, book_motion, book_p4, book_tyres, motor_thermal, record
from .components import belt_max_crank_torque, initial_gear, jit
from .driver import demand, slope
from .ems import choose_mode, p4_capability
from .layout import _E, _Q, _X, ENERGY_TERMS, FINAL_FIELDS, STATE_FIELDS, STEP_FIELDS, TRACE_FIELDS, Configs, Plant, Vehicle
from .powertrain import advance, split_torque, synchronise_engine
from .shifting import select_gear

__all__ = ["BatchResult", "kernel_is_cached", "simulate", "warm_up"]


@jit
def vehicle_constants(p, c, j):
    """The constants of configuration ``j`` (positional: numba takes no keyword expansion)."""
    use_p4 = c.use_p4[j] > 0.5
    use_p1f = c.use_p1f[j] > 0.5
    J_m = p.m_inertia if use_p4 else 0.0
    J_b = p.b_inertia if use_p1f else 0.0
    return Vehicle(
        c.mass[j], c.radius[j], c.rear_ratio[j], c.rear_eta[j], c.wheel_inertia[j], J_m, p.e_inertia + J_b * p.b_ratio**2,
        c.n_parallel[j], c.n_parallel[j] * p.c_capacity_Ah * 3600.0, belt_max_crank_torque(p),
        c.wheelbase[j], c.cg_to_front[j], c.cg_height[j], c.friction[j],
        use_p4, use_p1f, c.ideal_p4[j] > 0.5, c.ideal_p1f[j] > 0.5, c.battery_model[j] > 0.5, c.electric_drive[j] > 0.5,
        c.brake_only[j] > 0.5, c.start_stop[j] > 0.5, c.friction_brakes[j] > 0.5, c.clutch_open_braking[j] > 0.5,
        int(c.split_law[j] + 0.5),
    )  # fmt: skip


@jit
def initial_state(p, c, j, veh, v0):
    x = np.zeros(len(STATE_FIELDS))
    x[_X.v] = v0
    gear = initial_gear(p, v0 / veh.R)
    x[_X.gear] = gear
    x[_X.since_shift] = 1.0
    x[_X.soc] = c.soc0[j]
    x[_X.soc_min] = c.soc0[j]
    x[_X.snap_soc] = c.soc0[j]
    x[_X.rise_w] = c.motor_rise0[j]
    x[_X.t_batt] = c.battery_temperature0[j]
    x[_X.v_bus] = p.m_vdc
    engine_on = not (veh.start_stop and v0 <= 0.0)
    x[_X.engine_on] = 1.0 if engine_on else 0.0
    x[_X.w_e_prev] = max(v0 / veh.R * p.g_ratios[gear - 1] * p.g_final, p.e_idle_speed) if engine_on else 0.0
    return x


@jit
def _snapshot(p, x, energy, snap, j):
    """Energies so far (e.g. after two of three chained cycles)."""
    for n in range(energy.shape[1]):
        snap[j, n] = energy[j, n]
    snap[j, _E.fuel_energy] = energy[j, _E.fuel_mass] * p.fuel_lhv
    x[_X.snap_soc] = x[_X.soc]


@jit
def _finish(p, c, j, veh, x, ref, jr, energy, final):
    n_steps = ref.shape[1] - 1
    v = x[_X.v]
    energy[j, _E.fuel_energy] = energy[j, _E.fuel_mass] * p.fuel_lhv
    e_max = x[_X.e_max]
    energy[j, _E.driver_max_error] = max(e_max, abs(ref[jr, n_steps] - v)) if c.track_above[j] == 0.0 else e_max
    # the engine's remaining spin energy (it is stopped or idles at the end) stays stored
    w_e = x[_X.w_e_prev]
    for n, value in enumerate((v, x[_X.soc], x[_X.rise_w], x[_X.rise_m], x[_X.t_batt], 0.5 * veh.J_e * w_e * w_e,
                               x[_X.gear], x[_X.soc_min], x[_X.snap_soc])):  # fmt: skip
        final[j, n] = value


@jit
def step(p, c, j, veh, x, q, energy, dt, v_ref0, v_ref1, grade, u_tm, u_el, record_limits):
    """One step of configuration ``j`` from state ``x``: the driver's demand, the gear, what
    the rear machine can give, the mode, the torque split (``u_tm``, ``u_el``: the
    prescribed split law's P4 torque and electric flag), the car's response, then the
    bookkeeping of every energy and the machine and battery states. ``x`` ends at the end of
    the step; ``q`` holds the step's quantities. (``vehicle.optimal`` evaluates its stages
    with this same step.)"""
    q[_Q.v_ref0] = v_ref0
    q[_Q.v_ref1] = v_ref1
    q[_Q.alpha] = slope(grade)
    q[_Q.u_tm] = u_tm
    q[_Q.u_el] = u_el
    select_gear(p, veh, x, q, dt)
    demand(c, j, veh, x, q, dt)
    p4_capability(p, c, j, veh, x, q, record_limits, energy, dt)
    choose_mode(p, c, j, veh, x, q, dt)
    synchronise_engine(p, veh, x, q, energy, j)
    split_torque(p, veh, x, q)
    advance(p, veh, x, q, dt)
    book_motion(c, j, veh, x, q, energy, dt)
    book_front(p, veh, x, q, energy, j, dt)
    book_p4(p, veh, x, q, energy, j, dt)
    motor_thermal(p, veh, x, q, dt)
    battery_step(p, c, j, veh, x, q, energy, dt)
    book_tyres(c, j, veh, x, q, energy, dt)


@jit
def _run_one(j, ref, grade, split, dt, p, c, energy, trace, final, sample_every, snap_step, snap):
    """Drive configuration ``j`` over its reference, a :func:`step` at a time (``split``:
    the prescribed law's (P4 torque, electric flag) per step, (1 or n_config, 2, n_steps + 1))."""
    record_trace = trace.shape[1] > 0
    jr = j * (ref.shape[0] > 1)  # one shared reference row, or one per configuration
    jg = j * (grade.shape[0] > 1)
    js = j * (split.shape[0] > 1)
    veh = vehicle_constants(p, c, j)
    x = initial_state(p, c, j, veh, ref[jr, 0])
    q = np.zeros(len(STEP_FIELDS))
    k_rec = 0
    for k in range(ref.shape[1] - 1):
        if k == snap_step:
            _snapshot(p, x, energy, snap, j)
        step(p, c, j, veh, x, q, energy, dt, ref[jr, k], ref[jr, k + 1], grade[jg, k], split[js, 0, k], split[js, 1, k],
             record_trace)  # fmt: skip
        if record_trace and k % sample_every == 0:
            record(veh, x, q, trace, j, k_rec, k * dt)
            k_rec += 1
        x[_X.w_e_prev] = q[_Q.w_e_end]
        x[_X.v] = q[_Q.v1]
    _finish(p, c, j, veh, x, ref, jr, energy, final)


@nb.njit(cache=True, parallel=True, nogil=True)
def _run_batch(ref, grade, split, dt, p, c, energy, trace, final, sample_every, snap_step, snap):
    for j in nb.prange(energy.shape[0]):
        _run_one(j, ref, grade, split, dt, p, c, energy, trace, final, sample_every, snap_step, snap)


class BatchResult(NamedTuple):
    """Results of a batch: ``energy[name]`` and ``final[name]`` are arrays over the
    configurations; ``trace[name]`` is (n_config, n_samples) when recorded."""

    energy: dict
    final: dict
    trace: dict
    dt: float
    duration: float
    snapshot: dict  # energies at step ``snapshot_step`` (empty without one)


def simulate(plant: Plant, configs: Configs, reference, grade=None, dt: float = 0.1, record: bool = False, sample_every: int = 1,
             snapshot_step: int = -1, split=None) -> BatchResult:  # fmt: skip
    """Run every configuration on its reference speed trace.

    ``reference`` [m/s] is sampled at ``dt`` and is either 1-D (one cycle for the whole
    batch) or (n_config, n_steps + 1); ``grade`` (tan of the slope) likewise or None.
    ``snapshot_step`` >= 0 also returns the energies accumulated before that step (seed 4.4.2:
    the last of three chained cycles is the end minus the snapshot after two). ``split``: the
    P4 torque [N m] and the electric flag (1: pure electric) per step for configurations whose
    strategy prescribes the split (``Configs.split_law`` 2), (2, n_steps + 1) for the batch or
    (n_config, 2, n_steps + 1); None: zeros (the rules ignore it).
    """
    n = len(configs.mass)
    ref = np.atleast_2d(np.asarray(reference, dtype=float))  # (1, n_steps + 1): shared by the batch
    if ref.shape[0] not in (1, n):
        raise ValueError(f"reference: {ref.shape[0]} rows for {n} configurations (give 1 or {n})")
    gr = np.zeros((1, ref.shape[1])) if grade is None else np.atleast_2d(np.asarray(grade, dtype=float))
    if gr.shape[1] != ref.shape[1] or gr.shape[0] not in (1, n):
        raise ValueError(f"grade: shape {gr.shape} does not match the reference {ref.shape}")
    sp = np.zeros((1, 2, ref.shape[1])) if split is None else np.asarray(split, dtype=float)
    sp = sp[None] if sp.ndim == 2 else sp
    if sp.shape[1:] != (2, ref.shape[1]) or sp.shape[0] not in (1, n) or not np.all(np.isfinite(sp)):
        raise ValueError(f"split: shape {sp.shape} (finite values), expected (2, {ref.shape[1]}) or ({n}, 2, {ref.shape[1]})")
    cfg = Configs(*(np.ascontiguousarray(np.broadcast_to(np.asarray(x, float), (n,))) for x in configs))
    energy = np.zeros((n, len(ENERGY_TERMS)))
    n_samples = (ref.shape[1] - 2) // sample_every + 1 if record else 0
    trace = np.full((n, n_samples, len(TRACE_FIELDS)), np.nan)
    final = np.zeros((n, len(FINAL_FIELDS)))
    snap = np.zeros_like(energy)
    _run_batch(np.ascontiguousarray(ref), np.ascontiguousarray(gr), np.ascontiguousarray(sp), float(dt), plant, cfg, energy, trace,
               final, int(sample_every), int(snapshot_step), snap)  # fmt: skip
    return BatchResult(
        energy={name: energy[:, i] for i, name in enumerate(ENERGY_TERMS)},
        final={name: final[:, i] for i, name in enumerate(FINAL_FIELDS)},
        trace={name: trace[:, :, i] for i, name in enumerate(TRACE_FIELDS)} if record else {},
        dt=float(dt),
        duration=float((ref.shape[1] - 1) * dt),
        snapshot={name: snap[:, i] for i, name in enumerate(ENERGY_TERMS)} if snapshot_step >= 0 else {},
    )


def kernel_is_cached() -> bool:
    """Whether this version of the kernel is compiled in this process or cached on disk (then
    it loads in a second; otherwise the first run compiles it, about a minute)."""
    if _run_batch.signatures:
        return True
    from .. import _kernel_cache_dir

    folder = Path(_kernel_cache_dir())
    return any(folder.rglob("loop._run_batch-*.nbi")) if folder.exists() else False


def warm_up(plant: Plant, configs: Configs) -> None:
    """Compile (or load) the kernel with a two-step run of ``configs``' first configuration."""
    first = Configs(*(np.asarray(f, float)[:1] for f in configs))
    simulate(plant, first, np.zeros(3), dt=0.1)
