"""The powertrain: the torques each actuator gives in the step, and the car's response.

The inertias are rigidly connected when the clutch is closed (seed 2.2.3), so the plant is
linear in the acceleration once the torques are chosen: ``M_eff a = sum of drive forces -
brakes - road load``, every inertia reflected to the wheels. Gearbox, rear-path and belt
losses are taken on the machines' brake torques (their inertia torques pass loss-free);
that keeps the step explicit.
"""

from __future__ import annotations

import math

from p4base.chassis import adhesion_limits

from ..tables import interp1
from .components import (
    belt_eta,
    engine_max_torque,
    front_force,
    front_torque_for,
    jit,
    rear_force,
    rear_torque_for,
)
from .layout import _E, _Q, _X, LOCKED, OPEN, SLIPPING

__all__ = ["advance", "split_torque", "synchronise_engine"]


@jit
def synchronise_engine(p, veh, x, q, energy, j):
    """Book the engine-speed jump between steps (a shift, the clutch opening or closing, a
    stop or restart). Spinning the engine up is engine work with its fuel, at the Willans
    marginal rate; a down-shift in over-run takes it from the car's kinetic energy through
    the clutch; spinning it down is dissipated in the clutch and the engine's friction."""
    J_e = veh.J_e
    w_e0 = q[_Q.w_e0]
    w_e_prev = x[_X.w_e_prev]
    jump = 0.5 * J_e * (w_e0 * w_e0 - w_e_prev * w_e_prev)
    if jump > 0 and q[_Q.braking] > 0.5 and q[_Q.clutch] == LOCKED and w_e_prev > 0:
        # the clutch spins the engine up from the vehicle's kinetic energy, J w_new (w_new -
        # w_old), and dissipates J (w_new - w_old)^2 / 2
        v = x[_X.v]
        M_rest = q[_Q.M_eff] - q[_Q.J_front]
        ratio = q[_Q.ratio]
        v_new = v
        for _ in range(4):  # the engine's target speed follows the (slightly) slower car
            w_e0 = v_new / veh.R * ratio
            draw = J_e * w_e0 * (w_e0 - w_e_prev)
            v_new = math.sqrt(max(v * v - 2.0 * draw / M_rest, 0.0))
        w_e0 = v_new / veh.R * ratio
        jump = 0.5 * J_e * (w_e0 * w_e0 - w_e_prev * w_e_prev)
        draw = 0.5 * M_rest * (v * v - v_new * v_new)
        energy[j, _E.kinetic_vehicle] += 0.5 * veh.M * (v_new * v_new - v * v)
        energy[j, _E.kinetic_rotating] += 0.5 * (M_rest - veh.M) * (v_new * v_new - v * v)
        energy[j, _E.clutch_loss] += draw - jump
        x[_X.v] = v_new
        q[_Q.w_e0] = w_e0
    elif jump > 0:  # the engine spins itself up (fired: a blip, or a restart)
        energy[j, _E.engine_sync_work] += jump
        energy[j, _E.fuel_mass] += jump * p.e_marginal_fuel
    else:
        energy[j, _E.clutch_loss] -= jump
    energy[j, _E.kinetic_rotating] += jump


@jit
def _traction(p, veh, q, ratio, w_in, F_need, drag, avail):
    """Engine torque (and slipping-clutch torque) for a positive demand: the driver's
    request within full load, the drag at least."""
    t_e = 0.0
    t_clutch = 0.0
    if q[_Q.clutch] == LOCKED:
        t_req = front_torque_for(p, ratio, veh.R, w_in, F_need)
        # full load at the speed the step starts at and at the one it is predicted to reach
        # half-way (the curve rises steeply below 1750 rpm: the lower of the two holds)
        t_hi = min(engine_max_torque(p, w_in), engine_max_torque(p, q[_Q.w_e0])) * avail
        t_e = min(max(t_req, -drag), t_hi)
        if t_req < -drag:  # the drag alone decelerates more than the demand
            t_e = -drag
    elif q[_Q.clutch] == SLIPPING:
        t_req = front_torque_for(p, ratio, veh.R, w_in, F_need)
        t_clutch = min(max(t_req, 0.0), engine_max_torque(p, p.e_idle_speed) * avail)
        t_e = t_clutch
    return t_e, t_clutch


@jit
def _braking(p, veh, q, ratio, w_in, F_need, drag, avail):
    """Braking: the engine's drag first (clutch locked), then regeneration (P4 within its
    limits and the rear adhesion, or P1f through the belt), then the friction brakes."""
    R = veh.R
    t_e = 0.0
    t_crank = 0.0
    t_p1f = 0.0
    t_m = 0.0
    F_brake = 0.0
    F_front = 0.0
    locked = q[_Q.clutch] == LOCKED
    if locked:
        t_e = -drag * avail
        if not veh.brake_only:
            t_req = front_torque_for(p, ratio, R, w_in, F_need)
            if t_req > t_e:  # the drag is more than the demand: the driver keeps some throttle
                t_e = min(t_req, min(engine_max_torque(p, w_in), engine_max_torque(p, q[_Q.w_e0])) * avail)
        F_front = front_force(p, ratio, R, w_in, t_e)
    F_rest = F_need - F_front
    F_adh_f, F_adh_r = adhesion_limits(veh.M, veh.wheelbase, veh.cg_to_front, veh.cg_height, veh.mu, q[_Q.a_dem])
    if veh.use_p4 and (F_rest < 0 or veh.brake_only):
        F_r = max(F_rest, -F_adh_r)
        t_m = rear_torque_for(veh.i_r, R, veh.eta_r, F_r)
        t_m = min(max(t_m, q[_Q.tmin_p4]), q[_Q.tmax_p4] if veh.brake_only else 0.0)
        F_rest -= rear_force(veh.i_r, R, veh.eta_r, t_m)
    elif veh.use_p1f and locked and F_rest < 0:
        t_need = front_torque_for(p, ratio, R, w_in, max(F_need, -F_adh_f)) - t_e
        t_crank = max(t_need, -veh.belt_limit * avail)
        eta_b = belt_eta(p, t_crank)
        t_p1f = t_crank * eta_b / p.b_ratio  # generating: the motor gets eta_b of the crank power
        if not veh.ideal_p1f:
            t_p1f = max(t_p1f, p.p1f_tmin, -p.p1f_pmax / max(w_in * p.b_ratio, 1e-9))
        t_crank = t_p1f * p.b_ratio / eta_b
        F_rest = F_need - front_force(p, ratio, R, w_in, t_e + t_crank)
    if veh.friction_brakes and F_rest < 0:
        F_brake = min(-F_rest, F_adh_f + F_adh_r)
    return t_e, t_crank, t_p1f, t_m, F_brake


@jit
def _shared_traction(p, veh, q, ratio, w_in, F_need, drag, avail):
    """Traction shared by the engine and the P4 (a split law, ``Configs.split_law``): the P4
    gives the law's torque ``q[u_tm]`` within its limits, never more than the whole demand,
    and charges no more than the engine's full load leaves; the engine the rest."""
    R = veh.R
    t_m = min(max(q[_Q.u_tm], q[_Q.tmin_p4]), q[_Q.tmax_p4])
    F_rear = rear_force(veh.i_r, R, veh.eta_r, t_m)
    if F_rear > max(F_need, 0.0):  # no assist beyond the demand (it would drive the engine)
        t_m = rear_torque_for(veh.i_r, R, veh.eta_r, max(F_need, 0.0))
        F_rear = rear_force(veh.i_r, R, veh.eta_r, t_m)
    t_e, _ = _traction(p, veh, q, ratio, w_in, F_need - F_rear, drag, avail)
    if t_m < 0.0:  # charging: the engine at full load cannot give more, so the P4 takes less
        short = F_need - F_rear - front_force(p, ratio, R, w_in, t_e)
        if short > 1e-9:
            t_m = min(rear_torque_for(veh.i_r, R, veh.eta_r, F_need - front_force(p, ratio, R, w_in, t_e)), 0.0)
            F_rear = rear_force(veh.i_r, R, veh.eta_r, t_m)
    return t_m, t_e, F_need - F_rear


@jit
def split_torque(p, veh, x, q):
    """Every actuator's torque for the step (into ``q``), and the drive force the engine
    was asked for (state, for the next shift decision)."""
    ratio = q[_Q.ratio]
    w_in = q[_Q.w_in]
    F_need = q[_Q.F_need]
    braking = q[_Q.braking] > 0.5
    electric = q[_Q.electric] > 0.5
    drag = interp1(p.e_w0, p.e_dw, p.e_drag, max(w_in, p.e_idle_speed))
    avail = 1.0 - q[_Q.interrupt]
    t_e = 0.0
    t_crank = 0.0
    t_p1f = 0.0
    t_m = 0.0
    t_clutch = 0.0
    F_brake = 0.0
    F_engine = F_need
    if electric:
        t_m = min(max(rear_torque_for(veh.i_r, veh.R, veh.eta_r, F_need), q[_Q.tmin_p4]), q[_Q.tmax_p4])
    elif not braking and veh.split_law > 0 and q[_Q.clutch] == LOCKED and avail > 0.0:
        t_m, t_e, F_engine = _shared_traction(p, veh, q, ratio, w_in, F_need, drag, avail)
    elif not braking:
        t_e, t_clutch = _traction(p, veh, q, ratio, w_in, F_need, drag, avail)
    else:
        t_e, t_crank, t_p1f, t_m, F_brake = _braking(p, veh, q, ratio, w_in, F_need, drag, avail)
    x[_X.F_trac_prev] = F_engine if (not braking and not electric and q[_Q.clutch] != OPEN) else 0.0
    q[_Q.t_e] = t_e
    q[_Q.t_crank] = t_crank
    q[_Q.t_p1f] = t_p1f
    q[_Q.t_m] = t_m
    q[_Q.t_clutch] = t_clutch
    q[_Q.F_brake] = F_brake
    q[_Q.drag] = drag
    q[_Q.avail] = avail


@jit
def advance(p, veh, x, q, dt):
    """The acceleration the chosen torques give, the speed at the end of the step; a car
    that would stop within the step gets only the braking that stops it."""
    R = veh.R
    clutch = q[_Q.clutch]
    if clutch == LOCKED:
        F_front_drive = front_force(p, q[_Q.ratio], R, q[_Q.w_in], q[_Q.t_e] + q[_Q.t_crank])
    elif clutch == SLIPPING:
        F_front_drive = front_force(p, q[_Q.ratio], R, q[_Q.w_in], q[_Q.t_clutch])
    else:
        F_front_drive = 0.0
    t_m = q[_Q.t_m]
    F_brake = q[_Q.F_brake]
    F_rear_drive = rear_force(veh.i_r, R, veh.eta_r, t_m) if t_m != 0.0 else 0.0
    M_eff = q[_Q.M_eff]
    a = (F_front_drive + F_rear_drive - F_brake - q[_Q.F_res] - q[_Q.F_gr]) / M_eff
    v = x[_X.v]
    v1 = v + a * dt
    hold = 0.0
    if v1 < 0.0:
        # the car stops within the step: the brakes give only what stops it
        a_stop = -v / dt
        excess = M_eff * (a_stop - a)  # braking force beyond a full stop
        cut = min(excess, F_brake)
        F_brake -= cut
        excess -= cut
        if excess > 0 and t_m < 0:
            F_r = min(F_rear_drive + excess, 0.0)
            excess -= F_r - F_rear_drive
            t_m = rear_torque_for(veh.i_r, R, veh.eta_r, F_r)
            F_rear_drive = F_r
        hold = max(excess, 0.0)
        a = a_stop
        v1 = 0.0
    a_dem = q[_Q.a_dem]
    q[_Q.F_front_drive] = F_front_drive
    q[_Q.F_rear_drive] = F_rear_drive
    q[_Q.F_brake] = F_brake
    q[_Q.t_m] = t_m
    q[_Q.a] = a
    q[_Q.v1] = v1
    q[_Q.hold] = hold
    q[_Q.sat] = 1.0 if abs(a - a_dem) > 1e-6 * max(1.0, abs(a_dem)) else 0.0
