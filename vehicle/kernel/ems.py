"""Energy management (seed 4.3): what the rear machine can give, and the mode.

:func:`p4_capability` is the capability block of seed 4.3.1: the map file's torque envelope
(at the battery's voltage when the battery is modelled), the battery's current limits as
DC-link currents through the inverted DC-current map (eq 4.5), and the membership-function
deratings on SoC, winding and battery temperature. :func:`choose_mode` picks pure electric
drive, the clutch state and whether the engine runs, from the strategy's capabilities
(``vehicle.strategies``).
"""

from __future__ import annotations

import math

from p4base.chassis import equivalent_mass, reflected_inertia

from ..tables import interp1, interp2
from .components import engine_fuel, engine_max_torque, front_torque_for, jit, rear_force, rear_torque_for
from .layout import _E, _Q, _X, LOCKED, OPEN, SLIPPING

__all__ = ["ECMS_CANDIDATES", "ECMS_SOC_GAIN", "choose_mode", "ecms_cost", "ecms_engine", "ecms_factor", "membership", "p4_capability"]


@jit
def membership(x, full, zero):
    """1 up to ``full``, falling linearly to 0 at ``zero`` (either direction; seed 4.3.1)."""
    if full == zero:
        return 1.0 if x < full else 0.0
    f = (zero - x) / (zero - full)
    return min(max(f, 0.0), 1.0)


@jit
def _within_dc_limit(p, w_m, t_bound, i_dc_limit, sign):
    """The torque bound read from the inverted DC-current table, pulled back towards zero
    until the forward DC-current map meets the limit there: the inverse table's linear
    interpolation can overshoot a limit by a few percent where i_dc is curved in torque (low
    speed, near the charge limit). Regula falsi on [0, t_bound] (i_dc is nearly linear in
    torque between two table levels), to 1e-7 of the limit; sign +1 motoring (i_dc <=
    limit), -1 generating (i_dc >= limit)."""
    tol = 1e-7 * abs(i_dc_limit) + 1e-9
    g_hi = sign * (interp2(p.m_w0, p.m_dw, p.m_t0, p.m_dt, p.m_idc, w_m, t_bound) - i_dc_limit)
    if g_hi <= tol:
        return t_bound
    g_lo = sign * (interp2(p.m_w0, p.m_dw, p.m_t0, p.m_dt, p.m_idc, w_m, 0.0) - i_dc_limit)
    if g_lo > 0.0:
        return 0.0  # even zero torque draws past the limit
    lo, hi = 0.0, t_bound
    side = 0  # Illinois: halve the value kept twice in a row, so a curved i_dc converges fast
    for _ in range(30):
        mid = lo + (hi - lo) * g_lo / (g_lo - g_hi)  # the chord's zero
        g = sign * (interp2(p.m_w0, p.m_dw, p.m_t0, p.m_dt, p.m_idc, w_m, mid) - i_dc_limit)
        if g <= 0.0:
            lo, g_lo = mid, g
            if g > -tol:
                break
            if side == -1:
                g_hi *= 0.5
            side = -1
        else:
            hi, g_hi = mid, g
            if side == 1:
                g_lo *= 0.5
            side = 1
    return lo


@jit
def _battery_limits(p, c, j, veh, x, w_m, voc, braking, record, tmax, tmin):
    """The P4 torque limits the battery's current limits allow at this SoC (only the side
    the step needs, both when recording), seed eq 4.5."""
    soc = x[_X.soc]
    p_aux = c.aux_power[j]
    n_par = veh.n_par
    if not braking or record:
        i_dis = interp1(p.c_soc0, p.c_dsoc, p.c_i_dis, soc) * n_par
        r_pack = interp1(p.c_soc0, p.c_dsoc, p.c_r_dis, soc) * p.c_series / n_par
        v_term = max(voc - r_pack * i_dis, 0.5 * voc)
        i_dc_max = max((v_term * i_dis - p_aux) / p.m_vdc, 0.0)
        t_up = interp2(p.m_w0, p.m_dw, p.m_up0, p.m_dup, p.m_t_up, w_m, i_dc_max)
        if t_up < tmax:  # the battery binds, not the envelope: hold its limit exactly
            tmax = _within_dc_limit(p, w_m, t_up, i_dc_max, 1.0)
    if braking or record:
        i_chg = interp1(p.c_soc0, p.c_dsoc, p.c_i_chg, soc) * n_par
        r_chg = interp1(p.c_soc0, p.c_dsoc, p.c_r_chg, soc) * p.c_series / n_par
        i_dc_min = min(-(voc + r_chg * i_chg) * i_chg / p.m_vdc - p_aux / p.m_vdc, 0.0)
        t_down = interp2(p.m_w0, p.m_dw, p.m_down0, p.m_ddown, p.m_t_down, w_m, i_dc_min)
        if t_down > tmin:
            tmin = _within_dc_limit(p, w_m, t_down, i_dc_min, -1.0)
    return tmax, tmin


@jit
def _deratings(p, c, j, x):
    """Traction and regeneration factors: SoC, winding and battery temperature."""
    f_t = membership(c.coolant_temperature[j] + x[_X.rise_w], p.ems_motor_full, p.ems_motor_zero)
    f_b = membership(x[_X.t_batt], p.ems_batt_full, p.ems_batt_zero)
    soc = x[_X.soc]
    trac = membership(-soc, -p.ems_soc_trac_full, -p.ems_soc_trac_zero) * f_t * f_b
    regen = membership(soc, p.ems_soc_regen_full, p.ems_soc_regen_zero) * f_t * f_b
    return trac, regen


@jit
def p4_capability(p, c, j, veh, x, q, record, energy, dt):
    """P4 speed, pack open-circuit voltage and the P4 torque limits of the step (into ``q``)."""
    w_m = q[_Q.v_pred] / veh.R * veh.i_r
    braking = q[_Q.braking] > 0.5
    tmax = 0.0
    tmin = 0.0
    voc = interp1(p.c_soc0, p.c_dsoc, p.c_voc, x[_X.soc]) * p.c_series
    if veh.use_p4:
        if veh.ideal_p4:
            tmax = 1e12
            tmin = -1e12
        elif w_m > p.m_speed_max:
            energy[j, _E.p4_overspeed_time] += dt  # past the map: no torque, and the run says so
        else:
            # the map's envelope is at its own DC voltage; with the battery modelled the
            # voltage limit is on w psi <= V, so the envelope at V is the map's at the
            # speed w V_map / V (exact for R_s = 0; the seed machine has R I / V = 0.05)
            w_env = w_m * p.m_vdc / x[_X.v_bus] if veh.battery_model else w_m
            tmax = interp1(p.m_w0, p.m_dw, p.m_tmax, w_env)
            tmin = interp1(p.m_w0, p.m_dw, p.m_tmin, w_env)
        if veh.battery_model and not veh.ideal_p4:
            # a split law may charge while the engine drives: both sides then
            tmax, tmin = _battery_limits(p, c, j, veh, x, w_m, voc, braking, record or veh.split_law > 0, tmax, tmin)
            trac, regen = _deratings(p, c, j, x)
            tmax *= trac
            tmin *= regen
    q[_Q.w_m] = w_m
    q[_Q.voc] = voc
    q[_Q.tmax_p4] = tmax
    q[_Q.tmin_p4] = tmin


@jit
def ecms_cost(p, q, s, fuel, t_m):
    """ECMS's equivalent fuel flow [kg/s]: the engine's fuel plus s P_dc / LHV, the P4's DC
    power (the map's DC current at the bus voltage of the map) weighted by the equivalence
    factor s (negative when charging: a credit)."""
    p_dc = interp2(p.m_w0, p.m_dw, p.m_t0, p.m_dt, p.m_idc, q[_Q.w_m], t_m) * p.m_vdc if t_m != 0.0 else 0.0
    return fuel + s * p_dc / p.fuel_lhv


ECMS_SOC_GAIN = 10.0
"""The adaptive part of ECMS (A-ECMS): s = s0 + 10 (SoC0 - SoC), one unit of s per 10 % of
SoC away from the start. With a constant s the Simple Hybrid's car swings from depleting to
the traction derating (s = 3.0 on the WLTC) to charging to 87 % (s = 3.25); the feedback keeps
it near SoC0 so that the tuning of s0 by bisection converges."""


@jit
def ecms_factor(c, j, x):
    return c.ecms_s[j] + ECMS_SOC_GAIN * (c.soc0[j] - x[_X.soc])


ECMS_CANDIDATES = 24  # P4 torques tried between the step's limits (and zero): 1/23 of the range apart


@jit
def ecms_engine(p, veh, q, s, ratio, w_in, F_need, can_lock):
    """The cheapest way to drive with the engine (clutch closed): the P4 torque among
    ``ECMS_CANDIDATES`` levels between the step's limits and zero that minimises
    :func:`ecms_cost`, with the engine within full load and never pushed below zero torque;
    into ``q[u_tm]``. Returns the cost (inf where the engine cannot drive)."""
    q[_Q.u_tm] = 0.0
    if not can_lock:
        return math.inf if F_need > 0.0 else 0.0  # launch on the slipping clutch: no split there
    t_hi = engine_max_torque(p, w_in)
    tmin, tmax = q[_Q.tmin_p4], q[_Q.tmax_p4]
    best, best_t = math.inf, 0.0
    for i in range(ECMS_CANDIDATES + 1):
        t_m = 0.0 if i == ECMS_CANDIDATES else tmin + (tmax - tmin) * i / (ECMS_CANDIDATES - 1)
        F_front = F_need - rear_force(veh.i_r, veh.R, veh.eta_r, t_m)
        if F_front < 0.0 and t_m != 0.0:
            continue
        t_e = front_torque_for(p, ratio, veh.R, w_in, F_front)
        if t_e > t_hi and t_m != 0.0:
            continue
        cost = ecms_cost(p, q, s, engine_fuel(p, w_in, t_e), t_m)
        if cost < best:
            best, best_t = cost, t_m
    q[_Q.u_tm] = best_t
    return best


@jit
def choose_mode(p, c, j, veh, x, q, dt):
    """Pure electric or not, the clutch state, the engine on or off (start and stop), and
    what follows for the step: engine speed, inertia at the wheels, the drive force needed."""
    v_pred = q[_Q.v_pred]
    braking = q[_Q.braking] > 0.5
    ratio = q[_Q.ratio]
    R = veh.R
    w_in = v_pred / R * ratio  # gearbox input speed if locked
    can_lock = w_in >= p.e_idle_speed and w_in <= p.e_speed_max
    moving = v_pred > 0.0
    F_res, F_gr = q[_Q.F_res], q[_Q.F_gr]
    electric = False
    if not braking and q[_Q.tmax_p4] > 0.0 and (veh.electric_drive or veh.split_law > 0):
        # pure electric when the P4 can give the whole demand: below V_max,PE (the rules),
        # where the split law says so (prescribed), or where it costs less (ECMS)
        M_e = equivalent_mass(veh.M, R, veh.J_w, veh.J_m, veh.i_r, 1.0)  # the engine decoupled
        F_el = M_e * q[_Q.a_dem] + F_res + F_gr
        t_el = rear_torque_for(veh.i_r, R, veh.eta_r, F_el)
        can_el = t_el <= q[_Q.tmax_p4]
        if veh.split_law == 2:
            electric = can_el and q[_Q.u_el] > 0.5
        elif veh.split_law == 1:
            M_l = M_e + reflected_inertia(veh.J_e, ratio, R, 1.0)
            s = ecms_factor(c, j, x)
            cost_engine = ecms_engine(p, veh, q, s, ratio, w_in, M_l * q[_Q.a_dem] + F_res + F_gr, can_lock)
            electric = can_el and moving and ecms_cost(p, q, s, 0.0, t_el) < cost_engine
        else:
            electric = can_el and q[_Q.v_ref1] <= c.max_electric_speed[j]
    regen_open = braking and veh.use_p4 and veh.clutch_open_braking
    if electric or regen_open or (braking and not can_lock) or (not moving and not braking):
        clutch = OPEN
    elif can_lock:
        clutch = LOCKED
    else:
        clutch = SLIPPING
    # engine on/off (start and stop): off when the clutch is open, unless it just started
    engine_on = x[_X.engine_on] > 0.5
    if veh.start_stop:
        if clutch != OPEN:
            engine_on = True
        elif engine_on and x[_X.engine_on_time] >= p.ems_engine_min_off:
            engine_on = False
    else:
        engine_on = True
    if clutch != OPEN and not engine_on:
        engine_on = True
    x[_X.engine_on] = 1.0 if engine_on else 0.0
    x[_X.engine_on_time] = x[_X.engine_on_time] + dt if engine_on else 0.0
    if clutch == LOCKED:
        w_e0 = x[_X.v] / R * ratio
        J_front = reflected_inertia(veh.J_e, ratio, R, 1.0)
    else:
        w_e0 = p.e_idle_speed if engine_on else 0.0
        J_front = 0.0
    M_eff = equivalent_mass(veh.M, R, veh.J_w, veh.J_m, veh.i_r, 1.0) + J_front
    q[_Q.w_in] = w_in
    q[_Q.can_lock] = 1.0 if can_lock else 0.0
    q[_Q.electric] = 1.0 if electric else 0.0
    q[_Q.clutch] = clutch
    q[_Q.w_e0] = w_e0
    q[_Q.J_front] = J_front
    q[_Q.M_eff] = M_eff
    q[_Q.F_need] = M_eff * q[_Q.a_dem] + F_res + F_gr  # drive force that gives a_dem
