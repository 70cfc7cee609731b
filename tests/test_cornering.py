"""The chapter-5 car: closed forms, the bicycle model, conservation, an independent
integrator, the braking-split law and the seed's findings.

References are independent of the kernel: hand-derived closed forms (roll frequency and
gradient, load transfer, eqs 5.41-5.46 worked by hand), the linear bicycle model of eqs
5.30-5.32, scipy's adaptive integrator, and the seed's qualitative findings (5.3-5.5).
"""

from __future__ import annotations

import json
import math

import numpy as np
import pytest
from scipy.integrate import solve_ivp

from p4base.specio import SpecError
from p4base.units import G, KMH
from vehicle.cornering import kernel as k
from vehicle.cornering.model import build_car, run_manoeuvre, steady_state
from vehicle.cornering.spec import Manoeuvre
from vehicle.cornering.study import default_manoeuvres, findings, linear_check, run_cornering_study, study_json
from vehicle.spec import load_vehicle_spec

SPEC = "examples/vehicle/c_suv_p4.yaml"


@pytest.fixture(scope="module")
def spec():
    return load_vehicle_spec(SPEC)


@pytest.fixture(scope="module")
def car(spec):
    return build_car(spec, None)  # the ideal machine: the chassis tests need no map file


@pytest.fixture(scope="module")
def study(spec, seed_map_path):
    from maps.io import read_map_file

    return run_cornering_study(build_car(spec, read_map_file(seed_map_path)))  # the seed machine, designed by the test session


# ---------------------------------------------------------------- closed forms
def test_roll_frequency_closed_form(car):
    """Free roll without tyre forces (mu ~ 0, at rest, undamped): from eqs 5.2 and 5.4 with
    v' = m_s h phi'' / M, omega_n^2 = (chi - m_s g h) / (J_x - (m_s h)^2 / M). The simulated
    period matches within 1e-4 (RK4 at 1 ms against a 0.6 s period: error ~ (omega dt)^4)."""
    d = car.derived
    c = car.with_(MU=1e-9, GAMF=0.0, GAMR=0.0, TBRAKE=1e9, F0=0.0, F2=0.0)
    chi = d["roll_stiffness_front"] + d["roll_stiffness_rear"]
    msh = d["sprung_mass"] * d["roll_lever"]
    omega = math.sqrt((chi - msh * G) / (d["roll_inertia"] - msh**2 / car.chassis.mass))
    s0 = np.zeros(k.NS)
    s0[k.PHI] = 0.01
    ts, ss, _ = k.simulate(s0, c.p, c.tyre, c.lim, 1e-4, 2.0, -1.0, 1e-4, 0.0)
    phi = ss[:, k.PHI]
    crossings = ts[1:][(phi[:-1] > 0) & (phi[1:] <= 0)]
    period = np.mean(np.diff(crossings))
    assert period == pytest.approx(2 * math.pi / omega, rel=1e-4)


def test_steady_roll_gradient_and_loads(car):
    """Steady cornering at 60 km/h: roll angle per g is the spec's 2.0 deg at 0.6 g (within
    0.5 %: the m_s h r^2 phi and tyre terms are second order); the four loads sum to M g and
    the lateral transfer matches eq 5.10 by hand."""
    s, c, _ = steady_state(car, 60 * KMH, delta=math.radians(30) / 15.6)
    a_y = s[k.R] * s[k.U]
    assert math.degrees(s[k.PHI]) / (a_y / G) == pytest.approx(2.0 / 0.6, rel=5e-3)
    _, aux = k.derivatives(0.0, s, c.p, c.tyre, c.lim)
    fz = aux[k.FZ0:k.FZ0 + 4]
    m = car.chassis.mass
    assert fz.sum() == pytest.approx(m * G, rel=1e-12)
    h = car.derived["roll_lever"]
    l, a, b, t = car.wheelbase, car.chassis.cg_to_front, car.chassis.cg_to_rear, car.handling.track
    ax = -s[k.R] * s[k.V]
    front_transfer = m * a_y / t * (b / l * 0.05 + 0.6 * h)  # h_cr,f 0.05 m, 60 % of the roll stiffness in front
    rear_transfer = m * a_y / t * (a / l * 0.10 + 0.4 * h)  # h_cr,r 0.10 m (seed-guide erratum 9)
    static_f = m * G * b / (2 * l) - m * ax * car.chassis.cg_height / (2 * l)
    assert fz[0] == pytest.approx(static_f - front_transfer, rel=1e-9)
    assert fz[3] - fz[2] == pytest.approx(2 * rear_transfer, rel=1e-9)


@pytest.mark.parametrize("speed_kmh", [40.0, 60.0, 90.0])
def test_linear_check_against_the_bicycle_model(car, speed_kmh):
    """Done-when of issue 15: yaw-rate gain and understeer gradient within 2 % of eqs
    5.30-5.32 with the same cornering stiffness, at small steering and constant speed."""
    lc = linear_check(car, speed=speed_kmh * KMH, steering_wheel_deg=5.0)
    assert abs(lc["rel_err"]) < 0.02
    assert abs(lc["rel_err_understeer"]) < 0.02
    # the bicycle model's gain by hand: V / (l + K_us V^2), K_us = M/l (b/C_f - a/C_r)
    m, l, a, b = car.chassis.mass, car.wheelbase, car.chassis.cg_to_front, car.chassis.cg_to_rear
    cf, cr = lc["cornering_stiffness_front_N_rad"], lc["cornering_stiffness_rear_N_rad"]
    kus = m / l * (b / cf - a / cr)
    v = speed_kmh * KMH
    assert lc["yaw_rate_gain_bicycle"] == pytest.approx(v / (l + kus * v * v), rel=1e-12)


def test_no_steady_state_is_an_error(car):
    """A turn the tyres cannot hold (70 km/h, 90 deg at the wheel, mu 0.3) is said, not solved."""
    with pytest.raises(SpecError, match="no steady cornering"):
        steady_state(car.with_(MU=0.3), 70 * KMH, delta=math.radians(90) / 15.6)


# ---------------------------------------------------------------- the braking split, by hand
@pytest.mark.parametrize("law, detector, dalpha_deg, expect", [
    (0, 0, 0.0, (300.0, 700.0, 0.0)),  # conventional: rear share 0.3 on the machine
    (1, 0, -5.0, (1000.0, 0.0, 0.0)),  # Limited EMP4 without detector: all on the machine
    (1, 1, 0.5, (1000.0, 0.0, 0.0)),  # detector above its start: K = 1
    (1, 1, -0.15, (650.0, 350.0, 0.0)),  # K = 0.5: S = 500, passive 500 -> front 350, machine 500 + 150
    (1, 1, -1.0, (300.0, 700.0, 0.0)),  # K = 0: the conventional split (eq 5.45 with S = 0)
])  # fmt: skip
def test_braking_split_law(car, law, detector, dalpha_deg, expect):
    """Eqs 5.41-5.46 worked by hand, threshold from -0.1 to -0.2 deg, request 1000 N m."""
    u = 50 * KMH
    delta = 0.05
    r = (delta - math.radians(dalpha_deg)) * u / car.wheelbase  # so that delta - l r / V = dalpha
    c = car.with_(DELTA=delta, STRATEGY=float(law), DETECTOR=float(detector), THR_START=math.radians(-0.1),
                  THR_END=math.radians(-0.2), TREQ=1000.0, TBRAKE=0.0, TRAMP=1.0)  # fmt: skip
    s = np.zeros(k.NS)
    s[k.U], s[k.R] = u, r
    s[k.W_FL:k.W_RR + 1] = u / car.p[k.R0]
    t_req, p4, front, rear, dalpha, gain, _ = k.braking_split(1.0, s, c.p, c.lim)
    assert t_req == 1000.0 and math.degrees(dalpha) == pytest.approx(dalpha_deg, abs=1e-9)
    assert (p4, front, rear) == pytest.approx(expect, abs=1e-9)


def test_machine_limit_moves_torque_to_the_rear_brakes(car):
    """A 50 N m machine on ratio 12 behind a 95 % efficient reduction brakes at most
    50 * 12 / 0.95 = 631.6 N m at the axle (the shaft sees T eta / ratio); the rest of its
    share goes to the rear friction brakes."""
    c = car.with_(STRATEGY=1.0, DETECTOR=0.0, TREQ=1000.0, TBRAKE=0.0, TRAMP=1.0)
    c = type(c)(c.p, c.tyre, np.full(2, 50.0), c.tyre_model, c.derived, c.chassis, c.handling, c.rear_ratio,
                c.rear_efficiency, None, "test")  # fmt: skip
    s = np.zeros(k.NS)
    s[k.U] = 10.0
    s[k.W_FL:k.W_RR + 1] = 10.0 / car.p[k.R0]
    _, p4, front, rear, *_ = k.braking_split(1.0, s, c.p, c.lim)
    assert (p4, front, rear) == pytest.approx((600.0 / 0.95, 0.0, 1000.0 - 600.0 / 0.95))


# ---------------------------------------------------------------- conservation, integrator
def test_every_manoeuvre_closes_its_energy_balance(study):
    """Done-when: kinetic energy + traction = kinetic energy at the end + brakes + P4 + tyre
    slip + road load + roll damping, within 1e-6 of the initial kinetic energy, for every
    manoeuvre (each term integrated on its own; the residual is the scheme's error)."""
    for r in study.results:
        assert abs(r.summary["energy_balance_rel"]) < 1e-6, r.summary


def test_energy_balance_sees_a_missing_term(study):
    """The balance is not closed by construction: drop the tyre-slip term and it fails."""
    r = study.results[0]
    s = r.summary
    residual = s["E_kinetic_start_J"] + s["E_drive_J"] - s["E_kinetic_end_J"] - (
        s["E_p4_J"] + s["E_front_brakes_J"] + s["E_rear_brakes_J"] + s["E_road_load_J"] + s["E_roll_damping_J"])
    assert abs(residual) / s["E_kinetic_start_J"] > 1e-3


def test_rk4_against_scipy_solve_ivp(car):
    """The model's RK4 at its own step (the wheels' stability limit, lambda dt = 0.8, at most
    2.5 ms) against scipy's adaptive DOP853 (rtol 1e-10) on the same equations, 50 km/h,
    1000 N m, 4 s: states agree to 1e-5 relative (the wheel modes decay within a few steps;
    the body modes, 2-15 rad/s, see an RK4 error ~ (omega dt)^4 ~ 1e-9)."""
    man = Manoeuvre(speed_kmh=50, torque_Nm=1000, max_time_s=4.0)
    from vehicle.cornering.model import manoeuvre_car

    mc = manoeuvre_car(car, man)
    s0, mc, _ = steady_state(mc, man.speed, delta=mc.p[k.DELTA])
    ts, ss, _ = k.simulate(s0, mc.p, mc.tyre, mc.lim, 2.5e-3, 4.0, 0.0, 4.0, 0.8)
    sol = solve_ivp(lambda t, s: k.derivatives(t, s, mc.p, mc.tyre, mc.lim)[0], (0.0, ts[-1]), s0, method="DOP853",
                    rtol=1e-10, atol=1e-10)  # fmt: skip
    ref = sol.y[:, -1]
    for j in (k.U, k.V, k.R, k.PHI, k.W_RL, k.W_RR, k.X, k.Y, k.E_P4, k.E_SLIP):
        assert ss[-1, j] == pytest.approx(ref[j], rel=1e-5, abs=1e-7), j


# ---------------------------------------------------------------- the seed's findings
def test_seed_findings_hold(study):
    """Seed 5.3-5.5: rear braking in a turn adds oversteer; Limited EMP4 recovers more than
    the conventional split and stays stable at 1000 N m; at 2000 N m from 50 km/h it loses
    stability without the detector, the conventional split does not, the detector keeps it
    stable; lower thresholds recover more P4 energy."""
    checks = findings(study)
    assert len(checks) >= 5
    for claim, holds, evidence in checks:
        assert holds, f"{claim}: {evidence}"


def test_rear_braking_raises_the_yaw_rate_only_through_the_tyres(study):
    """The open differential gives equal forces: the rear longitudinal forces' yaw moment
    (F_x,rr - F_x,rl) t/2 stays small against the moment the lateral forces lose."""
    r = study.find(speed_kmh=70.0, torque_Nm=600.0, strategy="limited_emp4", threshold=None, mu=1.0)
    h = r.history()
    braking = h["time"] > r.manoeuvre.brake_time + 0.5
    t = study.car.handling.track
    mx = (h["fx_rr"] - h["fx_rl"])[braking] * t / 2
    assert np.max(np.abs(mx)) < 0.1 * np.max(np.abs(h["fy_rl"] + h["fy_rr"])[braking]) * study.car.chassis.cg_to_rear


def test_json_has_the_issue_keys(study):
    data = study_json(study)
    lc = data["linear_check"]
    assert {"yaw_rate_gain_model", "yaw_rate_gain_bicycle", "rel_err", "understeer_gradient_model",
            "understeer_gradient_bicycle"} <= set(lc)  # fmt: skip
    assert {"a_y", "torque", "eq_5_28", "measured", "adherence_limited"} <= set(data["delta_mz_map"])
    keys = {"speed_kmh", "torque_Nm", "mu", "strategy", "threshold", "E_p4_J", "E_front_brakes_J", "E_rear_brakes_J",
            "peak_yaw_rate_rad_s", "min_delta_alpha_deg", "max_abs_sideslip_deg", "stable", "energy_balance_rel"}
    for m in data["manoeuvres"]:
        assert keys <= set(m)
        assert m["strategy"] in ("emp4_conventional_split", "limited_emp4")
    json.dumps(data, allow_nan=False)  # NaN written as null
    assert len(data["manoeuvres"]) == len(default_manoeuvres())


def test_yaw_moment_map_by_hand(study):
    """Eq 5.28 at one point, by hand from its ingredients: -(b/2) (T / (2 R_0))^2
    sum C_rk / (mu_p,k F_z,rk)^2 alpha_r, alpha_r from eqs 5.29-5.31; zero without torque,
    quadratic in the torque."""
    m = study.maps
    eq = m["eq_5_28"]
    assert np.all(eq[:, 0] == 0)
    j = list(m["torque"]).index(1000.0)
    j2 = list(m["torque"]).index(500.0)
    i = 2
    car = study.car
    a_y, T = m["a_y"][i], 1000.0
    from vehicle.cornering.model import bicycle

    lin = bicycle(car, m["speed"], 1.0)
    delta = a_y * (car.wheelbase + lin["K_us"] * m["speed"] ** 2) / m["speed"] ** 2
    alpha_r = bicycle(car, m["speed"], delta)["alpha_rear"]
    loads = k.wheel_loads(car.chassis.mass, car.chassis.cg_to_front, car.chassis.cg_to_rear, car.chassis.cg_height,
                          car.handling.track, 0.05, 0.10, car.derived["roll_lever"], 0.6, -T / (0.3 * car.chassis.mass), a_y)  # fmt: skip
    tyre = car.tyre_model
    total = sum(tyre.cornering_stiffness(fz) / (tyre.peak_longitudinal_friction(fz) * fz) ** 2 for fz in loads[2:])
    by_hand = -car.chassis.cg_to_rear / 2 * (T / (2 * 0.3)) ** 2 * total * alpha_r
    assert eq[i, j] == pytest.approx(by_hand, rel=1e-12)
    assert eq[i, j] > 0  # oversteering (positive in a left turn)
    # quadratic in the torque, and more: the braking unloads the rear wheels (F_z^2 in the denominator)
    assert 4.0 < eq[i, j] / eq[i, j2] < 5.0


def test_manoeuvre_inputs_are_checked():
    with pytest.raises(ValueError, match="threshold"):
        Manoeuvre(speed_kmh=50, torque_Nm=1000, threshold="nope")
    with pytest.raises(ValueError, match="reference_speed_kmh = 60"):
        Manoeuvre(speed_kmh=50, torque_Nm=1000, reference_speed_kmh=60)
    with pytest.raises(ValueError, match="strategy"):
        Manoeuvre(speed_kmh=50, torque_Nm=1000, strategy="abs")
    with pytest.raises(ValueError):
        Manoeuvre(speed_kmh=float("nan"), torque_Nm=1000)


def test_unstable_manoeuvre_is_reported_unstable(car):
    """On mu 0.3, 600 N m on the rear axle alone locks the inner rear wheel: not stable."""
    r = run_manoeuvre(car, Manoeuvre(speed_kmh=50, torque_Nm=600, mu=0.3, steering_wheel_deg=20))
    assert not r.summary["stable"]


def test_right_turns_mirror_left_turns(car):
    """The car and its tyres are mirror-symmetric (the right tyres mirror the file's left
    ones): a right turn gives the same energies, the opposite yaw rate, and the same Delta
    alpha (positive when understeering, seed-guide erratum 13, in either direction), so the
    detector acts the same way."""
    left = run_manoeuvre(car, Manoeuvre(speed_kmh=50, torque_Nm=2000, threshold="fig5_13_3"))
    right = run_manoeuvre(car, Manoeuvre(speed_kmh=50, torque_Nm=2000, threshold="fig5_13_3", steering_wheel_deg=-40))
    a, b = left.summary, right.summary
    for key in ("E_p4_J", "E_front_brakes_J", "E_rear_brakes_J", "max_abs_sideslip_deg", "min_delta_alpha_deg",
                "steady_delta_alpha_deg", "peak_yaw_rate_rad_s"):
        assert b[key] == pytest.approx(a[key], rel=1e-6, abs=1e-9), key
    assert b["steady_yaw_rate_rad_s"] == pytest.approx(-a["steady_yaw_rate_rad_s"], rel=1e-9)
    assert a["steady_delta_alpha_deg"] > 0 and a["stable"] and b["stable"]


def test_energy_balance_when_the_open_differential_spins_a_wheel_backwards(car):
    """The hardest case for the integrator: with an unlimited machine, 2000 N m on the rear
    axle alone spins the inner rear wheel backwards and the carrier nearly stops, where the
    machine's torque fades (a stiff mode the step limit must see). The balance still closes
    within 1e-6, and the run is flagged unstable."""
    for speed in (50, 70):
        r = run_manoeuvre(car, Manoeuvre(speed_kmh=speed, torque_Nm=2000))
        assert not r.summary["stable"] and r.summary["min_rear_slip"] < -1.0
        assert abs(r.summary["energy_balance_rel"]) < 1e-6


# ---------------------------------------------------------------- the command
def _cli(*args):
    import subprocess
    import sys

    return subprocess.run([sys.executable, "-m", "vehicle.cli", "cornering", *map(str, args)], capture_output=True, text=True)


def test_cli_writes_the_study(tmp_path, seed_map_path):
    out = tmp_path / "corn"
    r = _cli(SPEC, "-o", out, "--motor-map", seed_map_path)
    assert r.returncode == 0, r.stderr
    names = {p.name for p in out.iterdir()} - {".p4-output.json"}  # the run's manifest (p4base.atomic)
    assert {"cornering.md", "cornering.json", "cornering.h5", "fig_5_3_open_loop_70kmh.png", "fig_5_7_10_yaw_moment_maps.png",
            "fig_5_14_15_thresholds_50kmh.png"} <= names  # fmt: skip
    assert not [n for n in names if n.startswith(".")]  # no temporary left
    data = json.loads((out / "cornering.json").read_text())
    assert all(f["holds"] for f in data["findings"])
    import h5py

    with h5py.File(out / "cornering.h5") as f:
        g = f["manoeuvres"][next(iter(f["manoeuvres"]))]
        assert g["yaw_rate"].attrs["units"] == "rad/s" and g["fx_rl"].attrs["units"] == "N"
        assert f["delta_mz_map/eq_5_28"].dims[0][0].name.endswith("a_y")


@pytest.mark.parametrize("args, message", [
    (["--dt", "0.1"], "--dt = 0.1"),
    (["--dt", "nan"], "--dt = nan"),
    (["--dt", "0.004", "--fixed-step"], "at most 1.5e-3"),
    (["--motor-map", "no_such.h5"], "rear_axle.motor_map"),
])  # fmt: skip
def test_cli_bad_input_is_one_line_and_writes_nothing(tmp_path, args, message):
    out = tmp_path / "corn"
    r = _cli(SPEC, "-o", out, *args)
    assert r.returncode == 2 and r.stderr.startswith("p4-vehicle: error: ") and message in r.stderr
    assert r.stderr.count("\n") == 1
    assert not out.exists()


def test_cli_bad_handling_section(tmp_path):
    text = open(SPEC).read().replace("time_step_s: 0.1", "time_step_s: 0.1\nhandling:\n  track_m: .nan")
    text = text.replace("../../out/seed_48V/maps.h5", "ideal")
    spec = tmp_path / "car.yaml"
    spec.write_text(text)
    r = _cli(spec, "-o", tmp_path / "corn")
    assert r.returncode == 2 and "track_m" in r.stderr


# ---------------------------------------------------------------- over random manoeuvres
from hypothesis import HealthCheck, given, settings  # noqa: E402
from hypothesis import strategies as st  # noqa: E402


@settings(max_examples=30, deadline=None, derandomize=True, suppress_health_check=[HealthCheck.function_scoped_fixture])
@given(speed=st.floats(30.0, 90.0), torque=st.floats(0.0, 2500.0), steer=st.floats(-45.0, 45.0),
       mu=st.floats(0.3, 1.2), limited=st.booleans(), thr=st.sampled_from([None, "fig5_13_2", "fig5_18_4"]))
def test_random_manoeuvres_close_their_energy_balance(car, speed, torque, steer, mu, limited, thr):
    """Random speeds, torques, steering of either sign, frictions and splits: where a steady
    turn exists, the run closes its energy balance within 1e-6, every sink is non-negative,
    and the friction brakes plus the machine never brake more than was asked. Turns the tyres
    cannot hold are refused with a SpecError, never integrated."""
    from hypothesis import assume

    man = Manoeuvre(speed_kmh=speed, torque_Nm=torque, steering_wheel_deg=steer, mu=mu,
                    strategy="limited_emp4" if limited else "emp4_conventional_split", threshold=thr if limited else None,
                    max_time_s=8.0)  # fmt: skip
    try:
        r = run_manoeuvre(car, man)
    except SpecError as e:
        assert "no steady cornering" in str(e)
        assume(False)
    s = r.summary
    assert abs(s["energy_balance_rel"]) < 1e-6
    for key in ("E_p4_J", "E_front_brakes_J", "E_rear_brakes_J", "E_tyre_slip_J", "E_road_load_J", "E_roll_damping_J"):
        assert s[key] >= -1e-9 * s["E_kinetic_start_J"], key
    h = r.history()
    total = h["torque_p4_axle"] + h["torque_front_brakes"] + h["torque_rear_brakes"]
    assert np.all(total <= h["torque_request"] + 1e-6)
