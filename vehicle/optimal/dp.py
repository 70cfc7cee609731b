"""Deterministic dynamic programming of the P4 hybrid's energy management on a known cycle.

The plant is the forward model's own step (``vehicle.kernel.loop.step``: the same driver,
shift rule, machine envelope at the bus voltage, battery limits, deratings, engine fuel,
start and stop): a stage of the DP is one step of the kernel from a state, with a control.

- **State**: the SoC on a regular grid, and the engine state: off, or on for 1 ... m steps
  (m = ceil(min_on / dt), the start-and-stop rule keeps a started engine on that long), so
  that restarts and the minimum on-time cost what they cost in the forward model.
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
interpolation of the cost-to-go), then the policy run on the forward model itself: each step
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

__all__ = ["DPResult", "SOC_PENALTY", "reference_states", "solve"]

SOC_PENALTY = 1000.0
"""kg of fuel per unit of SoC short of the start at the end (charge-sustaining). One percent of
SoC of the seed's 8.8 Ah pack at 48 V is 15 kJ, about 1 g of fuel through the engine: 10 kg
per percent makes ending low never pay."""


class DPResult(NamedTuple):
    """The DP's solution: ``cost`` [kg] is its own fuel from the start (the value function at
    SoC0); ``split`` (2, n_steps + 1) the optimal trajectory's P4 torque and electric flag per
    step (for ``simulate``); ``soc`` the trajectory's SoC in the DP's model; ``value`` the
    cost-to-go (n_steps + 1, n_engine_states, n_soc) on ``soc_grid``."""

    cost: float
    fuel: float  # kg, the forward pass's own fuel (equals cost unless the terminal penalty acts)
    split: np.ndarray
    soc: np.ndarray
    engine_on: np.ndarray
    soc_grid: np.ndarray
    value: np.ndarray
    torques: np.ndarray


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
def _compose(p, xk, soc, e, m_on, dt, x):
    """The DP's state (SoC, engine state e) on the reference run's other states ``xk``, into ``x``:
    the bus voltage scaled to the SoC's open-circuit voltage, the engine on for e steps (e = m_on:
    long enough to stop) or off."""
    for n in range(x.shape[0]):
        x[n] = xk[n]
    x[_X.soc] = soc
    voc_ref = interp1(p.c_soc0, p.c_dsoc, p.c_voc, xk[_X.soc])
    x[_X.v_bus] = xk[_X.v_bus] * interp1(p.c_soc0, p.c_dsoc, p.c_voc, soc) / voc_ref
    x[_X.engine_on] = 1.0 if e > 0 else 0.0
    x[_X.engine_on_time] = e * dt if e < m_on else 1e9
    if e > 0:
        x[_X.w_e_prev] = max(xk[_X.w_e_prev], p.e_idle_speed)
    else:
        x[_X.w_e_prev] = 0.0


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
def _choose(p, c, veh, x0, sat_ref, m_on, torques, ref0, ref1, grade, dt, v_next, soc_lo, d_soc, x, q, energy):
    """Every control tried from the full state ``x0`` (each on a copy, ``x``, by the kernel's
    step), the cheapest by fuel + cost-to-go ``v_next``: (cost, control index, fuel [kg], SoC at
    the end, engine state at the end); control 0 is pure electric, 1 ... the engine with
    ``torques``; index -1 and cost inf if none is feasible (the car falls behind where the
    reference run followed). One loop for the backward pass, the DP's forward pass and the
    closed-loop policy."""
    n_u = torques.shape[0] + 1
    best, best_u, best_f, best_s, best_e = math.inf, -1, 0.0, x0[_X.soc], 0
    n_soc = v_next.shape[1]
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
            cost = fuel + _interp_value(v_next[e1], soc_lo, d_soc, n_soc, x[_X.soc])
            if cost < best:
                best, best_u, best_f, best_s, best_e = cost, u, fuel, x[_X.soc], e1
        if u == 0 and (q[_Q.braking] > 0.5 or (ref0 <= 0.0 and ref1 <= 0.0)):
            break  # braking or standing: the strategy's own step, the same for every control
        if u >= 1 and q[_Q.clutch] != LOCKED:
            break  # the engine drives through the slipping clutch (or not at all): no split, one stage
    return best, best_u, best_f, best_s, best_e


@nb.njit(cache=True, parallel=True, nogil=True)
def _backward(p, c, xs, sat, ref, grade, dt, soc_grid, m_on, torques, terminal):
    n = ref.shape[0] - 1
    n_soc = soc_grid.shape[0]
    n_e = m_on + 1
    soc_lo, d_soc = soc_grid[0], soc_grid[1] - soc_grid[0]
    value = np.full((n + 1, n_e, n_soc), math.inf)
    for e in range(n_e):
        value[n, e] = terminal
    for k in range(n - 1, -1, -1):
        for i in nb.prange(n_soc * n_e):
            e, si = i // n_soc, i % n_soc
            veh = vehicle_constants(p, c, 0)
            x0 = np.zeros(len(STATE_FIELDS))
            x = np.zeros(len(STATE_FIELDS))
            q = np.zeros(len(STEP_FIELDS))
            energy = np.zeros((1, len(ENERGY_TERMS)))
            _compose(p, xs[k], soc_grid[si], e, m_on, dt, x0)
            best = _choose(p, c, veh, x0, sat[k], m_on, torques, ref[k], ref[k + 1], grade[k], dt, value[k + 1], soc_lo, d_soc,
                           x, q, energy)  # fmt: skip
            value[k, e, si] = best[0]
    return value


@nb.njit(cache=True, nogil=True)
def _forward(p, c, xs, sat, ref, grade, dt, soc_grid, m_on, torques, value, soc0, e0):
    n = ref.shape[0] - 1
    soc_lo, d_soc = soc_grid[0], soc_grid[1] - soc_grid[0]
    veh = vehicle_constants(p, c, 0)
    x0 = np.zeros(len(STATE_FIELDS))
    x = np.zeros(len(STATE_FIELDS))
    q = np.zeros(len(STEP_FIELDS))
    energy = np.zeros((1, len(ENERGY_TERMS)))
    split = np.zeros((2, n + 1))
    socs = np.zeros(n + 1)
    engine = np.zeros(n + 1)
    soc, e, fuel = soc0, e0, 0.0
    for k in range(n):
        socs[k] = soc
        engine[k] = e
        _compose(p, xs[k], soc, e, m_on, dt, x0)
        best = _choose(p, c, veh, x0, sat[k], m_on, torques, ref[k], ref[k + 1], grade[k], dt, value[k + 1], soc_lo, d_soc,
                       x, q, energy)  # fmt: skip
        u = max(best[1], 0)  # none feasible: electric, as the DP's model would have it
        split[1, k] = 1.0 if u == 0 else 0.0
        split[0, k] = 0.0 if u == 0 else torques[u - 1]
        fuel += best[2]
        soc, e = best[3], best[4]
    socs[n] = soc
    engine[n] = e
    return split, socs, engine, fuel


@nb.njit(cache=True, nogil=True)
def _closed_loop(p, c, sat, ref, grade, dt, soc_grid, m_on, torques, value):
    """The DP's policy on the forward model itself: from the run's actual state each step,
    every control tried on a copy of it (the kernel's step), the one with the least fuel +
    cost-to-go applied. Returns the controls (for ``simulate``), the SoC and the fuel."""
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
    for k in range(n):
        socs[k] = x[_X.soc]
        best_u = _choose(p, c, veh, x, sat[k], m_on, torques, ref[k], ref[k + 1], grade[k], dt, value[k + 1], soc_lo, d_soc,
                         xt, qt, et)[1]  # fmt: skip
        if best_u < 0:
            best_u = zero  # none feasible: the engine with no P4 torque (the car falls behind as it must)
        split[1, k] = 1.0 if best_u == 0 else 0.0
        split[0, k] = 0.0 if best_u == 0 else torques[best_u - 1]
        step(p, c, 0, veh, x, q, energy, dt, ref[k], ref[k + 1], grade[k], split[0, k], split[1, k], False)
        x[_X.w_e_prev] = q[_Q.w_e_end]
        x[_X.v] = q[_Q.v1]
    socs[n] = x[_X.soc]
    return split, socs, energy[0, _E.fuel_mass]


def solve(plant, configs, reference, grade, dt: float, soc_grid, n_torques: int = 17, charge_sustaining: bool = True,
          tolerance: float = 0.0, states=None, closed_loop: bool = True, iterations: int = 1) -> DPResult:  # fmt: skip
    """The DP of the first configuration of ``configs`` (its strategy must be ``prescribed``)
    on ``reference`` [m/s] sampled at ``dt`` (see the module's text). ``states``: the
    reference run's (states, saturated) from :func:`reference_states` (computed with the Simple
    Hybrid's configuration by the caller, which knows it). ``closed_loop``: the optimal
    controls chosen on the forward model's own states with the cost-to-go (the policy, robust
    to the DP model's small differences from the run), else by the DP model's forward pass
    (open loop: the replay may drift from the plan, 2.5 % of fuel on the NEDC). ``iterations``
    > 1: solve again with the other states (gear, shift timer, temperatures) taken from the
    previous optimum's own run rather than the Simple Hybrid's, so that the DP's model and the
    run it plans agree (closed loop only)."""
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
    for it in range(max(int(iterations), 1)):
        value = _backward(plant, configs, xs, sat, ref, gr, float(dt), soc_grid, m_on, torques, terminal)
        e0 = 0 if xs[0, _X.engine_on] < 0.5 else m_on
        cost = float(np.interp(soc0, soc_grid, value[0, e0]))
        if not closed_loop:
            split, socs, engine, fuel = _forward(plant, configs, xs, sat, ref, gr, float(dt), soc_grid, m_on, torques, value, soc0, e0)
            break
        split, socs, fuel = _closed_loop(plant, configs, sat, ref, gr, float(dt), soc_grid, m_on, torques, value)
        engine = np.full(socs.shape, np.nan)
        if it + 1 < iterations:  # the next pass takes the other states from the optimum's own run
            xs, sat_own = _reference(plant, configs, ref, gr, float(dt), split)
            sat = np.minimum(sat, sat_own) if sat.shape == sat_own.shape else sat_own
    return DPResult(cost, float(fuel), split, socs, engine, soc_grid, value, torques)
