"""Deterministic dynamic programming of the P4 hybrid's energy management on a known cycle.

The plant is the forward model's own step (``vehicle.kernel.loop.step``: the same driver,
shift rule, machine envelope at the bus voltage, battery limits, deratings, engine fuel,
start and stop): a stage of the DP is one step of the kernel from a state, with a control.

- **State**: the SoC on a regular grid, and the engine state: off, or on for 1 ... m steps
  (m = ceil(min_on / dt), the start-and-stop rule keeps a started engine on that long), so
  that restarts and the minimum on-time cost what they cost in the forward model. When the
  winding enters the motor derating (the reference run or the DP's own optimum) and the
  optimum's run then burns more than ``THERMAL_MISMATCH`` away from the DP's own cost (the
  reference run's temperatures, which the DP took as given, were not its own), the
  winding's rise above the coolant becomes a third state on :func:`rise_levels`: the split
  then decides how hot the machine gets and with it what the P4 can do later (the FTP-75 and
  the Artemis with the seed's 110-130 degC derating; the NEDC's optimum touches the derating,
  2 K into it, and burns its own cost within 0.25 %).
- **Control**: pure electric (the P4 gives the whole demand, the engine may stop), or the
  engine drives with the P4 at one of ``n_torques`` torques between the map's limits (clipped
  to the step's own limits, as the forward model does); braking is the strategy's (the P4
  first), so every control gives the same braking step.
- **What else the step needs** (the gear and the shift timer, the driver's integral, the
  machine's and battery's temperatures, the bus voltage of the last step) is taken from a
  forward run of the same car (the Simple Hybrid's, :func:`reference_states`), the bus
  voltage scaled to the stage's SoC. These change little with the split; the replay says how
  little (:mod:`vehicle.optimal.study` compares the DP's own cost with the replay's fuel).
- **Cost**: fuel mass [kg]; a stage whose car falls behind where the reference run followed is
  infeasible. **Terminal cost**: charge-sustaining, ``SOC_PENALTY`` per unit SoC below the
  start (effectively a constraint, final SoC >= SoC0 - ``tolerance``), or free final SoC.

Backward value iteration over the SoC grid (parallel over the grid points, linear
interpolation of the cost-to-go in the SoC; in the rise a monotone cubic, because the rise
moves by a fraction of a kelvin a step: linear interpolation's error on the convex value
piles up over the thousands of steps a level is crossed in, over-pricing heat: on the
Artemis at 0.2 % SoC, 6.201 l/100 km with 7 linear levels, 6.143 with 7 cubic and 6.121 with
the 11 default, against the Simple Hybrid's 6.132), then the policy run on the forward model itself: each step
from the run's actual state, every control tried with the kernel's step and the one with the
least fuel + cost-to-go applied (``_closed_loop``). Its controls are the optimal trajectory;
``simulate(..., split=...)`` with the ``prescribed`` strategy replays them to the same fuel.
"""

from __future__ import annotations

import math
from typing import NamedTuple

import numba as nb
import numpy as np

from ..kernel.layout import _E, _Q, _X, ENERGY_TERMS, LOCKED, STATE_FIELDS, STEP_FIELDS
from ..kernel.loop import initial_state, step, vehicle_constants
from ..tables import interp1

__all__ = ["THERMAL_MISMATCH", "DPResult", "SOC_PENALTY", "THERMAL_LEVELS", "reference_states", "rise_levels", "solve"]

THERMAL_LEVELS = 11
"""Levels of the winding rise when it is a state (:func:`rise_levels`)."""
THERMAL_MISMATCH = 0.0025  # the replay's fuel from the DP's cost beyond which a run in the derating makes the rise a state

SOC_PENALTY = 1000.0
"""kg of fuel per unit of SoC short of the start at the end (charge-sustaining). One percent of
SoC of the seed's 8.8 Ah pack at 48 V is 15 kJ, about 1 g of fuel through the engine: 10 kg
per percent makes ending low never pay."""


class DPResult(NamedTuple):
    """The DP's solution: ``cost`` [kg] is its own fuel from the start (the value function at
    SoC0); ``split`` (2, n_steps + 1) the optimal trajectory's P4 torque and electric flag per
    step (for ``simulate``); ``soc`` the trajectory's SoC in the DP's model; ``value`` the
    cost-to-go (n_steps + 1, n_engine_states, n_rise, n_soc) on ``rise_grid`` and ``soc_grid``."""

    cost: float
    fuel: float  # kg, the forward pass's own fuel (equals cost unless the terminal penalty acts)
    split: np.ndarray
    soc: np.ndarray
    engine_on: np.ndarray
    soc_grid: np.ndarray
    value: np.ndarray
    torques: np.ndarray
    rise_grid: np.ndarray  # K, the winding-rise levels of the value's third axis (one: not a state)


@nb.njit(cache=True, nogil=True)
def _reference(p, c, ref, grade, dt, split):
    """The state at the start of every step of configuration 0's forward run, and whether the
    car followed the reference in that step (the same loop as the kernel's ``_run_one``)."""
    n = ref.shape[0] - 1
    veh = vehicle_constants(p, c, 0)
    x = initial_state(p, c, 0, veh, ref[0])
    q = np.zeros(len(STEP_FIELDS))
    energy = np.zeros((1, len(ENERGY_TERMS)))
    xs = np.zeros((n + 1, len(STATE_FIELDS)))
    sat = np.zeros(n)
    for k in range(n):
        xs[k] = x
        step(p, c, 0, veh, x, q, energy, dt, ref[k], ref[k + 1], grade[k], split[0, k], split[1, k], False)
        sat[k] = q[_Q.sat]
        x[_X.w_e_prev] = q[_Q.w_e_end]
        x[_X.v] = q[_Q.v1]
    xs[n] = x
    return xs, sat


def reference_states(plant, configs, reference, grade, dt):
    """States of the first configuration's forward run on ``reference`` (n_steps + 1, n_x) and
    its saturated steps (n_steps,)."""
    ref = np.ascontiguousarray(reference, dtype=float)
    gr = np.zeros_like(ref) if grade is None else np.ascontiguousarray(grade, dtype=float)
    return _reference(plant, configs, ref, gr, float(dt), np.zeros((2, ref.shape[0])))


@nb.njit(cache=True, nogil=True)
def _compose(p, xk, soc, e, m_on, dt, rise, n_t, x):
    """The DP's state (SoC, engine state e, and with ``n_t`` > 1 the winding's rise above the
    coolant) on the reference run's other states ``xk``, into ``x``: the bus voltage scaled to
    the SoC's open-circuit voltage, the engine on for e steps (e = m_on: long enough to stop) or
    off."""
    for n in range(x.shape[0]):
        x[n] = xk[n]
    x[_X.soc] = soc
    if n_t > 1:
        x[_X.rise_w] = rise
    voc_ref = interp1(p.c_soc0, p.c_dsoc, p.c_voc, xk[_X.soc])
    x[_X.v_bus] = xk[_X.v_bus] * interp1(p.c_soc0, p.c_dsoc, p.c_voc, soc) / voc_ref
    x[_X.engine_on] = 1.0 if e > 0 else 0.0
    x[_X.engine_on_time] = e * dt if e < m_on else 1e9
    if e > 0:
        x[_X.w_e_prev] = max(xk[_X.w_e_prev], p.e_idle_speed)
    else:
        x[_X.w_e_prev] = 0.0


@nb.njit(cache=True, nogil=True)
def _interp_value2(value_e, soc_lo, d_soc, soc, rise_grid, rise):
    """The cost-to-go of one engine state, (n_t, n_soc), at (rise, soc): linear in the SoC, and
    with n_t > 1 linear in the winding rise too, on the (non-uniform) ``rise_grid``, clamped to
    it (below it the machine is cold, above it fully derated)."""
    n_t, n_soc = value_e.shape
    if n_t == 1:
        return _interp_value(value_e[0], soc_lo, d_soc, n_soc, soc)
    if rise <= rise_grid[0]:
        return _interp_value(value_e[0], soc_lo, d_soc, n_soc, soc)
    if rise >= rise_grid[n_t - 1]:
        return _interp_value(value_e[n_t - 1], soc_lo, d_soc, n_soc, soc)
    i = min(max(int(np.searchsorted(rise_grid, rise)) - 1, 0), n_t - 2)
    h = rise_grid[i + 1] - rise_grid[i]
    w = (rise - rise_grid[i]) / h
    a = _interp_value(value_e[i], soc_lo, d_soc, n_soc, soc)
    b = _interp_value(value_e[i + 1], soc_lo, d_soc, n_soc, soc)
    if math.isinf(a) or math.isinf(b):
        # one level cannot follow the reference (a hot machine, derated, where the reference
        # run had the P4's help): the nearer level decides, so that one infeasible level does
        # not make every rise between it and the next infeasible (the closed-loop policy runs
        # the actual step, whose feasibility is checked there)
        return a if w < 0.5 else b
    # monotone cubic Hermite (Fritsch-Carlson, as scipy's PchipInterpolator) in the rise: the
    # rise moves by a fraction of a kelvin a step, so linear interpolation's error (convex
    # value: heating over-priced) accumulates over the thousands of steps a level is crossed in
    s1 = (b - a) / h
    m0 = s1
    m1 = s1
    if i > 0:
        z = _interp_value(value_e[i - 1], soc_lo, d_soc, n_soc, soc)
        if not math.isinf(z):
            m0 = _pchip_slope(z, a, b, rise_grid[i] - rise_grid[i - 1], h)
    if i + 2 < n_t:
        z = _interp_value(value_e[i + 2], soc_lo, d_soc, n_soc, soc)
        if not math.isinf(z):
            m1 = _pchip_slope(a, b, z, h, rise_grid[i + 2] - rise_grid[i + 1])
    w2 = w * w
    w3 = w2 * w
    return (2 * w3 - 3 * w2 + 1) * a + (w3 - 2 * w2 + w) * h * m0 + (-2 * w3 + 3 * w2) * b + (w3 - w2) * h * m1


@nb.njit(cache=True, nogil=True)
def _pchip_slope(y0, y1, y2, h0, h1):
    """The Fritsch-Carlson slope at the middle of three points (the weighted harmonic mean of
    the secants; zero at an extremum)."""
    d0 = (y1 - y0) / h0
    d1 = (y2 - y1) / h1
    if d0 * d1 <= 0.0:
        return 0.0
    w1 = 2.0 * h1 + h0
    w2 = h1 + 2.0 * h0
    return (w1 + w2) / (w1 / d0 + w2 / d1)


@nb.njit(cache=True, nogil=True)
def _interp_value(value_row, soc_lo, d_soc, n_soc, soc):
    """Linear interpolation of the cost-to-go over the SoC grid; outside it: inf."""
    f = (soc - soc_lo) / d_soc
    if f < -1e-9 or f > n_soc - 1 + 1e-9:
        return math.inf
    i = min(max(int(math.floor(f)), 0), n_soc - 2)
    w = min(max(f - i, 0.0), 1.0)
    a, b = value_row[i], value_row[i + 1]
    if w == 0.0:
        return a
    if w == 1.0:
        return b
    return (1.0 - w) * a + w * b


@nb.njit(cache=True, nogil=True)
def _choose(p, c, veh, x0, sat_ref, m_on, torques, ref0, ref1, grade, dt, v_next, soc_lo, d_soc, rise_grid, x, q, energy):
    """Every control tried from the full state ``x0`` (each on a copy, ``x``, by the kernel's
    step), the cheapest by fuel + cost-to-go ``v_next``: (cost, control index, fuel [kg], SoC at
    the end, engine state at the end); control 0 is pure electric, 1 ... the engine with
    ``torques``; index -1 and cost inf if none is feasible (the car falls behind where the
    reference run followed). One loop for the backward pass, the DP's forward pass and the
    closed-loop policy."""
    n_u = torques.shape[0] + 1
    best, best_u, best_f, best_s, best_e, best_r = math.inf, -1, 0.0, x0[_X.soc], 0, x0[_X.rise_w]
    last = math.nan
    for u in range(n_u):
        u_el = 1.0 if u == 0 else 0.0
        u_tm = 0.0 if u == 0 else torques[u - 1]
        if u > 1:  # q holds the last tried stage's limits (they do not depend on the control)
            clipped = min(max(u_tm, q[_Q.tmin_p4]), q[_Q.tmax_p4])
            if clipped == last:
                continue  # the step's limits make it the torque just tried: the same stage
            last = clipped
        for m in range(x.shape[0]):
            x[m] = x0[m]
        for m in range(energy.shape[1]):
            energy[0, m] = 0.0
        step(p, c, 0, veh, x, q, energy, dt, ref0, ref1, grade, u_tm, u_el, False)
        if u == 1:
            last = min(max(u_tm, q[_Q.tmin_p4]), q[_Q.tmax_p4])
        if not (q[_Q.sat] > 0.5 and sat_ref < 0.5):
            on = x[_X.engine_on] > 0.5
            e1 = 0 if not on else min(int(round(x[_X.engine_on_time] / dt)), m_on)
            fuel = energy[0, _E.fuel_mass]
            cost = fuel + _interp_value2(v_next[e1], soc_lo, d_soc, x[_X.soc], rise_grid, x[_X.rise_w])
            if cost < best:
                best, best_u, best_f, best_s, best_e, best_r = cost, u, fuel, x[_X.soc], e1, x[_X.rise_w]
        if u == 0 and (q[_Q.braking] > 0.5 or (ref0 <= 0.0 and ref1 <= 0.0)):
            break  # braking or standing: the strategy's own step, the same for every control
        if u >= 1 and q[_Q.clutch] != LOCKED:
            break  # the engine drives through the slipping clutch (or not at all): no split, one stage
    return best, best_u, best_f, best_s, best_e, best_r


@nb.njit(cache=True, parallel=True, nogil=True)
def _backward(p, c, xs, sat, ref, grade, dt, soc_grid, m_on, torques, terminal, rise_grid):
    n = ref.shape[0] - 1
    n_soc = soc_grid.shape[0]
    n_e = m_on + 1
    n_t = rise_grid.shape[0]
    soc_lo, d_soc = soc_grid[0], soc_grid[1] - soc_grid[0]
    value = np.full((n + 1, n_e, n_t, n_soc), math.inf)
    for e in range(n_e):
        for ti in range(n_t):
            value[n, e, ti] = terminal
    for k in range(n - 1, -1, -1):
        for i in nb.prange(n_soc * n_e * n_t):
            e, rest = i // (n_soc * n_t), i % (n_soc * n_t)
            ti, si = rest // n_soc, rest % n_soc
            veh = vehicle_constants(p, c, 0)
            x0 = np.zeros(len(STATE_FIELDS))
            x = np.zeros(len(STATE_FIELDS))
            q = np.zeros(len(STEP_FIELDS))
            energy = np.zeros((1, len(ENERGY_TERMS)))
            _compose(p, xs[k], soc_grid[si], e, m_on, dt, rise_grid[ti], n_t, x0)
            best = _choose(p, c, veh, x0, sat[k], m_on, torques, ref[k], ref[k + 1], grade[k], dt, value[k + 1], soc_lo, d_soc,
                           rise_grid, x, q, energy)  # fmt: skip
            value[k, e, ti, si] = best[0]
    return value


@nb.njit(cache=True, nogil=True)
def _forward(p, c, xs, sat, ref, grade, dt, soc_grid, m_on, torques, value, soc0, e0, rise_grid):
    n = ref.shape[0] - 1
    n_t = rise_grid.shape[0]
    soc_lo, d_soc = soc_grid[0], soc_grid[1] - soc_grid[0]
    veh = vehicle_constants(p, c, 0)
    x0 = np.zeros(len(STATE_FIELDS))
    x = np.zeros(len(STATE_FIELDS))
    q = np.zeros(len(STEP_FIELDS))
    energy = np.zeros((1, len(ENERGY_TERMS)))
    split = np.zeros((2, n + 1))
    socs = np.zeros(n + 1)
    engine = np.zeros(n + 1)
    soc, e, fuel, rise = soc0, e0, 0.0, xs[0, _X.rise_w]
    for k in range(n):
        socs[k] = soc
        engine[k] = e
        _compose(p, xs[k], soc, e, m_on, dt, rise, n_t, x0)
        best = _choose(p, c, veh, x0, sat[k], m_on, torques, ref[k], ref[k + 1], grade[k], dt, value[k + 1], soc_lo, d_soc,
                       rise_grid, x, q, energy)  # fmt: skip
        u = max(best[1], 0)  # none feasible: electric, as the DP's model would have it
        split[1, k] = 1.0 if u == 0 else 0.0
        split[0, k] = 0.0 if u == 0 else torques[u - 1]
        fuel += best[2]
        soc, e, rise = best[3], best[4], best[5]
    socs[n] = soc
    engine[n] = e
    return split, socs, engine, fuel


@nb.njit(cache=True, nogil=True)
def _closed_loop(p, c, sat, ref, grade, dt, soc_grid, m_on, torques, value, rise_grid):
    """The DP's policy on the forward model itself: from the run's actual state each step,
    every control tried on a copy of it (the kernel's step), the one with the least fuel +
    cost-to-go applied. Returns the controls (for ``simulate``), the SoC, the fuel and the
    highest winding rise of the run."""
    n = ref.shape[0] - 1
    soc_lo, d_soc = soc_grid[0], soc_grid[1] - soc_grid[0]
    veh = vehicle_constants(p, c, 0)
    x = initial_state(p, c, 0, veh, ref[0])
    q = np.zeros(len(STEP_FIELDS))
    energy = np.zeros((1, len(ENERGY_TERMS)))
    xt = np.zeros(len(STATE_FIELDS))
    qt = np.zeros(len(STEP_FIELDS))
    et = np.zeros((1, len(ENERGY_TERMS)))
    split = np.zeros((2, n + 1))
    socs = np.zeros(n + 1)
    zero = 1 + int(np.argmin(np.abs(torques)))
    hottest = x[_X.rise_w]
    for k in range(n):
        socs[k] = x[_X.soc]
        best_u = _choose(p, c, veh, x, sat[k], m_on, torques, ref[k], ref[k + 1], grade[k], dt, value[k + 1], soc_lo, d_soc,
                         rise_grid, xt, qt, et)[1]  # fmt: skip
        if best_u < 0:
            best_u = zero  # none feasible: the engine with no P4 torque (the car falls behind as it must)
        split[1, k] = 1.0 if best_u == 0 else 0.0
        split[0, k] = 0.0 if best_u == 0 else torques[best_u - 1]
        step(p, c, 0, veh, x, q, energy, dt, ref[k], ref[k + 1], grade[k], split[0, k], split[1, k], False)
        x[_X.w_e_prev] = q[_Q.w_e_end]
        x[_X.v] = q[_Q.v1]
        hottest = max(hottest, x[_X.rise_w])
    socs[n] = x[_X.soc]
    return split, socs, energy[0, _E.fuel_mass], hottest


def solve(plant, configs, reference, grade, dt: float, soc_grid, n_torques: int = 17, charge_sustaining: bool = True,
          tolerance: float = 0.0, states=None, closed_loop: bool = True, iterations: int = 1,
          thermal_levels: int | None = None, levels=None) -> DPResult:  # fmt: skip
    """The DP of the first configuration of ``configs`` (its strategy must be ``prescribed``)
    on ``reference`` [m/s] sampled at ``dt`` (see the module's text). ``states``: the
    reference run's (states, saturated) from :func:`reference_states` (computed with the Simple
    Hybrid's configuration by the caller, which knows it). ``closed_loop``: the optimal
    controls chosen on the forward model's own states with the cost-to-go (the policy, robust
    to the DP model's small differences from the run), else by the DP model's forward pass
    (open loop: the replay may drift from the plan, 2.5 % of fuel on the NEDC). ``iterations``
    > 1: solve again with the other states (gear, shift timer, temperatures) taken from the
    previous optimum's own run rather than the Simple Hybrid's, so that the DP's model and the
    run it plans agree (closed loop only). ``thermal_levels``: the winding's rise above the
    coolant as a third state on that many levels from cold to the end of the motor derating
    (1: the rise of the reference run, as every other state); None: 1, or ``THERMAL_LEVELS``
    when the reference run or the optimum's own run enters the derating and the optimum's run
    burns more than ``THERMAL_MISMATCH`` away from the DP's cost (the split then decides how
    hot the machine gets, and with it what it can do later). ``levels``: the rise levels [K]
    themselves, instead."""
    ref = np.ascontiguousarray(reference, dtype=float)
    gr = np.zeros_like(ref) if grade is None else np.ascontiguousarray(grade, dtype=float)
    soc_grid = np.ascontiguousarray(soc_grid, dtype=float)
    if soc_grid.ndim != 1 or soc_grid.size < 3 or not np.allclose(np.diff(soc_grid), soc_grid[1] - soc_grid[0]):
        raise ValueError("soc_grid: a regular grid of at least 3 values")
    xs, sat = states
    m_on = max(int(math.ceil(float(plant.ems_engine_min_off) / dt - 1e-9)), 1)
    t_hi = float(np.max(plant.m_tmax))
    t_lo = float(np.min(plant.m_tmin))
    torques = np.unique(np.r_[np.linspace(t_lo, t_hi, n_torques), 0.0])
    soc0 = float(configs.soc0[0])
    terminal = SOC_PENALTY * np.maximum(soc0 - tolerance - soc_grid, 0.0) if charge_sustaining else np.zeros_like(soc_grid)
    coolant = float(configs.coolant_temperature[0])
    derating = float(plant.ems_motor_full) - coolant  # the rise at which the motor derating starts
    rise_top = max(float(plant.ems_motor_zero) - coolant, 1.0)
    n_t = 1 if thermal_levels is None else max(int(thermal_levels), 1)
    while True:
        if levels is not None:
            rise_grid = np.ascontiguousarray(levels, dtype=float)
            if rise_grid.ndim != 1 or not np.all(np.isfinite(rise_grid)) or np.any(np.diff(rise_grid) <= 0):
                raise ValueError(f"levels = {levels!r}: finite, strictly increasing winding rises [K]")
            n_t = rise_grid.size
        else:
            rise_grid = rise_levels(derating, rise_top, n_t)
        xs_it, sat_it = xs, sat
        for it in range(max(int(iterations), 1)):
            value = _backward(plant, configs, xs_it, sat_it, ref, gr, float(dt), soc_grid, m_on, torques, terminal, rise_grid)
            e0 = 0 if xs_it[0, _X.engine_on] < 0.5 else m_on
            cost = _start_cost(value[0, e0], soc_grid, rise_grid, soc0, float(xs_it[0, _X.rise_w]))
            if not closed_loop:
                split, socs, engine, fuel = _forward(plant, configs, xs_it, sat_it, ref, gr, float(dt), soc_grid, m_on, torques,
                                                     value, soc0, e0, rise_grid)  # fmt: skip
                hottest = -math.inf
                break
            split, socs, fuel, hottest = _closed_loop(plant, configs, sat_it, ref, gr, float(dt), soc_grid, m_on, torques, value,
                                                      rise_grid)  # fmt: skip
            engine = np.full(socs.shape, np.nan)
            if it + 1 < iterations:  # the next pass takes the other states from the optimum's own run
                xs_it, sat_own = _reference(plant, configs, ref, gr, float(dt), split)
                sat_it = np.minimum(sat_it, sat_own) if sat_it.shape == sat_own.shape else sat_own
        hot = max(float(np.max(xs[:, _X.rise_w])), hottest) >= derating and abs(float(fuel) / cost - 1) > THERMAL_MISMATCH
        if thermal_levels is not None or levels is not None or n_t > 1 or not hot:
            break
        n_t = THERMAL_LEVELS  # the winding reaches the derating: its temperature becomes a state
    return DPResult(cost, float(fuel), split, socs, engine, soc_grid, value, torques, rise_grid)


def rise_levels(derating: float, top: float, n: int = THERMAL_LEVELS) -> np.ndarray:
    """The winding-rise levels [K] of the DP's thermal state: ``n`` = 1: none (0); 11 (the
    default): 0, d/3, 2d/3, d - 10, d - 5, d, and d + (top - d) x (0.15, 0.3, 0.5, 0.75, 1), d
    the rise where the derating starts and top where it ends (for the seed's 50 degC coolant
    and 110-130 degC: 0 20 40 50 55 60 63 66 70 75 80). Dense where the value changes: below
    the derating a rise only costs what it brings the derating nearer. Other n: uniform."""
    if n <= 1:
        return np.array([0.0])
    if n != 11 or derating <= 15.0:
        return np.linspace(0.0, top, n)
    d = derating
    return np.r_[0.0, d / 3, 2 * d / 3, d - 10.0, d - 5.0, d, d + (top - d) * np.array([0.15, 0.3, 0.5, 0.75, 1.0])]


def _start_cost(value_e, soc_grid, rise_grid, soc0, rise0):
    """The cost-to-go at the start: linear in the SoC (and the rise)."""
    rows = np.array([np.interp(soc0, soc_grid, v) for v in value_e])
    return float(rows[0] if rise_grid.size == 1 else np.interp(rise0, rise_grid, rows))
