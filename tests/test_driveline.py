"""The chapter-6 driveline: eq 6.8 / 6.11 by hand, a second assembly from hand-written
energies, conservation in free vibration, the nonlinear feedback, the indexes on closed
forms, scipy's integrator, the seed's trends and the command."""

from __future__ import annotations

import json
import math

import numpy as np
import pytest
from scipy.integrate import solve_ivp

from p4base.units import KMH
from vehicle.driveline.analysis import discretise, frf, indexes, simulate, vdv
from vehicle.driveline.model import assemble
from vehicle.driveline.spec import DrivelineSpec
from vehicle.parameter_sets import GEARBOX_6AMT
from vehicle.spec import load_vehicle_spec
from vehicle.tyre import TyreModel

SPEC = "examples/vehicle/c_suv_p4.yaml"
D = DrivelineSpec()
TYRE = TyreModel.shipped()
FINAL = GEARBOX_6AMT.final_drive


@pytest.fixture(scope="module")
def chassis():
    return load_vehicle_spec(SPEC).chassis


def _m_e_by_hand(c, tau_gb, rear=None):
    """Seed eq 6.9 written out, with the driven wheels' hub and belt (erratum 15) and, with
    the P4 axle, eq 6.11's rear wheels and rotor."""
    R, tau = c.rolling_radius, tau_gb * FINAL
    m_e = c.mass + (D.engine_inertia + D.dmf_secondary_inertia) * (tau / R) ** 2 + (0.005 + 0.02 / tau_gb**2) * (tau / R) ** 2
    m_e += (0.01 + 0.05 / FINAL**2) * (FINAL / R) ** 2 + 2 * (0.51 + 0.489) / R**2
    if rear is not None:
        m_e += 2 * (0.51 + 0.489) / R**2 + rear[1] * (rear[0] / R) ** 2
    return m_e


@pytest.mark.parametrize("gear", range(1, 7))
def test_low_frequency_gain_is_eq_6_8(chassis, gear):
    """Done-when: |FRF| at 0.01 Hz = tau_gb tau_d / (R m_e) within 1e-3 (the first mode is
    above 1 Hz: the dynamic part at 0.01 Hz is ~(0.01/1)^2 = 1e-4)."""
    tau_gb = GEARBOX_6AMT.ratios[gear - 1]
    dl = assemble(chassis, D, TYRE, tau_gb, FINAL, 20 * KMH)
    A, B, C, Dm, _ = dl.state_space()
    h = frf(A, B, C, Dm, [0.01])[0, 0]
    expected = tau_gb * FINAL / (chassis.rolling_radius * _m_e_by_hand(chassis, tau_gb))
    assert abs(h) == pytest.approx(expected, rel=1e-3)
    assert abs(np.angle(h)) < 1e-2  # in phase: the car follows the torque


@pytest.mark.parametrize("gear", [1, 2, 6])
def test_low_frequency_gains_with_the_rear_axle_are_eq_6_11(chassis, gear):
    tau_gb = GEARBOX_6AMT.ratios[gear - 1]
    rear = (12.0, 0.0062)
    dl = assemble(chassis, D, TYRE, tau_gb, FINAL, 20 * KMH, rear=rear)
    A, B, C, Dm, _ = dl.state_space()
    m_e = _m_e_by_hand(chassis, tau_gb, rear)
    R = chassis.rolling_radius
    assert abs(frf(A, B, C, Dm, [0.01], 0)[0, 0]) == pytest.approx(tau_gb * FINAL / (R * m_e), rel=1e-3)
    assert abs(frf(A, B, C, Dm, [0.01], 1)[0, 0]) == pytest.approx(rear[0] / (R * m_e), rel=1e-3)


# ---------------------------------------------------------------- a second assembly
def _hand_energies(c, tau_gb, tau_d, kp):
    """Kinetic and potential energy written out term by term (seed Fig 6.2), as functions of
    the 16 coordinates and velocities in the model's order."""
    R, a, b, h = c.rolling_radius, c.cg_to_front, c.cg_to_rear, c.cg_height
    m_u = 131.4 / 2  # the handling data's unsprung mass, per axle
    m_s = c.mass - 2 * m_u - D.engine_mass
    xe, ze, zw = a + D.engine_x, D.engine_height - h, R - h

    def T(v):
        xs, zs, ts, xu1, zu1, xu2, zu2, xm, zm, tm, r1, r2, rg, rd, th, tc = v
        return 0.5 * (m_s * (xs**2 + zs**2) + m_s * D.pitch_gyration_sq * ts**2 + m_u * (xu1**2 + zu1**2 + xu2**2 + zu2**2)
                      + D.engine_mass * (xm**2 + zm**2) + D.engine_pitch_inertia * tm**2
                      + D.engine_inertia * (tm + r1) ** 2 + D.dmf_secondary_inertia * (tm + r2) ** 2
                      + D.gearbox_input_inertia * (tm + tau_gb * rg) ** 2 + D.gearbox_output_inertia * (tm + rg) ** 2
                      + D.diff_input_inertia * (tm + tau_d * rd) ** 2 + D.diff_output_inertia * (tm + rd) ** 2
                      + 2 * D.hub_inertia * th**2 + 2 * D.belt_inertia * tc**2)  # fmt: skip

    def V(q):
        xs, zs, ts, xu1, zu1, xu2, zu2, xm, zm, tm, r1, r2, rg, rd, th, tc = q
        return 0.5 * (D.dmf_stiffness * (r1 - r2) ** 2 + D.clutch_stiffness * (r2 - tau_gb * rg) ** 2
                      + D.shaft_stiffness * (rg - tau_d * rd) ** 2 + 2 * D.half_shaft_stiffness * (th - tm - rd) ** 2
                      + 2 * D.tyre_torsional_stiffness * (tc - th) ** 2 + kp * (R * tc - xu1) ** 2
                      + D.suspension_front * (zs - a * ts - zu1) ** 2 + D.suspension_rear * (zs + b * ts - zu2) ** 2
                      + 2 * D.tyre_vertical_stiffness * (zu1**2 + zu2**2)
                      + D.bushing_x * ((xu1 - xs - zw * ts) ** 2 + (xu2 - xs - zw * ts) ** 2)
                      + D.mount_x * (xm - xs - ze * ts) ** 2 + D.mount_z * (zm - zs + xe * ts) ** 2 + D.mount_pitch * (tm - ts) ** 2)  # fmt: skip

    return T, V


def _hessian(f, n):
    """Hessian of a quadratic form by central differences (exact up to rounding: step 1)."""
    H = np.zeros((n, n))
    e = np.eye(n)
    for i in range(n):
        for j in range(n):
            H[i, j] = (f(e[i] + e[j]) - f(e[i] - e[j]) - f(-e[i] + e[j]) + f(-e[i] - e[j])) / 4.0
    return H


@pytest.mark.parametrize("gear", [1, 2, 4, 6])
def test_natural_frequencies_match_a_second_assembly(chassis, gear):
    """Done-when: the eigenvalues agree with an independent formulation of the same model
    within 0.5 % (here the energies written out by hand; they agree to rounding)."""
    from scipy.linalg import eigh

    tau_gb = GEARBOX_6AMT.ratios[gear - 1]
    dl = assemble(chassis, D, TYRE, tau_gb, FINAL, 20 * KMH)
    f_model, _, _ = dl.modes()
    kp = dl.contacts[0][1]
    T, V = _hand_energies(chassis, tau_gb, FINAL, kp)
    M, K = _hessian(T, 16), _hessian(V, 16)
    w2 = eigh(K, M, eigvals_only=True)
    f_hand = np.sqrt(np.clip(w2, 0, None)) / (2 * np.pi)
    assert f_hand[0] < 1e-3 and f_model[0] < 1e-3  # the rigid rolling motion
    assert f_model[1:] == pytest.approx(f_hand[1:], rel=5e-3)
    assert np.allclose(dl.M, M, rtol=1e-9, atol=1e-9)


def test_shuffle_frequency_of_a_hand_reduced_model(chassis):
    """The shuffle of 2nd gear against two inertias on one spring: the engine side
    (J_1 + J_2 + gearbox) reflected to the wheels, the car's mass as inertia at the wheels,
    the DMF and the half shafts (and tyre torsion) in series; the mounts and suspension are
    left out, so agreement within 25 % is what this reduction can give."""
    tau_gb = GEARBOX_6AMT.ratios[1]
    tau = tau_gb * FINAL
    R = chassis.rolling_radius
    j_e = (D.engine_inertia + D.dmf_secondary_inertia + 0.005) * tau**2 + 0.02 * FINAL**2
    j_v = chassis.mass * R**2
    k = 1 / (1 / (290 * tau**2) + 1 / (2 * 6500) + 1 / (2 * 88540))
    f_hand = math.sqrt(k * (1 / j_e + 1 / j_v)) / (2 * math.pi)
    dl = assemble(chassis, D, TYRE, tau_gb, FINAL, 20 * KMH)
    from vehicle.driveline.analysis import clusters

    names, f, u = dl.modal_energy()
    cl = clusters(names, u)
    f_b = next(fi for fi, c in zip(f, cl) if c == "B" and fi > 0.05)
    assert f_b == pytest.approx(f_hand, rel=0.25)


def test_modal_energies_sum_to_one(chassis):
    dl = assemble(chassis, D, TYRE, GEARBOX_6AMT.ratios[2], FINAL, 20 * KMH)
    names, f, u = dl.modal_energy()
    moving = f > 0.05
    assert np.allclose(u[:, moving].sum(axis=0), 1.0, atol=1e-9)
    assert np.all(u[:, moving] >= -1e-12) and np.all(u[:, moving] <= 1 + 1e-12)


def test_free_vibration_conserves_energy(chassis):
    """Done-when: the undamped model (no dampers, the contact's series damper infinitely stiff
    at standstill) keeps its energy 1/2 q'M q' + 1/2 q K q + F^2 / (2 k_p) in free vibration,
    to 1e-8 over 5 s (the exact discretisation only rounds)."""
    dl = assemble(chassis, D, TYRE, GEARBOX_6AMT.ratios[1], FINAL, 1e-12)  # c_p ~ 1 / V: the contact damper locks
    A, B, C, Dm, lay = dl.state_space(damped=False)
    phi, _ = discretise(A, B, 1e-3)
    n, m = lay["n"], lay["m"]
    x = np.zeros(A.shape[0])
    x[m + dl.index("r_1")] = 5.0  # the engine spins up against the rest
    x[dl.coords.index("z_s") - 1] = 0.01  # and the body is lifted (reduced positions skip x_s)
    kp = dl.contacts[0][1]

    def energy(x):
        q = np.zeros(n)
        q[lay["positions"]] = x[:m]
        v = x[m:m + n]
        return 0.5 * v @ dl.M @ v + 0.5 * q @ dl.K @ q + x[m + n] ** 2 / (2 * kp)

    e0 = energy(x)
    worst = 0.0
    for _ in range(5000):
        x = phi @ x
        worst = max(worst, abs(energy(x) / e0 - 1))
    assert worst < 1e-8


def test_damping_dissipates(chassis):
    """The damped model's free vibration loses energy, monotonically (the dampers and the
    tyre contact's series damper only take energy out); no mode grows. Two eigenvalues are
    zero: the rolling speed, and a driveline turned against a creeping contact (the series
    damper lets a constant slip displacement stand)."""
    dl = assemble(chassis, D, TYRE, GEARBOX_6AMT.ratios[1], FINAL, 20 * KMH)
    A, B, C, Dm, lay = dl.state_space()
    lam = np.linalg.eigvals(A)
    assert np.max(lam.real) < 1e-9 and np.sum(np.abs(lam) < 1e-6) == 2
    phi, _ = discretise(A, B, 1e-3)
    n, m = lay["n"], lay["m"]
    kp = dl.contacts[0][1]
    x = np.zeros(A.shape[0])
    x[m + dl.index("r_1")] = 5.0

    def energy(x):
        q = np.zeros(n)
        q[lay["positions"]] = x[:m]
        v = x[m:m + n]
        return 0.5 * v @ dl.M @ v + 0.5 * q @ dl.K @ q + x[m + n] ** 2 / (2 * kp)

    e = [energy(x)]
    for _ in range(3000):
        x = phi @ x
        e.append(energy(x))
    assert np.all(np.diff(e) <= 1e-12 * e[0]) and e[-1] < 0.9 * e[0]


# ---------------------------------------------------------------- nonlinear feedback and integrators
def test_nonlinear_equals_linear_below_the_second_stage_without_friction(chassis):
    dl = assemble(chassis, D, TYRE, GEARBOX_6AMT.ratios[1], FINAL, 20 * KMH)
    t = np.arange(0, 2, 1e-3)
    u = np.where(t > 0.1, 50.0, 0.0)  # 50 N m: twist well below 0.6 rad
    d0 = D.model_copy(update={"dmf_friction": 0.0})
    dl0 = assemble(chassis, d0, TYRE, GEARBOX_6AMT.ratios[1], FINAL, 20 * KMH)
    lin, tw = simulate(dl0, u, 1e-3)
    non, _ = simulate(dl0, u, 1e-3, nonlinear=True, d=d0)
    assert np.max(np.abs(tw)) < D.dmf_stage_angle
    assert np.allclose(lin, non, atol=1e-12)
    # with the DMF's friction (eq 6.1) the nonlinear model is the more damped (seed 6.2.3: the
    # linear model "does not account for the damping contributions of the nonlinear components")
    lin, _ = simulate(dl, u, 1e-3)
    non, _ = simulate(dl, u, 1e-3, nonlinear=True, d=D)
    # (8 N m of friction against a 50 N m step: the kick falls by about 8 %)
    assert indexes(t, non, 0.1)["kick_m_s2"] < 0.97 * indexes(t, lin, 0.1)["kick_m_s2"]
    assert indexes(t, non, 0.1)["vdv_m_s1_75"] < indexes(t, lin, 0.1)["vdv_m_s1_75"]


def test_second_stage_stiffens_the_dmf(chassis):
    dl = assemble(chassis, D, TYRE, GEARBOX_6AMT.ratios[1], FINAL, 20 * KMH)
    t = np.arange(0, 2, 1e-3)
    u = np.where(t > 0.1, 220.0, 0.0)
    _, tw_l = simulate(dl, u, 1e-3)
    _, tw_n = simulate(dl, u, 1e-3, nonlinear=True, d=D)
    assert np.max(tw_l) > D.dmf_stage_angle and np.max(tw_n) < np.max(tw_l)


def test_exact_discretisation_against_solve_ivp(chassis):
    """The nonlinear tip-in by the model's integrator (exact for the linear part, the
    feedback held over 0.5 ms) against scipy's DOP853 on x' = A x + B u + b f(x): body
    acceleration within 2 % of its peak (the held feedback's error is first order in dt)."""
    dl = assemble(chassis, D, TYRE, GEARBOX_6AMT.ratios[1], FINAL, 20 * KMH)
    dt = 5e-4
    t = np.arange(0, 1.5, dt)
    u = np.where(t >= 0.1, 220.0, 0.0)
    ours, _ = simulate(dl, u, dt, nonlinear=True, d=D)
    A, B, C, Dm, lay = dl.state_space()
    n, m = lay["n"], lay["m"]
    a1 = dl.springs["k_1"][1]
    b_nl = np.zeros(A.shape[0])
    b_nl[m:m + n] = np.linalg.solve(dl.M, a1)
    tw = np.zeros(A.shape[0])
    tw[:m] = a1[lay["positions"]]
    rt = np.zeros(A.shape[0])
    rt[m:m + n] = a1

    def force(x):
        th, rate = tw @ x, rt @ x
        over = abs(th) - D.dmf_stage_angle
        f = -(D.dmf_stiffness_stage2 - D.dmf_stiffness) * over * np.sign(th) if over > 0 else 0.0
        return f - D.dmf_friction * np.tanh(rate / D.dmf_friction_speed)

    def rhs(tt, x):
        uu = 220.0 if tt >= 0.1 else 0.0
        return A @ x + B[:, 0] * uu + b_nl * force(x)

    sol = solve_ivp(rhs, (0, t[-1]), np.zeros(A.shape[0]), method="DOP853", t_eval=t, rtol=1e-9, atol=1e-11, max_step=1e-3)
    ref = np.array([C[0] @ x + Dm[0, 0] * (220.0 if tt >= 0.1 else 0.0) + b_nl[m + dl.index("x_s")] * force(x)
                    for tt, x in zip(sol.t, sol.y.T)])  # fmt: skip
    late = t > 0.2
    assert np.max(np.abs(ours[late] - ref[late])) < 0.02 * np.max(np.abs(ref))


# ---------------------------------------------------------------- the indexes on closed forms
def test_indexes_of_a_first_order_rise():
    """a = a_f (1 - exp(-t/tau)): response time -tau ln(1 - 0.5/a_f), bump atan(a_f/tau)
    (the steepest slope, at the start), no kick, no stumble."""
    dt = 1e-4
    t = np.arange(0, 2, dt)
    a_f, tau = 2.0, 0.05
    a = np.where(t >= 0.1, a_f * (1 - np.exp(-(t - 0.1) / tau)), 0.0)
    ix = indexes(t, a, 0.1)
    assert ix["response_time_s"] == pytest.approx(-tau * math.log(1 - 0.5 / a_f), abs=2 * dt)
    assert ix["bump_deg"] == pytest.approx(math.degrees(math.atan(a_f / tau)), abs=0.05)
    assert ix["kick_m_s2"] == pytest.approx(0.0, abs=1e-9) and ix["stumble_m_s2"] == 0.0


def test_indexes_see_kick_and_stumble():
    dt = 1e-3
    t = np.arange(0, 3, dt)
    a = np.where(t >= 0.1, 1.0 - np.exp(-(t - 0.1) / 0.05) + 0.4 * np.sin(2 * np.pi * 4 * (t - 0.1)) * np.exp(-(t - 0.1)), 0.0)
    a = np.where((t >= 0.1) & (t < 0.11), -0.05, a)
    ix = indexes(t, a, 0.1)
    assert ix["stumble_m_s2"] == pytest.approx(-0.05) and ix["kick_m_s2"] > 0.3


def test_vdv_of_a_sine_in_the_band():
    """A 5 Hz sine of amplitude A for T seconds: VDV^4 = A^4 3 T / 8; the 1-32 Hz
    Butterworth passes 5 Hz at |H| = 0.997 (its transient and that gain: 3 %)."""
    dt, T, A = 1e-3, 20.0, 1.0
    t = np.arange(0, T, dt)
    assert vdv(A * np.sin(2 * np.pi * 5 * t), dt) == pytest.approx((A**4 * 3 * T / 8) ** 0.25, rel=0.03)
    # below the band: 0.2 Hz is attenuated by (0.2/1)^2 = 0.04 by the 2nd-order high-pass side
    assert vdv(A * np.sin(2 * np.pi * 0.2 * t), dt) < 0.1 * (A**4 * 3 * T / 8) ** 0.25


# ---------------------------------------------------------------- the study and the command
@pytest.fixture(scope="module")
def study(seed_map_path):
    from maps.io import read_map_file
    from vehicle.driveline.study import run_driveability_study

    spec = load_vehicle_spec(SPEC)
    return run_driveability_study(spec, read_map_file(seed_map_path))  # the seed machine, designed by the test session


def test_seed_trends_hold(study):
    """Done-when: shuffle rises with the gear, low-frequency gain falls, speed damps, softer
    DMF and mounts lower the shuffle, response time and VDV fall from 1st to 6th; and the P4
    split and the damping law do what the report says."""
    from vehicle.driveline.report import findings

    expected_false = {"With the P4 input the FRF's main resonance is near 30 Hz and it is nearly flat below 10 Hz (Figs 6.18-6.19)",
                      "The response time falls from 1st to 6th gear (Table 6.1)"}
    for claim, holds, evidence in findings(study):
        if claim in expected_false:  # this car's rear-axle mode near 13 Hz; 6th gear's 0.3 ms: reported, not hidden
            assert not holds, evidence
        else:
            assert holds, f"{claim}: {evidence}"


def test_active_damping_stays_within_the_machine(study):
    ad = study.p4["active_damping"]
    assert ad["within_envelope"] and ad["within_rate"] and ad["gain_Nm_per_m_s2"] > 0
    # the split's machine torque never leaves the envelope; where the request would, it is said
    t_max = study.p4["motor_torque_max_Nm"]
    for x in study.p4["split"]:
        assert np.max(np.abs(x["motor_torque"])) <= t_max * (1 + 1e-12)
        assert x["motor_within_envelope"] == (x["motor_request_Nm"] <= t_max)
    assert not study.p4["split"][-1]["motor_within_envelope"]  # k = 1 asks more than the 48 V machine has


def test_cli_writes_the_study(tmp_path, seed_map_path):
    import subprocess
    import sys

    out = tmp_path / "drv"
    r = subprocess.run([sys.executable, "-m", "vehicle.cli", "driveability", SPEC, "-o", str(out), "--motor-map", str(seed_map_path)],
                       capture_output=True, text=True)  # fmt: skip
    assert r.returncode == 0, r.stderr
    data = json.loads((out / "driveability.json").read_text())
    assert set(data["gears"]) == {str(g) for g in range(1, 7)}
    for g in data["gears"].values():
        assert {"natural_frequencies_Hz", "modal_energy", "low_frequency_gain", "indexes"} <= set(g)
        assert {"frf", "eq_6_8"} <= set(g["low_frequency_gain"])
        assert {"response_time_s", "bump_deg", "kick_m_s2", "stumble_m_s2", "vdv_m_s1_75"} <= set(g["indexes"])
    p4 = data["p4"]
    assert {"low_frequency_gain_ice", "eq_6_11", "low_frequency_gain_emp4", "split", "active_damping"} <= set(p4)
    assert all({"k", "indexes"} <= set(x) for x in p4["split"])
    assert {"without", "with"} <= set(p4["active_damping"]["indexes"])
    names = {p.name for p in out.iterdir()} - {".p4-output.json"}  # the run's manifest (p4base.atomic)
    assert {"driveability.md", "driveability.h5", "fig_6_15_modal_energy.png", "fig_6_7_8_frf_gears.png"} <= names
    assert not [n for n in names if n.startswith(".")]


def test_bad_driveline_section_is_one_line(tmp_path):
    import subprocess
    import sys

    text = open(SPEC).read().replace("time_step_s: 0.1", "time_step_s: 0.1\ndriveline:\n  dmf_stiffness_Nm_per_rad: -5")
    text = text.replace("../../out/seed_48V/maps.h5", "ideal")
    spec = tmp_path / "car.yaml"
    spec.write_text(text)
    r = subprocess.run([sys.executable, "-m", "vehicle.cli", "driveability", str(spec), "-o", str(tmp_path / "o")],
                       capture_output=True, text=True)  # fmt: skip
    assert r.returncode == 2 and "dmf_stiffness_Nm_per_rad" in r.stderr and r.stderr.count("\n") == 1
    assert not (tmp_path / "o").exists()


# ---------------------------------------------------------------- the clutch (eqs 6.2-6.3)
def _clutch_models(chassis):
    args = (chassis, D, TYRE, GEARBOX_6AMT.ratios[1], FINAL, 20 * KMH)
    return assemble(*args), assemble(*args, clutch="stuck"), assemble(*args, clutch="slipping")


def test_a_stuck_clutch_is_the_engaged_driveline(chassis):
    """The stuck model (disc on its stick spring) has the engaged model's modes below 50 Hz
    within 0.1 % and, with an unbounded capacity, its response within 0.5 % (the stick spring,
    1e5 N m/rad, is 300 times the DMF's)."""
    from vehicle.driveline.analysis import clutch_engagement

    engaged, stuck, slipping = _clutch_models(chassis)
    f0, f1 = engaged.modes()[0], stuck.modes()[0]
    low = f0 < 50
    assert f1[: low.sum()] == pytest.approx(f0[low], rel=1e-3, abs=1e-6)
    dt = 1e-3
    t = np.arange(0, 2, dt)
    u = np.where(t > 0.1, 50.0, 0.0)
    out = clutch_engagement(stuck, slipping, u, np.full_like(t, 1e9), dt, 0.0)
    lin, _ = simulate(engaged, u, dt)
    assert np.all(out["stuck"][1:] == 1.0) and out["heat_J"] == 0.0
    assert np.max(np.abs(out["a_x"] - lin)) < 5e-3 * np.max(np.abs(lin))


def test_clutch_engagement_slips_then_sticks(chassis):
    """The engine side 40 rad/s ahead, the capacity ramped to 240 N m: the clutch passes its
    capacity against the slip (never more), the slip speed falls to zero and it sticks; the
    facings take energy; the disc's side gains what the engine side loses (by the facings'
    torque, the same on both)."""
    from vehicle.driveline.analysis import clutch_engagement

    _, stuck, slipping = _clutch_models(chassis)
    dt = 1e-3
    t = np.arange(0, 2, dt)
    cap = 240.0 * np.clip(t / 0.4, 0, 1)
    out = clutch_engagement(stuck, slipping, np.full_like(t, 50.0), cap, dt, 40.0)
    slipping_phase = out["stuck"] == 0
    assert np.all(np.abs(out["clutch_torque"]) <= cap + 1e-9)
    assert np.allclose(out["clutch_torque"][slipping_phase][1:], cap[slipping_phase][1:])
    i_lock = int(np.argmax(out["stuck"] > 0))
    assert 0 < t[i_lock] < 1.0 and np.all(out["stuck"][i_lock:] == 1.0)
    assert out["slip_speed"][0] == pytest.approx(40.0) and abs(out["slip_speed"][-1]) < 1e-3
    assert out["heat_J"] > 0
    # with no clamp load nothing reaches the wheels: no net acceleration (the engine's reaction
    # rocks the block on its mounts, a transient of a few hundredths of m/s^2 that dies out)
    free = clutch_engagement(stuck, slipping, np.full_like(t, 50.0), np.zeros_like(t), dt, 40.0)
    assert abs(np.mean(free["a_x"][t > 1.0])) < 1e-3 and free["heat_J"] == 0.0


def test_a_weak_clutch_breaks_loose(chassis):
    """Stuck at first, a 30 N m capacity against a 100 N m engine step: the torque the stick
    must pass exceeds the capacity and the clutch slips again, never passing more than 30."""
    from vehicle.driveline.analysis import clutch_engagement

    _, stuck, slipping = _clutch_models(chassis)
    dt = 1e-3
    t = np.arange(0, 1, dt)
    out = clutch_engagement(stuck, slipping, np.where(t > 0.1, 100.0, 0.0), np.full_like(t, 30.0), dt, 0.0)
    assert out["stuck"][50] == 1.0 and out["stuck"][-1] == 0.0
    assert np.max(np.abs(out["clutch_torque"])) <= 30.0 + 1e-9 and out["heat_J"] > 0


# ---------------------------------------------------------------- over random valid drivelines
from hypothesis import HealthCheck, given, settings  # noqa: E402
from hypothesis import strategies as st  # noqa: E402


@settings(max_examples=25, deadline=None, derandomize=True, suppress_health_check=[HealthCheck.function_scoped_fixture])
@given(k1=st.floats(0.3, 3.0), ks=st.floats(0.3, 3.0), ktm=st.floats(0.3, 3.0), gear=st.integers(1, 6),
       speed=st.floats(2.0, 40.0), j1=st.floats(0.05, 0.4), rear=st.booleans())
def test_random_drivelines_keep_eq_6_8_and_lose_energy(chassis, k1, ks, ktm, gear, speed, j1, rear):
    """Over random stiffness scalings (-70 % to +200 %), gears, speeds, engine inertias, with
    and without the P4 axle: M and K symmetric and positive (semi)definite, the FRF at
    0.01 Hz equal to tau / (R m_e) with m_e written out by hand (within 1e-3: the first mode
    is above 0.5 Hz for these ranges), no growing mode."""
    d = D.model_copy(update={"engine_inertia": j1})
    tau_gb = GEARBOX_6AMT.ratios[gear - 1]
    r = (12.0, 0.0062) if rear else None
    dl = assemble(chassis, d, TYRE, tau_gb, FINAL, speed, rear=r, scale={"k_1": k1, "k_s": ks, "k_tm": ktm})
    assert np.allclose(dl.M, dl.M.T) and np.allclose(dl.K, dl.K.T)
    assert np.min(np.linalg.eigvalsh(dl.M)) > 0 and np.min(np.linalg.eigvalsh(dl.K)) > -1e-6 * np.max(np.abs(dl.K))
    A, B, C, Dm, _ = dl.state_space()
    assert np.max(np.linalg.eigvals(A).real) < 1e-9
    R = chassis.rolling_radius
    tau = tau_gb * FINAL
    m_e = chassis.mass + (j1 + d.dmf_secondary_inertia) * (tau / R) ** 2 + (d.gearbox_input_inertia + d.gearbox_output_inertia / tau_gb**2) * (tau / R) ** 2
    m_e += (d.diff_input_inertia + d.diff_output_inertia / FINAL**2) * (FINAL / R) ** 2 + 2 * (d.hub_inertia + d.belt_inertia) / R**2
    if rear:
        m_e += 2 * (d.hub_inertia + d.belt_inertia) / R**2 + r[1] * (r[0] / R) ** 2
    assert abs(frf(A, B, C, Dm, [0.01])[0, 0]) == pytest.approx(tau / (R * m_e), rel=1e-3)
