"""Energy bookkeeping, the machine and battery states, and the trace.

Every power is integrated over the step with the mean speed ``(v_k + v_k+1)/2`` and every
inertia with ``J (w_k+1^2 - w_k^2)/2``, which are the exact discrete work of the forces used
in the step. The balance therefore closes to rounding: the work of engine, motors and
external forces equals the change of kinetic energy plus every loss (``vehicle.run``).
"""

from __future__ import annotations

import math

from p4base.chassis import reflected_inertia

from ..battery import pack_current
from ..tables import bilinear, cell, interp1, interp2
from .components import engine_fuel, gear_loss, jit
from .layout import _E, _Q, _T, _X, LOCKED, MODE_BRAKE, MODE_ELECTRIC, MODE_ENGINE, MODE_STOP, OPEN, SLIPPING

__all__ = ["book_front", "book_motion", "book_p4", "book_tyres", "battery_step", "motor_thermal", "record"]


@jit
def book_motion(c, j, veh, x, q, energy, dt):
    """Kinetic energies, road load, grade, friction brakes, the standstill reaction; the
    driver's integral where the powertrain followed."""
    v, v1 = x[_X.v], q[_Q.v1]
    v_bar = 0.5 * (v + v1)
    if q[_Q.sat] < 0.5:
        x[_X.integ] += q[_Q.e0] * dt
        energy[j, _E.time_followed] += dt
    energy[j, _E.kinetic_vehicle] += 0.5 * veh.M * (v1 * v1 - v * v)
    rot = 0.5 * (q[_Q.M_eff] - veh.M) * (v1 * v1 - v * v)  # wheels, rear machine and (locked) engine
    energy[j, _E.kinetic_rotating] += rot
    energy[j, _E.road_load] += q[_Q.F_res] * v_bar * dt
    energy[j, _E.grade] += q[_Q.F_gr] * v_bar * dt
    F_brake = q[_Q.F_brake]
    energy[j, _E.brake_front] += F_brake * (1.0 - c.brake_split_rear[j]) * v_bar * dt
    energy[j, _E.brake_rear] += F_brake * c.brake_split_rear[j] * v_bar * dt
    energy[j, _E.standstill_hold] += q[_Q.hold] * v_bar * dt
    energy[j, _E.distance] += v_bar * dt


@jit
def book_front(p, veh, x, q, energy, j, dt):
    """Gearbox, engine, clutch and P1f energies and the fuel of the step; the engine's speed
    at the end of the step (into ``q``)."""
    v, v1 = x[_X.v], q[_Q.v1]
    w_e_bar = 0.5 * (v + v1) / veh.R * q[_Q.ratio]
    clutch = q[_Q.clutch]
    t_e, t_crank, t_p1f = q[_Q.t_e], q[_Q.t_crank], q[_Q.t_p1f]
    w_in = q[_Q.w_in]
    avail = q[_Q.avail]
    fuel = 0.0
    if clutch == LOCKED:
        t_front = t_e + t_crank
        energy[j, _E.gearbox_loss] += gear_loss(p, w_in, t_front) * w_e_bar * dt
        energy[j, _E.engine_work] += t_e * w_e_bar * dt
        energy[j, _E.engine_traction_work] += max(t_e, 0.0) * w_e_bar * dt
        w_e0 = q[_Q.w_e0]
        w_e1 = v1 / veh.R * q[_Q.ratio]
        t_out = t_front - veh.J_e * (w_e1 - w_e0) / dt  # eq 2.16, net of inertia
        if t_out < 0:
            energy[j, _E.clutch_out_neg] += t_out * w_e_bar * dt
        if t_e < 0:
            energy[j, _E.ice_neg] += t_e * w_e_bar * dt
            energy[j, _E.ice_out_neg] += (t_e - p.e_inertia * (w_e1 - w_e0) / dt) * w_e_bar * dt
        if t_crank < 0:
            energy[j, _E.fead_neg] += t_crank * w_e_bar * dt
        if t_p1f != 0:
            energy[j, _E.p1f_mech] += t_p1f * w_e_bar * p.b_ratio * dt
            energy[j, _E.belt_loss] += (t_p1f * p.b_ratio - t_crank) * w_e_bar * dt
            if t_p1f < 0:
                energy[j, _E.p1f_neg] += t_p1f * w_e_bar * p.b_ratio * dt
            energy[j, _E.p1f_electric] += t_p1f * w_e_bar * p.b_ratio * dt  # ideal P1f machine
        # fired unless the engine only drags (fuel cut in over-run, seed 2.2.2)
        if t_e > -q[_Q.drag] * avail * (1 - 1e-12) and avail > 0:
            # the torque is given in the part of the step without a shift gap; in the gap
            # the unloaded engine idles
            interrupt = q[_Q.interrupt]
            fuel = (1.0 - interrupt) * engine_fuel(p, w_in, t_e / avail) + interrupt * p.e_idle_fuel
        elif not q[_Q.braking] > 0.5 and avail <= 0:
            fuel = p.e_idle_fuel
        w_e_end = w_e1
    elif clutch == SLIPPING:
        t_clutch = q[_Q.t_clutch]
        energy[j, _E.gearbox_loss] += gear_loss(p, w_in, t_clutch) * w_e_bar * dt
        energy[j, _E.engine_work] += t_e * p.e_idle_speed * dt
        energy[j, _E.engine_traction_work] += max(t_e, 0.0) * p.e_idle_speed * dt
        energy[j, _E.clutch_loss] += t_clutch * (p.e_idle_speed - w_e_bar) * dt
        fuel = engine_fuel(p, p.e_idle_speed, t_e)
        w_e_end = p.e_idle_speed
    else:
        engine_on = x[_X.engine_on] > 0.5
        fuel = p.e_idle_fuel if engine_on else 0.0
        w_e_end = p.e_idle_speed if engine_on else 0.0
    energy[j, _E.fuel_mass] += fuel * dt
    q[_Q.fuel] = fuel
    q[_Q.w_e_end] = w_e_end


@jit
def book_p4(p, veh, x, q, energy, j, dt):
    """The rear machine: shaft work, path loss, DC power from the map's DC current and its
    loss (into ``q``)."""
    t_m = q[_Q.t_m]
    p_p4 = 0.0
    loss = 0.0
    if t_m != 0.0:
        w_m_bar = 0.5 * (x[_X.v] + q[_Q.v1]) / veh.R * veh.i_r
        F_rear_drive = q[_Q.F_rear_drive]
        energy[j, _E.p4_mech] += t_m * w_m_bar * dt
        energy[j, _E.rear_path_loss] += (t_m - F_rear_drive * veh.R / veh.i_r) * w_m_bar * dt
        if t_m < 0:
            energy[j, _E.p4_neg] += t_m * w_m_bar * dt
            energy[j, _E.diff_rear_neg] += F_rear_drive * veh.R / veh.i_r * w_m_bar * dt
        if veh.ideal_p4:
            p_p4 = t_m * w_m_bar
        else:
            p_p4 = interp2(p.m_w0, p.m_dw, p.m_t0, p.m_dt, p.m_idc, w_m_bar, t_m) * p.m_vdc
            loss = p_p4 - t_m * w_m_bar
        energy[j, _E.p4_electric] += p_p4 * dt
        energy[j, _E.p4_loss] += (p_p4 - t_m * w_m_bar) * dt
        if p_p4 < 0:
            energy[j, _E.regen_electric] += p_p4 * dt
    q[_Q.p_p4] = p_p4
    q[_Q.loss] = loss


@jit
def motor_thermal(p, veh, x, q, dt):
    """First-order winding and magnet rises with the map file's K and tau (seed eq 3.95),
    exact over the step. K multiplies the loss the map file says it does (``/thermal``
    ``loss_basis``, in schema 1.1 the total: copper + iron + magnet); a decoupled machine
    (no torque asked) has none."""
    if not veh.use_p4 or veh.ideal_p4:
        return
    w_m_bar = 0.5 * (x[_X.v] + q[_Q.v1]) / veh.R * veh.i_r
    t_m = q[_Q.t_m]
    ci, ck, cs, cr = cell(p.m_w0, p.m_dw, p.m_t0, p.m_dt, p.m_K_w.shape[0], p.m_K_w.shape[1], w_m_bar, t_m)
    loss = bilinear(p.m_loss, ci, ck, cs, cr) if t_m != 0.0 else 0.0
    kw = bilinear(p.m_K_w, ci, ck, cs, cr)
    tw = bilinear(p.m_tau_w, ci, ck, cs, cr)
    km = bilinear(p.m_K_m, ci, ck, cs, cr)
    tm = bilinear(p.m_tau_m, ci, ck, cs, cr)
    if tw > 0 and not math.isnan(kw):
        x[_X.rise_w] = kw * loss + (x[_X.rise_w] - kw * loss) * math.exp(-dt / tw)
    if tm > 0 and not math.isnan(km):
        x[_X.rise_m] = km * loss + (x[_X.rise_m] - km * loss) * math.exp(-dt / tm)


@jit
def battery_step(p, c, j, veh, x, q, energy, dt):
    """The 48 V pack (seed eqs 4.2-4.4): current for the bus power, SoC by eq 4.2, the
    coulomb counters and the first-order cell temperature."""
    voc = q[_Q.voc]
    i_b = 0.0
    v_b = voc
    if veh.battery_model:
        soc = x[_X.soc]
        n_par = veh.n_par
        p_p4 = q[_Q.p_p4]
        # auxiliaries are shed when the battery cannot give their current (BMS limit)
        r_dis = interp1(p.c_soc0, p.c_dsoc, p.c_r_dis, soc) * p.c_series / n_par
        i_lim = interp1(p.c_soc0, p.c_dsoc, p.c_i_dis, soc) * n_par
        aux = min(c.aux_power[j], max((voc - r_dis * i_lim) * i_lim - max(p_p4, 0.0), 0.0))
        p_bus = p_p4 + aux
        r_pack = r_dis if p_bus >= 0 else interp1(p.c_soc0, p.c_dsoc, p.c_r_chg, soc) * p.c_series / n_par
        i_b = pack_current(voc, r_pack, p_bus)
        v_b = voc - r_pack * i_b
        x[_X.v_bus] = max(v_b, 0.5 * voc)
        energy[j, _E.aux_electric] += aux * dt
        energy[j, _E.battery_chemical] += voc * i_b * dt
        energy[j, _E.battery_loss] += r_pack * i_b * i_b * dt
        energy[j, _E.battery_charge_Ah] += i_b * dt / 3600.0
        # seed eq 4.2: discharging takes i / eta_c from the charge, charging stores eta_c i
        if i_b >= 0:
            soc -= i_b * dt / (p.c_eta_charge * veh.cap_As)
            energy[j, _E.battery_discharge_Ah_out] += i_b * dt / 3600.0
            energy[j, _E.battery_out] += voc * i_b * dt / p.c_eta_charge
            energy[j, _E.battery_terminal_out] += v_b * i_b * dt
        else:
            soc -= p.c_eta_charge * i_b * dt / veh.cap_As
            energy[j, _E.battery_charge_Ah_in] -= i_b * dt / 3600.0
            energy[j, _E.battery_in] -= p.c_eta_charge * voc * i_b * dt
            energy[j, _E.battery_terminal_in] -= v_b * i_b * dt
        x[_X.soc] = soc
        x[_X.soc_min] = min(x[_X.soc_min], soc)
        heat = r_pack * i_b * i_b
        rise_b = p.c_K * heat / (p.c_series * n_par)  # per-cell gain: every cell carries its share
        t0 = c.battery_temperature0[j]
        x[_X.t_batt] = t0 + rise_b + (x[_X.t_batt] - t0 - rise_b) * math.exp(-dt / p.c_tau)
    q[_Q.i_b] = i_b
    q[_Q.v_b] = v_b


@jit
def book_tyres(c, j, veh, x, q, energy, dt):
    """Tyre forces and the braking energies of seed eqs 2.19-2.34; the driver's error."""
    v_bar = 0.5 * (x[_X.v] + q[_Q.v1])
    a = q[_Q.a]
    R = veh.R
    F_x = veh.M * a + q[_Q.F_res] + q[_Q.F_gr]
    if F_x > 0:
        energy[j, _E.traction] += F_x * v_bar * dt
    F_br = q[_Q.F_brake] * c.brake_split_rear[j]
    # rear tyres: the P4 drive less its rotor's and the rear wheels' inertia forces, less the rear brakes
    F_xr = q[_Q.F_rear_drive] - reflected_inertia(veh.J_m, veh.i_r, R, 1.0) * a - 0.5 * reflected_inertia(veh.J_w, 1.0, R, 1.0) * a - F_br
    F_xf = F_x - F_xr
    if F_xf < 0:
        energy[j, _E.wheels_front_neg] += F_xf * v_bar * dt
    if F_xr < 0:
        energy[j, _E.wheels_rear_neg] += F_xr * v_bar * dt
    energy[j, _E.driver_sq_error] += q[_Q.e0] * q[_Q.e0] * dt


@jit
def record(veh, x, q, trace, j, row_index, t):
    """One row of the trace (before the speed moves on to the end of the step)."""
    row = trace[j, row_index]
    clutch = q[_Q.clutch]
    row[_T.t] = t
    row[_T.v_ref] = q[_Q.v_ref0]
    row[_T.v] = x[_X.v]
    row[_T.gear] = x[_X.gear]
    row[_T.clutch] = clutch
    row[_T.engine_speed] = q[_Q.w_e0]
    row[_T.engine_torque] = q[_Q.t_e]
    row[_T.fuel_rate] = q[_Q.fuel]
    row[_T.p4_speed] = 0.5 * (x[_X.v] + q[_Q.v1]) / veh.R * veh.i_r
    row[_T.p4_torque] = q[_Q.t_m]
    row[_T.p1f_torque] = q[_Q.t_p1f]
    row[_T.brake_force] = q[_Q.F_brake]
    row[_T.soc] = x[_X.soc]
    row[_T.battery_current] = q[_Q.i_b]
    row[_T.battery_voltage] = q[_Q.v_b]
    row[_T.winding_rise] = x[_X.rise_w]
    row[_T.magnet_rise] = x[_X.rise_m]
    row[_T.battery_temperature] = x[_X.t_batt]
    if q[_Q.electric] > 0.5:
        mode = MODE_ELECTRIC
    elif q[_Q.braking] > 0.5:
        mode = MODE_BRAKE
    else:
        mode = MODE_ENGINE if clutch != OPEN else MODE_STOP
    row[_T.mode] = mode
    row[_T.p4_torque_limit_max] = q[_Q.tmax_p4]
    row[_T.p4_torque_limit_min] = q[_Q.tmin_p4]
    row[_T.saturated] = q[_Q.sat]
