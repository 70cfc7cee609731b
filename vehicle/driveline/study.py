"""The chapter-6 study: modes, modal energy, FRFs, driveability indexes, sensitivity, the P4
axle's torque split and an active damping law (seed 6.3-6.6 and its future work).

``run_driveability_study`` builds the model per gear from the vehicle spec (chassis, tyre,
gearbox, driveline data, the P4 machine's rotor inertia and torque envelope from its map
file) and runs every analysis; ``write_driveability_report`` writes ``driveability.json``,
``driveability.h5``, ``driveability.md`` and the figures.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from p4base.units import KMH

from ..parameter_sets import GEARBOX_6AMT
from ..tyre import TyreModel
from .analysis import clusters, clutch_engagement, discretise, frf, indexes, simulate
from .model import Driveline, assemble, equivalent_mass

__all__ = ["DriveabilityStudy", "run_driveability_study"]

SPEED = 20 * KMH  # seed 6.3: the damped FRFs and Table 6.1 at 20 km/h
STEP_TORQUE = 150.0  # N m of engine torque in the step responses (Table 6.1; the seed's value is not given)
DT = 1e-3
FREQS = np.logspace(-2, np.log10(50.0), 1000)
SENSITIVITY = (0.3, 0.5, 0.7, 1.0, 1.4, 2.0)  # stiffness factors (Fig 6.11: -70 % ... +100 %)
SPEEDS_KMH = (20.0, 50.0, 80.0, 120.0)  # Fig 6.9
SPLITS = (0.0, 0.25, 0.5, 0.75, 1.0)
CLUTCH_SLIP_SPEED = 40.0  # rad/s the engine side turns faster than the disc after an upshift (about 380 rpm, assumed)
CLUTCH_RAMP_S = 0.4  # s for the clamp load to reach full (assumed)
CLUTCH_ENGINE_TORQUE = 50.0  # N m during the engagement (assumed)
UNSPRUNG = [131.4]  # kg, both axles: set from the spec's handling data by run_driveability_study
TIP_TORQUE = 180.0  # N m: a tip-in just below the engine's full load at 1465 rpm (192 N m), into the DMF's second stage
AD_CUTOFF_HZ = 2.0  # low-pass of the active damping law (a design choice, from a sweep of 1-8 Hz; the e-axle's ~13 Hz mode bounds the loop)
AD_MIN_DAMPING = 0.05  # the closed loop's least damping ratio below 50 Hz (a design margin; the open loop's is about 0.07)
AD_REFERENCE_LAG_S = 0.2  # the reference response's lag (a design choice, from a sweep of 0.05-0.2 s; the engine's is 0.15 s)


@dataclass
class DriveabilityStudy:
    gears: dict  # "1".."6" -> results
    p4: dict
    sensitivity: dict
    speeds: dict
    tip: dict
    freqs: np.ndarray
    params: dict = field(default_factory=dict)


def _gear_ratio(g: int) -> tuple[float, float]:
    return GEARBOX_6AMT.ratios[g - 1], GEARBOX_6AMT.final_drive


def _first_powertrain(names, f, u):
    """The first mode of cluster B (the shuffle) above the rigid rolling motion."""
    cl = clusters(names, u)
    for j in range(len(f)):
        if f[j] > 0.05 and cl[j] == "B":
            return j
    return None


def _gear(chassis, d, tyre, g, rear=None):
    tau_gb, tau_d = _gear_ratio(g)
    dl = assemble(chassis, d, tyre, tau_gb, tau_d, SPEED, rear=rear, unsprung_mass=UNSPRUNG[0])
    names, f, u = dl.modal_energy()
    keep = f > 0.05  # the rigid rolling motion is no mode of vibration
    A, B, C, D, _ = dl.state_space()
    h_damped = frf(A, B, C, D, FREQS)[0]
    Au, Bu, Cu, Du, _ = dl.state_space(damped=False)
    h_undamped = frf(Au, Bu, Cu, Du, FREQS)[0]
    m_e = equivalent_mass(chassis.mass, chassis.rolling_radius, tau_gb, tau_d, d)
    t = np.arange(0.0, 3.0, DT)
    u_step = np.where(t >= 0.1, STEP_TORQUE, 0.0)
    a, _ = simulate(dl, u_step, DT)
    j_b = _first_powertrain(names, f, u)
    return {
        "model": dl, "natural_frequencies_Hz": f[keep][:11], "modal_energy": u[:, keep][:, :11], "springs": names,
        "clusters": clusters(names, u)[int(np.argmax(keep)):][:11],
        "first_powertrain_Hz": float(f[j_b]) if j_b is not None else float("nan"),
        "frf_damped": h_damped, "frf_undamped": h_undamped,
        "low_frequency_gain": {"frf": float(abs(h_damped[0])), "eq_6_8": tau_gb * tau_d / (chassis.rolling_radius * m_e)},
        "equivalent_mass_kg": m_e, "step": {"time": t, "a_x": a, "torque": u_step},
        "indexes": indexes(t, a, 0.1),
    }  # fmt: skip


def _sensitivity(chassis, d, tyre):
    """Fig 6.11-6.12, 6.14: the first six frequencies and the 2nd-gear FRF as k_1, k_tm and
    k_s are scaled one at a time; the step response with k_1 and k_tm scaled together."""
    tau_gb, tau_d = _gear_ratio(2)
    out = {"factors": list(SENSITIVITY), "frequencies_Hz": {}, "frf": {}, "first_powertrain_Hz": {}}
    for name in ("k_1", "k_tm", "k_s"):
        fs, hs, fb = [], [], []
        for x in SENSITIVITY:
            dl = assemble(chassis, d, tyre, tau_gb, tau_d, SPEED, scale={name: x}, unsprung_mass=UNSPRUNG[0])
            names, f, u = dl.modal_energy()
            fs.append(f[f > 0.05][:6])
            j = _first_powertrain(names, f, u)
            fb.append(float(f[j]) if j is not None else float("nan"))
            A, B, C, D, _ = dl.state_space()
            hs.append(frf(A, B, C, D, FREQS)[0])
        out["frequencies_Hz"][name] = np.array(fs)
        out["frf"][name] = np.array(hs)
        out["first_powertrain_Hz"][name] = np.array(fb)
    t = np.arange(0.0, 3.0, DT)
    u = np.where(t >= 0.1, STEP_TORQUE, 0.0)
    steps = {}
    for x in (1.0, 0.8, 0.5):  # Fig 6.14: nominal, -20 %, -50 %
        dl = assemble(chassis, d, tyre, tau_gb, tau_d, SPEED, scale={"k_1": x, "k_tm": x}, unsprung_mass=UNSPRUNG[0])
        a, _ = simulate(dl, u, DT)
        steps[f"{x:g}"] = {"a_x": a, "indexes": indexes(t, a, 0.1)}
    out["steps"] = steps
    out["time"] = t
    return out


def _speeds(chassis, d, tyre):
    """Fig 6.9: the damped 2nd-gear FRF with the tyre linearised at several speeds."""
    tau_gb, tau_d = _gear_ratio(2)
    out = {}
    for v in SPEEDS_KMH:
        dl = assemble(chassis, d, tyre, tau_gb, tau_d, v * KMH, unsprung_mass=UNSPRUNG[0])
        A, B, C, D, _ = dl.state_space()
        out[f"{v:g}"] = frf(A, B, C, D, FREQS)[0]
    return out


def engine_torque(t, request, lag):
    """The engine's torque after a request history: a first-order lag (exact for a
    piecewise-constant request)."""
    out = np.zeros_like(t)
    dt = t[1] - t[0]
    g = math.exp(-dt / lag)
    for i in range(1, len(t)):
        out[i] = g * out[i - 1] + (1.0 - g) * request[i - 1]
    return out


def motor_torque(t, request, rate, t_max):
    """The machine's torque after a request: rate-limited and within its envelope."""
    out = np.zeros_like(t)
    dt = t[1] - t[0]
    target = np.clip(request, -t_max, t_max)
    for i in range(1, len(t)):
        out[i] = out[i - 1] + np.clip(target[i - 1] - out[i - 1], -rate * dt, rate * dt)
    return out


def _tip(chassis, d, tyre):
    """A tip-in and tip-out in 2nd gear (engine torque after its lag), linear and nonlinear
    (DMF second stage and friction)."""
    tau_gb, tau_d = _gear_ratio(2)
    dl = assemble(chassis, d, tyre, tau_gb, tau_d, SPEED, unsprung_mass=UNSPRUNG[0])
    t = np.arange(0.0, 5.0, DT)
    req = np.where((t >= 0.5) & (t < 3.0), TIP_TORQUE, 0.0)
    te = engine_torque(t, req, d.engine_lag)
    lin, tw_l = simulate(dl, te, DT)
    non, tw_n = simulate(dl, te, DT, nonlinear=True, d=d)
    return {"time": t, "request": req, "engine_torque": te, "a_linear": lin, "a_nonlinear": non, "twist_linear": tw_l,
            "twist_nonlinear": tw_n, "indexes_linear": indexes(t, lin, 0.5, t_end=3.0),
            "indexes_nonlinear": indexes(t, non, 0.5, t_end=3.0)}  # fmt: skip


def _p4(chassis, d, tyre, motor, rear_ratio):
    """Seed 6.5: the model with the rear axle (Fig 6.16), H_ICE and H_EMP4 (eqs 6.12-6.14),
    eq 6.11, the torque split k (eqs 6.15-6.16) in a tip-in, and an active damping law."""
    j_em = (float(motor.machine.get("inertia", 0.0)) if motor is not None else 0.0042) + d.rear_gear_inertia
    tau_gb, tau_d = _gear_ratio(2)
    dl = assemble(chassis, d, tyre, tau_gb, tau_d, SPEED, rear=(rear_ratio, j_em), unsprung_mass=UNSPRUNG[0])
    A, B, C, D, lay = dl.state_space()
    h_ice = frf(A, B, C, D, FREQS, 0)[0]
    h_em = frf(A, B, C, D, FREQS, 1)[0]
    m_e = equivalent_mass(chassis.mass, chassis.rolling_radius, tau_gb, tau_d, d, rear=(rear_ratio, j_em))
    R = chassis.rolling_radius
    omega_m = rear_ratio * SPEED / R
    t_max = float(np.nan_to_num(motor.torque_max(omega_m))) if motor is not None else 1e9
    t = np.arange(0.0, 3.0, DT)
    t_req = 0.5
    ground = TIP_TORQUE * tau_gb * tau_d  # the driver's request at the wheels [N m]
    req = np.where(t >= t_req, ground, 0.0)
    split = []
    for k in SPLITS:
        te = engine_torque(t, (1 - k) * req / (tau_gb * tau_d), d.engine_lag)
        asked = k * ground / rear_ratio
        tm = motor_torque(t, k * req / rear_ratio, d.motor_torque_rate, t_max)  # clipped to the envelope
        a, _ = simulate(dl, np.column_stack([te, tm]), DT)
        h_req = (1 - k) / (tau_gb * tau_d) * h_ice + k / rear_ratio * h_em  # eq 6.17
        split.append({"k": k, "a_x": a, "engine_torque": te, "motor_torque": tm, "indexes": indexes(t, a, t_req),
                      "frf_request": h_req, "motor_request_Nm": asked, "motor_within_envelope": bool(asked <= t_max),
                      "k_realised": float(min(asked, t_max) * rear_ratio / ground)})  # fmt: skip
    damping = _active_damping(dl, lay, tau_gb, tau_d, R, rear_ratio, t, req, d, t_max, t_req)
    return {
        "model": dl, "frf_ice": h_ice, "frf_emp4": h_em, "rotor_inertia": j_em, "equivalent_mass_kg": m_e,
        "low_frequency_gain_ice": float(abs(h_ice[0])), "eq_6_11": tau_gb * tau_d / (R * m_e),
        "low_frequency_gain_emp4": float(abs(h_em[0])), "eq_6_11_emp4": rear_ratio / (R * m_e),
        "split": split, "time": t, "active_damping": damping, "motor_torque_max_Nm": t_max, "motor_speed_rad_s": omega_m,
    }  # fmt: skip


def tracking_loop(A, B, C, D, gain: float, cutoff_hz: float):
    """The closed loop of the active damping law: the machine's torque z follows
    gain (a_ref - a_x) through a first-order low-pass at ``cutoff_hz``; inputs (engine torque,
    a_ref), output a_x. With the filter there is no algebraic loop through D."""
    wc = 2 * np.pi * cutoff_hz
    N = A.shape[0]
    A2 = np.zeros((N + 1, N + 1))
    A2[:N, :N] = A
    A2[:N, N] = B[:, 1]
    A2[N, :N] = -wc * gain * C[0]
    A2[N, N] = -wc * (1.0 + gain * D[0, 1])
    B2 = np.zeros((N + 1, 2))
    B2[:N, 0] = B[:, 0]
    B2[N, 0] = -wc * gain * D[0, 0]
    B2[N, 1] = wc * gain
    C2 = np.concatenate([C[0], [D[0, 1]]])[None, :]
    D2 = np.array([[D[0, 0], 0.0]])
    return A2, B2, C2, D2


def _run_linear(A, B, C, D, u):
    phi, gam = discretise(A, B, DT)
    x = np.zeros(A.shape[0])
    y = np.empty(len(u))
    z = np.empty(len(u))
    for i in range(len(u)):
        y[i] = C[0] @ x + D[0] @ u[i]
        z[i] = x[-1]
        x = phi @ x + gam @ u[i]
    return y, z


def _active_damping(dl: Driveline, lay, tau_gb, tau_d, R, rear_ratio, t, req, d, t_max, t_req):
    """Beyond the seed (its future work): the engine answers the driver's whole request
    (after its lag) and the P4 machine makes the car follow a reference acceleration,
    T_m = LP[g (a_ref - a_x)], a_ref the request's acceleration at the low-frequency gain
    (T_req / (R m_e)) through a first-order lag of ``AD_REFERENCE_LAG_S`` (a smooth target:
    the sweep found a reference slower than the engine best), a_x the body's acceleration (the stability control's accelerometer), LP a
    first-order low-pass at ``AD_CUTOFF_HZ``. The machine fills the engine's lag and pulls
    back on an overshoot. The gain is the one of a sweep with the lowest tip-in VDV whose
    response is no slower and whose torque and torque rate stay within the machine's limits."""
    A, B, C, D, _ = dl.state_space()
    m_e = equivalent_mass_from(dl)
    te = engine_torque(t, req / (tau_gb * tau_d), d.engine_lag)
    a_ref = engine_torque(t, req / (R * m_e), AD_REFERENCE_LAG_S)
    u = np.column_stack([te, a_ref])
    base, _ = _run_linear(A, B[:, :1], C, D[:, :1], te[:, None])
    ix0 = indexes(t, base, t_req)
    unit = m_e * R / rear_ratio  # N m at the shaft per m/s^2 at the car
    gains = np.linspace(0.0, 1.0, 51) * unit
    rows = []
    for g in gains:
        loop = tracking_loop(A, B, C, D, g, AD_CUTOFF_HZ)
        lam = np.linalg.eigvals(loop[0])
        osc = lam[(np.abs(lam.imag) > 1e-6) & (np.abs(lam.imag) < 2 * np.pi * 50.0)]
        # stable with a margin: every oscillatory mode below 50 Hz keeps AD_MIN_DAMPING (the rigid rolling motion's zero stays)
        stable = bool(np.max(lam.real) < 1e-9 and (osc.size == 0 or np.min(-osc.real / np.abs(osc)) >= AD_MIN_DAMPING))
        if not stable:  # the e-axle's torsional mode (~13 Hz, lightly damped) bounds the loop gain
            rows.append((g, None, None, None, False))
            continue
        a, tm = _run_linear(*loop, u) if g > 0 else (base, np.zeros_like(t))
        ix = indexes(t, a, t_req)
        ok = (np.max(np.abs(tm)) <= t_max and np.max(np.abs(np.diff(tm))) / DT <= d.motor_torque_rate
              and ix["response_time_s"] is not None and ix["response_time_s"] <= ix0["response_time_s"] * (1 + 1e-6))  # fmt: skip
        rows.append((g, a, tm, ix, ok))
    feasible = [r for r in rows if r[4]]
    g, a, tm, ix, _ = min(feasible, key=lambda r: r[3]["vdv_m_s1_75"])
    return {
        "gain_Nm_per_m_s2": float(g), "cutoff_Hz": AD_CUTOFF_HZ, "reference_lag_s": AD_REFERENCE_LAG_S,
        "gains": gains, "vdv_by_gain": np.array([r[3]["vdv_m_s1_75"] if r[3] else np.nan for r in rows]),
        "kick_by_gain": np.array([r[3]["kick_m_s2"] if r[3] else np.nan for r in rows]),
        "feasible_by_gain": np.array([r[4] for r in rows]),
        "largest_stable_gain": float(max(r[0] for r in rows if r[1] is not None)),
        "a_without": base, "a_with": a, "a_reference": a_ref, "motor_torque": tm, "engine_torque": te,
        "indexes": {"without": ix0, "with": ix},
        "motor_torque_peak_Nm": float(np.max(np.abs(tm))), "motor_torque_rate_peak_Nm_s": float(np.max(np.abs(np.diff(tm))) / DT),
        "within_envelope": bool(np.max(np.abs(tm)) <= t_max), "within_rate": bool(np.max(np.abs(np.diff(tm))) / DT <= d.motor_torque_rate),
    }  # fmt: skip


def equivalent_mass_from(dl: Driveline) -> float:
    """m_e of the assembled model: the rigid rolling motion's kinetic energy per unit speed
    squared, r^T M r (equals eqs 6.9 and 6.11; the tests compare them)."""
    r = dl.rigid_mode()
    return float(r @ dl.M @ r)


def _clutch(chassis, d, tyre):
    """A clutch engagement in 2nd gear at 20 km/h (seed eqs 6.2-6.3, Fig 6.4b's gearshift):
    the engine side turns CLUTCH_SLIP_SPEED faster than the disc, the clamp load rises to full
    in CLUTCH_RAMP_S, the engine gives CLUTCH_ENGINE_TORQUE."""
    tau_gb, tau_d = _gear_ratio(2)
    args = (chassis, d, tyre, tau_gb, tau_d, SPEED)
    stuck = assemble(*args, unsprung_mass=UNSPRUNG[0], clutch="stuck")
    slipping = assemble(*args, unsprung_mass=UNSPRUNG[0], clutch="slipping")
    t = np.arange(0.0, 2.0, DT)
    cap_max = d.clutch_faces * d.clutch_friction * d.clutch_clamp_load * d.clutch_radius  # eq 6.2 with c_c2 = 1
    cap = cap_max * np.clip(t / CLUTCH_RAMP_S, 0.0, 1.0)
    out = clutch_engagement(stuck, slipping, np.full_like(t, CLUTCH_ENGINE_TORQUE), cap, DT, CLUTCH_SLIP_SPEED)
    i_lock = int(np.argmax(out["stuck"] > 0)) if out["stuck"].any() else None
    after = out["a_x"][i_lock:] if i_lock is not None else out["a_x"]
    return {**out, "time": t, "capacity": cap, "capacity_max_Nm": cap_max,
            "lock_time_s": float(t[i_lock]) if i_lock is not None else None,
            "peak_a_x_after_lock_m_s2": float(after.max()), "kick_after_lock_m_s2": float(after.max() - after[np.argmax(after):].min())}  # fmt: skip


def run_driveability_study(spec, motor=None, progress=None) -> DriveabilityStudy:
    """Every analysis of seed 6.3-6.5 on the spec's car (``motor`` a MotorMaps or None)."""
    from .spec import DrivelineSpec

    d = getattr(spec, "driveline", None) or DrivelineSpec()
    tyre = TyreModel.load(spec.handling.tyre_file)
    tick = progress or (lambda i, n, label: None)
    UNSPRUNG[0] = spec.handling.unsprung_mass
    gears = {}
    for g in range(1, 7):
        tick(g - 1, 10, f"gear {g}")
        gears[str(g)] = _gear(spec.chassis, d, tyre, g)
    tick(6, 10, "sensitivity")
    sens = _sensitivity(spec.chassis, d, tyre)
    tick(7, 10, "speeds")
    speeds = _speeds(spec.chassis, d, tyre)
    tick(8, 10, "tip-in")
    tip = _tip(spec.chassis, d, tyre)
    tick(9, 10, "P4 axle")
    p4 = _p4(spec.chassis, d, tyre, motor, spec.rear_axle.ratio)
    tip["clutch"] = _clutch(spec.chassis, d, tyre)
    tick(10, 10, "done")
    return DriveabilityStudy(gears, p4, sens, speeds, tip, FREQS, {"speed_kmh": SPEED / KMH, "step_torque_Nm": STEP_TORQUE})
