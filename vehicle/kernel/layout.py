"""What the kernel works on: the plant's tables, the configurations, its state and its outputs.

Every array the kernel fills has named columns: ``ENERGY_TERMS`` (accumulated per
configuration), ``TRACE_FIELDS`` (the recorded time histories), ``FINAL_FIELDS`` (end
states), and inside a step the persistent state ``STATE_FIELDS`` and the step's quantities
``STEP_FIELDS``; ``_E``, ``_T``, ``_X`` and ``_Q`` give their column numbers by name.
"""

from __future__ import annotations

from typing import NamedTuple

import numpy as np

__all__ = [
    "ENERGY_TERMS", "ENERGY_UNITS", "FINAL_FIELDS", "STATE_FIELDS", "STEP_FIELDS", "TRACE_FIELDS", "TRACE_UNITS", "Configs", "Plant",
    "Vehicle",
]  # fmt: skip


def _index(name: str, fields: tuple):
    return NamedTuple(name, [(f, int) for f in fields])(*range(len(fields)))


# Energy terms [J], accumulated over a run (one row per configuration).
ENERGY_TERMS = (
    # work put in
    "engine_work",  # int T_ice w_ice (brake torque; negative in over-run: the drag)
    "engine_traction_work",  # int max(T_ice, 0) w_ice: the engine's positive (fired) work
    "engine_sync_work",  # engine spin-up at shifts and restarts (see module docstring)
    "p4_mech",  # int T_p4 w_p4, shaft work of the rear machine (negative when generating)
    "p1f_mech",  # int T_p1f w_p1f
    # stored
    "kinetic_vehicle",  # M (v_end^2 - v_0^2) / 2
    "kinetic_rotating",  # wheels, engine (with its jumps), motors, belt drive
    # dissipated or given to the surroundings
    "road_load",  # int (f0 + f1 V + f2 V^2) V
    "grade",  # int M g sin(alpha) V (potential energy)
    "brake_front",
    "brake_rear",
    "gearbox_loss",  # front gearbox and final drive
    "rear_path_loss",  # rear reduction and differential
    "belt_loss",
    "clutch_loss",  # launch slip, synchronisation at shifts, engine spin-down
    "standstill_hold",  # work of the reaction that stops the car within its last step (a source)
    # fuel and electricity
    "fuel_mass",  # kg
    "fuel_energy",  # fuel mass x lower heating value
    "p4_electric",  # int V i_dc (DC side of the P4 inverter)
    "p4_loss",  # motor copper + iron loss from the map
    "p1f_electric",
    "aux_electric",
    "battery_chemical",  # int V_oc I (what the cells give)
    "battery_loss",  # int R I^2
    "battery_charge_Ah",  # int I dt / 3600 (coulomb count, positive discharging)
    "battery_discharge_Ah_out",  # int max(I, 0) dt / 3600
    "battery_charge_Ah_in",  # int max(-I, 0) dt / 3600
    "battery_out",  # int V_oc I / eta_c, I > 0: stored energy drawn (consumed; eq 4.2's charge times V_oc)
    "battery_in",  # int eta_c V_oc |I|, I < 0: energy stored (recovered)
    "battery_terminal_out",  # int max(V I, 0) dt at the terminals
    "battery_terminal_in",  # int max(-V I, 0) dt
    # the energies of seed eqs 2.18-2.34, each integrated only where its torque/force < 0
    "traction",  # int max(F_x, 0) V: positive tyre work (the balance's reference)
    "wheels_front_neg",  # eq 2.19 / 2.34
    "wheels_rear_neg",  # eq 2.29
    "clutch_out_neg",  # eq 2.20
    "fead_neg",  # eq 2.21 (crankshaft side of the belt)
    "p1f_neg",  # eq 2.22
    "diff_rear_neg",  # eq 2.30
    "p4_neg",  # eq 2.31
    "ice_neg",  # eq 2.32
    "ice_out_neg",  # eq 2.33
    "regen_electric",  # int V i_dc where i_dc < 0 (energy into the battery side)
    "driver_sq_error",  # int e^2 dt (speed error, for the RMS)
    "driver_max_error",  # max |e| on the cycle's own samples (m/s)
    "time_followed",  # time where the powertrain could follow (not saturated)
    "distance",  # m, driven: int V dt
    "p4_overspeed_time",  # s moving with the rear machine past its map's speed (it gives no torque there)
)
_E = _index("EnergyIndex", ENERGY_TERMS)

TRACE_FIELDS = (
    "t", "v_ref", "v", "gear", "clutch", "engine_speed", "engine_torque", "fuel_rate", "p4_speed",
    "p4_torque", "p1f_torque", "brake_force", "soc", "battery_current", "battery_voltage", "winding_rise",
    "magnet_rise", "battery_temperature", "mode", "p4_torque_limit_max", "p4_torque_limit_min", "saturated",
)  # fmt: skip
_T = _index("TraceIndex", TRACE_FIELDS)
TRACE_UNITS = {
    "t": "s", "v_ref": "m/s", "v": "m/s", "gear": "1", "clutch": "1", "engine_speed": "rad/s", "engine_torque": "N m",
    "fuel_rate": "kg/s", "p4_speed": "rad/s", "p4_torque": "N m", "p1f_torque": "N m", "brake_force": "N", "soc": "1",
    "battery_current": "A", "battery_voltage": "V", "winding_rise": "K", "magnet_rise": "K", "battery_temperature": "degC",
    "mode": "1", "p4_torque_limit_max": "N m", "p4_torque_limit_min": "N m", "saturated": "1",
}  # fmt: skip
# every energy term is in J but these
ENERGY_UNITS = {
    name: {"fuel_mass": "kg", "battery_charge_Ah": "Ah", "battery_discharge_Ah_out": "Ah", "battery_charge_Ah_in": "Ah",
           "driver_sq_error": "m^2/s", "driver_max_error": "m/s", "time_followed": "s", "distance": "m",
           "p4_overspeed_time": "s"}.get(name, "J")
    for name in ENERGY_TERMS
}  # fmt: skip

# clutch states and modes in the trace
OPEN, LOCKED, SLIPPING = 0, 1, 2
MODE_STOP, MODE_ENGINE, MODE_ELECTRIC, MODE_BRAKE = 0, 1, 2, 3


class Plant(NamedTuple):
    """Tables and constants shared by every configuration of a batch (SI units; regular
    axes given by their first value and step)."""

    # engine: fuel table over (speed, brake torque >= 0), curves over speed
    e_w0: float
    e_dw: float
    e_t0: float
    e_dt: float
    e_fuel: np.ndarray  # kg/s, (n_w, n_t)
    e_tmax: np.ndarray  # N m, (n_w,)
    e_drag: np.ndarray  # N m, friction torque (positive), (n_w,)
    e_idle_speed: float
    e_idle_fuel: float  # kg/s
    e_speed_max: float
    e_inertia: float
    e_marginal_fuel: float  # kg/J, fuel for 1 J of extra brake work (Willans slope)
    fuel_lhv: float  # J/kg
    fuel_density: float  # kg/l
    # front gearbox and final drive
    g_ratios: np.ndarray
    g_final: float
    g_eta: float  # mesh x final-drive efficiency
    g_drag0: float
    g_drag_w: float
    g_up: float
    g_down: float
    g_shift_time: float
    # rear machine (P4) from the map file
    m_w0: float
    m_dw: float
    m_t0: float
    m_dt: float
    m_idc: np.ndarray  # A, (n_w, n_t)
    m_loss: np.ndarray  # W, the loss the thermal K multiplies (the map file's loss_basis)
    m_tmax: np.ndarray  # N m on the speed axis
    m_tmin: np.ndarray
    m_up0: float  # inverse DC-current tables (seed eq 4.5)
    m_dup: float
    m_t_up: np.ndarray
    m_down0: float
    m_ddown: float
    m_t_down: np.ndarray
    m_K_w: np.ndarray  # winding K [K/W] and tau [s]
    m_tau_w: np.ndarray
    m_K_m: np.ndarray  # magnet
    m_tau_m: np.ndarray
    m_vdc: float
    m_inertia: float
    m_speed_max: float
    # P1f machine and belt (seed 2.2.3)
    b_ratio: float
    b_radius: float
    b_tension: float
    b_stiffness: float
    b_wrap: float
    b_hysteresis: float
    b_inertia: float  # belt drive system incl. the P1f rotor, at the motor shaft
    p1f_tmax: float
    p1f_tmin: float
    p1f_pmax: float
    # battery cell (seed 4.2.2), tables over SoC on a regular axis
    c_soc0: float
    c_dsoc: float
    c_voc: np.ndarray  # V per cell
    c_r_dis: np.ndarray  # Ohm per cell
    c_r_chg: np.ndarray
    c_i_dis: np.ndarray  # A per cell, discharge limit (positive)
    c_i_chg: np.ndarray  # A per cell, charge limit (positive number)
    c_capacity_Ah: float
    c_series: float
    c_eta_charge: float
    c_K: float  # K/W per cell, first-order battery thermal model
    c_tau: float  # s
    # energy management thresholds (seed 4.3.1), membership functions
    ems_soc_trac_full: float
    ems_soc_trac_zero: float
    ems_soc_regen_full: float
    ems_soc_regen_zero: float
    ems_motor_full: float  # degC
    ems_motor_zero: float
    ems_batt_full: float
    ems_batt_zero: float
    ems_engine_min_off: float  # s: the engine stays on at least this long once started


class Configs(NamedTuple):
    """One entry per configuration of a batch (every field an array of the same length)."""

    mass: np.ndarray
    f0: np.ndarray
    f1: np.ndarray
    f2: np.ndarray
    radius: np.ndarray
    wheel_inertia: np.ndarray  # all four wheels
    wheelbase: np.ndarray
    cg_to_front: np.ndarray
    cg_height: np.ndarray
    friction: np.ndarray
    brake_split_rear: np.ndarray
    rear_ratio: np.ndarray
    rear_eta: np.ndarray
    use_p4: np.ndarray  # 1: the rear machine is used (vehicle.strategies)
    use_p1f: np.ndarray  # 1: the belt starter-generator is used
    battery_model: np.ndarray  # 1: SoC, battery limits, deratings, envelope at the battery voltage
    electric_drive: np.ndarray  # 1: pure electric below V_max,PE allowed (seed 4.3.2)
    friction_brakes: np.ndarray  # 1 = on, 0 = off (seed 2.3 study)
    clutch_open_braking: np.ndarray  # 1 = open the clutch when braking electrically
    start_stop: np.ndarray  # 1 = engine off when not needed
    ideal_p4: np.ndarray  # 1 = lossless, unlimited P4 (seed 2.3 assumption)
    ideal_p1f: np.ndarray
    max_electric_speed: np.ndarray  # V_max,PE [m/s] (seed 4.3.2)
    n_parallel: np.ndarray  # battery strings in parallel
    soc0: np.ndarray  # initial state of charge (0-1)
    aux_power: np.ndarray  # W on the 48 V bus
    kp: np.ndarray  # driver proportional gain [1/s]
    ki: np.ndarray  # driver integral gain [1/s^2]
    coolant_temperature: np.ndarray  # degC, motor thermal model reference
    battery_temperature0: np.ndarray  # degC (and its ambient)
    motor_rise0: np.ndarray  # initial winding rise above coolant [K]
    track_above: np.ndarray  # m/s: the driver's max error counts where the reference is above it
    brake_only: np.ndarray  # 1: seed 2.3 ramps: never throttle, engine in fuel cut, the machine may motor to hold the ramp
    split_law: np.ndarray  # how the P4 shares traction with the engine: 0 never (the rules), 1 ECMS, 2 prescribed per step (u_tm, u_el)
    ecms_s: np.ndarray  # ECMS equivalence factor s [-]: fuel-equivalent cost s P_dc / LHV of the P4's DC power

FINAL_FIELDS = ("v", "soc", "winding_rise", "magnet_rise", "battery_temperature", "engine_kinetic", "gear", "soc_min", "soc_at_snapshot")

# the state carried from step to step (one configuration)
STATE_FIELDS = (
    "v",  # vehicle speed [m/s]
    "gear", "shift_left", "since_shift",  # engaged gear, time left of the shift gap, since the last shift [s]
    "integ",  # driver's integral of the speed error [m]
    "e_max",  # largest tracking error so far [m/s]
    "F_trac_prev",  # drive force the engine was asked for in the last step (shift logic) [N]
    "engine_on", "engine_on_time", "w_e_prev",  # engine running (0/1), for how long [s], its speed at the end of the last step
    "soc", "soc_min", "snap_soc",
    "v_bus",  # battery terminal voltage of the last step (the P4 inverter's DC link) [V]
    "rise_w", "rise_m",  # winding and magnet rise above the coolant [K]
    "t_batt",  # battery temperature [degC]
)  # fmt: skip
_X = _index("StateIndex", STATE_FIELDS)

# the quantities of one step, written by one part of the kernel and read by the next
STEP_FIELDS = (
    "v_ref0", "v_ref1", "alpha",  # reference speeds at the ends of the step, slope angle
    "interrupt", "ratio",  # share of the step in a shift gap; engaged total ratio
    "e0", "a_dem", "v_pred", "F_res", "F_gr", "braking",  # driver: error, demand; road load and grade at the predicted speed
    "w_m", "voc", "tmax_p4", "tmin_p4",  # P4 speed, pack open-circuit voltage, P4 torque limits
    "w_in", "can_lock", "electric", "clutch",  # gearbox input speed if locked; mode and clutch
    "w_e0", "J_front", "M_eff", "F_need",  # engine speed in the step, inertia and mass seen at the wheels, drive force needed
    "t_e", "t_crank", "t_p1f", "t_m", "t_clutch", "F_brake", "drag", "avail",  # the torque split
    "F_front_drive", "F_rear_drive", "a", "v1", "hold", "sat",  # the plant's response
    "fuel", "w_e_end", "p_p4", "loss", "i_b", "v_b",  # fuel flow, engine speed at the end, P4 DC power and loss, battery
    "u_tm", "u_el",  # the split law's P4 torque while the engine drives, and pure electric (1) or not: prescribed or chosen
)  # fmt: skip
_Q = _index("StepIndex", STEP_FIELDS)


class Vehicle(NamedTuple):
    """The constants of one configuration, gathered once per run (SI units)."""

    M: float  # mass
    R: float  # rolling radius
    i_r: float  # rear ratio
    eta_r: float  # rear-path efficiency
    J_w: float  # wheels
    J_m: float  # P4 rotor (0 without the P4)
    J_e: float  # crankshaft, flywheel and (P1f) the belt-driven rotor
    n_par: float  # battery strings in parallel
    cap_As: float  # pack capacity [A s]
    belt_limit: float  # largest crank torque of the belt
    wheelbase: float
    cg_to_front: float
    cg_height: float
    mu: float
    use_p4: bool
    use_p1f: bool
    ideal_p4: bool
    ideal_p1f: bool
    battery_model: bool
    electric_drive: bool
    brake_only: bool
    start_stop: bool
    friction_brakes: bool
    clutch_open_braking: bool
    split_law: int  # Configs.split_law
