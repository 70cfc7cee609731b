"""Battery sizing, method 1 (seed 4.4.1, eqs 4.14-4.20) and its relation to method 2.

Expected values are worked in closed form from the chassis (mass and road load
f0 + f1 V + f2 V^2), on traces that are piecewise linear in time: within a ramp of constant
acceleration a, int F(V) V dt = (1/|a|) int F(v) v dv between the ramp's end speeds."""

import numpy as np
import pytest

from p4base.cycles import DriveCycle, load_cycle
from vehicle.spec import build_plant
from vehicle.studies.battery_sizing import SIZING_CYCLES, capacity_sweep, nominal_voltage, recoverable_energy


def _road(spec):
    ch = spec.chassis
    return ch.mass, ch.road_load_f0, ch.road_load_f1, ch.road_load_f2


def _res_work(spec, v_from, v_to, a):
    """Resistance work [J] of a ramp of constant acceleration ``a`` (either sign) from
    ``v_from`` to ``v_to``: (1/|a|) int F(v) v dv."""
    _, f0, f1, f2 = _road(spec)

    def G(v):  # antiderivative of (f0 + f1 v + f2 v^2) v
        return f0 * v**2 / 2 + f1 * v**3 / 3 + f2 * v**4 / 4

    return abs(G(v_to) - G(v_from)) / abs(a)


def _cycle(name, knots):
    """A 1 Hz trace through (time, speed) knots, linear between them."""
    t = np.arange(0.0, knots[-1][0] + 1.0)
    return DriveCycle(name, t, np.interp(t, *np.array(knots).T))


def test_ramp_cruise_ramp_in_closed_form(vehicle_spec):
    """0 -> 20 m/s at 1 m/s^2, 100 s of exactly flat cruise, -> 0 at 0.8 m/s^2, 10 s at rest.
    The cruise is neither phase: its resistance is in no phase (the sign of np.gradient on
    it is float noise, which booked about half of it as decelerating)."""
    M, f0, f1, f2 = _road(vehicle_spec)
    V, a, T, d = 20.0, 1.0, 100.0, 0.8
    cyc = _cycle("trapezoid", [(0, 0), (V / a, V), (V / a + T, V), (V / a + T + V / d, 0), (V / a + T + V / d + 10, 0)])
    e = recoverable_energy(vehicle_spec, cyc, dt=0.1)
    res_minus = _res_work(vehicle_spec, V, 0, d)
    assert e["res_minus"] == pytest.approx(res_minus, rel=1e-9)
    assert e["res_plus"] == pytest.approx(_res_work(vehicle_spec, 0, V, a), rel=1e-9)
    assert e["res_cruise"] == pytest.approx((f0 + f1 * V + f2 * V**2) * V * T, rel=1e-9)
    assert e["kin_plus"] == pytest.approx(0.5 * M * V**2, rel=1e-9)
    assert e["kin_minus"] == pytest.approx(-0.5 * M * V**2, rel=1e-9)
    # M d = 1280 N > F(V) = 510 N: the brakes act all the way down, no traction while decelerating
    assert M * d > f0 + f1 * V + f2 * V**2
    assert e["braking"] == pytest.approx(0.5 * M * V**2 - res_minus, rel=1e-9)
    assert e["traction_minus"] == 0.0
    assert e["reg_pot"] == pytest.approx(0.5 * M * V**2 - res_minus, rel=1e-9)
    assert e["gives_size"] is True
    assert e["capacity_Ah"] == pytest.approx(e["reg_pot"] / 1e3 / (3.6 * nominal_voltage()), rel=1e-12)


def test_nedc_deceleration_resistance_is_the_sum_over_its_ramps(vehicle_spec):
    """NEDC is piecewise linear in its 1 s data, each second a ramp of constant acceleration:
    E_res- is the closed-form sum over its decelerating seconds, E_res+ over its accelerating
    ones, and its flat seconds (cruise, standstill) are in neither."""
    M, f0, f1, f2 = _road(vehicle_spec)
    cyc = load_cycle("nedc")
    t, v = cyc.time, cyc.speed
    assert np.all(np.diff(t) == 1.0)
    minus = plus = cruise = kin_plus = 0.0
    for v0, v1 in zip(v[:-1], v[1:]):
        if v1 < v0:
            minus += _res_work(vehicle_spec, v0, v1, v1 - v0)
        elif v1 > v0:
            plus += _res_work(vehicle_spec, v0, v1, v1 - v0)
            kin_plus += 0.5 * M * (v1**2 - v0**2)
        elif v0 > 0:
            cruise += (f0 + f1 * v0 + f2 * v0**2) * v0
    e = recoverable_energy(vehicle_spec, "nedc", dt=0.1)
    assert e["res_minus"] == pytest.approx(minus, rel=1e-9)
    assert e["res_plus"] == pytest.approx(plus, rel=1e-9)
    assert e["res_cruise"] == pytest.approx(cruise, rel=1e-9)
    assert e["kin_plus"] == pytest.approx(kin_plus, rel=1e-9)
    assert e["reg_pot"] == pytest.approx(kin_plus - minus, rel=1e-9)
    # the same on the cycle's own 1 s steps and on a finer grid: the integration is exact
    for dt in (1.0, 0.05):
        assert recoverable_energy(vehicle_spec, "nedc", dt=dt)["res_minus"] == pytest.approx(minus, rel=1e-9)


def test_a_negative_recoverable_energy_gives_no_size(vehicle_spec):
    """0 -> 30 m/s at 2 m/s^2, then a coast-like -> 0 in 180 s: the resistances dissipate
    more while decelerating than the kinetic energy gained, E_reg,pot < 0, and eq 4.20 gives
    no size. The brakes act only below v*, where F(v*) = M d."""
    M, f0, f1, f2 = _road(vehicle_spec)
    V, a, d = 30.0, 2.0, 30.0 / 180
    cyc = _cycle("coast", [(0, 0), (V / a, V), (V / a + 180, 0), (V / a + 185, 0)])
    e = recoverable_energy(vehicle_spec, cyc, dt=0.1)
    reg_pot = 0.5 * M * V**2 - _res_work(vehicle_spec, V, 0, d)
    assert reg_pot < 0 and f0 < M * d < f0 + f1 * V + f2 * V**2  # the trace does what it is meant to
    assert e["reg_pot"] == pytest.approx(reg_pot, rel=1e-9)
    assert e["gives_size"] is False and np.isnan(e["capacity_Ah"])
    # braking below v* and traction above it, each in closed form
    assert f1 == 0  # the shipped car: v* from f0 + f2 v*^2 = M d
    v_star = np.sqrt((M * d - f0) / f2)

    def W(v):  # antiderivative of (M d - f0 - f2 v^2) v
        return (M * d - f0) * v**2 / 2 - f2 * v**4 / 4

    braking = (W(v_star) - W(0)) / d
    assert e["braking"] == pytest.approx(braking, rel=1e-9)
    assert e["traction_minus"] == pytest.approx(-(W(V) - W(v_star)) / d, rel=1e-9)
    assert e["braking"] > 0 and e["capacity_braking_Ah"] > 0
    assert e["reg_pot"] == pytest.approx(e["braking"] - e["traction_minus"], rel=1e-9)


@pytest.fixture(scope="module")
def draggy_spec(vehicle_spec):
    """The car with the stand-in's former road load (250 N + 0.65 N s^2/m^2 V^2), on which
    the WLTC's E_reg,pot is negative (eq 4.20 gave -2.3 Ah)."""
    ch = vehicle_spec.chassis.model_copy(update={"road_load_f0": 250.0, "road_load_f1": 0.0, "road_load_f2": 0.65})
    return vehicle_spec.model_copy(update={"chassis": ch})


def test_a_negative_wltc_gives_no_size(vehicle_spec, draggy_spec):
    """With the former road load the WLTC's E_reg,pot is negative: flagged, no capacity; the
    other sizing cycles give one. On every sizing cycle (rest to rest) E_reg,pot = braking -
    traction_minus, and the flag is the sign of E_reg,pot."""
    for name in SIZING_CYCLES:
        e = recoverable_energy(draggy_spec, name)
        assert e["reg_pot"] == pytest.approx(e["braking"] - e["traction_minus"], rel=1e-9, abs=1e-3)
        assert e["gives_size"] is (name != "wltc_class3b")
        assert bool(np.isnan(e["capacity_Ah"])) is (name == "wltc_class3b")
        assert e["braking"] > 0 and e["capacity_braking_Ah"] > 0
        s = recoverable_energy(vehicle_spec, name)
        assert s["gives_size"] is (s["reg_pot"] > 0) and bool(np.isnan(s["capacity_Ah"])) is (s["reg_pot"] <= 0)
    assert recoverable_energy(draggy_spec, "wltc_class3b")["reg_pot"] < -100e3


def test_report_flags_the_missing_size_and_compares_the_methods(draggy_spec, tmp_path):
    """The report prints no capacity where eq 4.17 is negative and says why, with the numbers,
    and compares method 2 with method 1's braking bound."""
    from vehicle.studies.battery_sizing import CapacitySweep, SpeedSweep
    from vehicle.studies.sizing_report import write_sizing_report

    cycles = ("nedc", "wltc_class3b")
    m1 = {c: recoverable_energy(draggy_spec, c) for c in cycles}
    q = np.array([4.4, 8.8])
    rec = np.array([[0.5, 0.8], [0.6, 0.85]]) * np.array([[m1[c]["braking"]] for c in cycles])
    z = np.zeros((2, 2))
    cap = CapacitySweep(cycles, q, rec, rec, z + 5, z + 5, np.array([6.0, 6.0]), z,
                        np.array([m1[c]["reg_pot"] for c in cycles]), np.array([m1[c]["braking"] for c in cycles]))  # fmt: skip
    w = np.zeros((2, 2, 1, 2))
    sweep = SpeedSweep(cycles, q, np.array([0.5]), np.array([20.0, 30.0]), w + 1, w + 2, w, w + 0.5, w + 5)
    res = {"method1": m1, "capacity": cap, "sweep": sweep, "v_star": np.full((2, 2, 1), np.nan), "q_star": None,
           "soc0_star": 0.5, "matrix": None}  # fmt: skip
    write_sizing_report(res, tmp_path, plots=False)
    text = (tmp_path / "battery_sizing.md").read_text()
    w1 = m1["wltc_class3b"]
    row = next(line for line in text.splitlines() if line.startswith("| WLTC |"))
    assert "no size" in row and f"{w1['reg_pot'] / 1e3:.0f} |" in row
    assert f"{w1['capacity_Ah']:.1f}" not in row and "-1." not in row and "-2." not in row
    assert f"WLTC: eq 4.20 gives no size, since E_reg,pot = E_kin+ - E_res- = {w1['kin_plus'] / 1e3:.0f} - " in text
    assert "NEDC: eq 4.20 gives no size" not in text
    assert "Method 2 against method 1" in text and "stays below it on every cycle" in text


@pytest.fixture(scope="module")
def plant(vehicle_spec):
    return build_plant(vehicle_spec)


def test_the_car_never_recovers_more_than_the_braking_at_the_tyres(vehicle_spec, draggy_spec, plant):
    """The physical bound: what method 2 stores in the cells over a cycle is at most method
    1's braking energy at the tyres, on each sizing cycle and capacity. E_reg,pot (eq 4.17)
    is no such bound: with the former road load the car recovers energy on the WLTC, whose
    E_reg,pot is negative."""
    for spec, cycles in ((vehicle_spec, SIZING_CYCLES), (draggy_spec, ("wltc_class3b",))):
        sweep = capacity_sweep(spec, plant, cycles=cycles, strings=[1, 4, 10], progress=False)
        assert sweep.cycles == cycles
        for i, name in enumerate(cycles):
            braking = recoverable_energy(spec, name)["braking"]
            assert sweep.braking[i] == pytest.approx(braking, rel=1e-12)
            assert np.all(sweep.recovered[i] > 0) and np.all(sweep.recovered[i] <= braking), (name, sweep.recovered[i], braking)
    assert sweep.max_recoverable[0] < 0 < sweep.recovered[0, -1]


def test_unbracketed_crossings_explain_the_gaps():
    """Issue 14, item 8: an equilibrium '-' beside a sign change of Delta E is reported with
    the dropped run's SoC (a hand-made sweep: the run above the step drains below 30 %)."""
    import numpy as np

    from vehicle.studies.battery_sizing import SpeedSweep, equilibrium_points, unbracketed_crossings

    V = np.array([30.0, 31.0, 32.0, 33.0])
    rec = np.array([[[[100.0, 100.0, 100.0, 100.0]]]])
    con = np.array([[[[50.0, 57.0, 300.0, 310.0]]]])  # a step between 31 and 32 km/h
    low = np.array([[[[0.6, 0.59, 0.26, 0.25]]]])  # the runs after the step drain below 30 %
    sw = SpeedSweep(("nedc",), np.array([13.2]), np.array([0.7]), V, rec, con, np.zeros_like(rec), low, np.zeros_like(rec))
    assert not np.isfinite(equilibrium_points(sw)[0, 0, 0])
    (gap,) = unbracketed_crossings(sw)
    assert gap[3:5] == (31.0, 32.0) and gap[5] == 43.0 and gap[6] == -200.0 and gap[7] == 0.26
    # with the SoC above 30 % the crossing is an equilibrium, and no gap is reported
    sw2 = SpeedSweep(("nedc",), np.array([13.2]), np.array([0.7]), V, rec, con, np.zeros_like(rec), low + 0.1, np.zeros_like(rec))
    assert np.isfinite(equilibrium_points(sw2)[0, 0, 0]) and unbracketed_crossings(sw2) == []


# NREL FASTSim's vehicle database (fastsim/resources/FASTSim_py_veh_db.csv, BSD-3-Clause), the
# 2016 Ford Escape 4cyl 2WD, a C-segment SUV: dragCoef 0.355, frontalAreaM2 3.066, wheelRrCoef
# 0.006. Air density 1.2 kg/m^3, g 9.81 m/s^2.
ESCAPE_CDA = 0.355 * 3.066  # m^2
ESCAPE_RR = 0.006


def test_the_stand_ins_road_load_against_a_published_c_suv(vehicle_spec):
    """Issue 12's recheck of the stand-in's road load. Its f2 (0.65 N/(m/s)^2) is the Escape's
    aerodynamic drag, 0.5 rho CdA, within 1 %; its f0 (250 N) is 2.7 times the Escape's rolling
    resistance at the stand-in's mass (94 N): the rest is what seed Table 3.4's 30 N m at
    130 km/h (ratio 12, radius 0.300 m, eta 0.95) needs, 28.9 N m with 250 N against 24.8 N m
    with 94 N (the expected torques are F R / (i eta), computed here)."""
    ch, ax = vehicle_spec.chassis, vehicle_spec.rear_axle
    assert ch.road_load_f2 == pytest.approx(0.5 * 1.2 * ESCAPE_CDA, rel=0.01)
    f0_escape = ESCAPE_RR * ch.mass * 9.81
    assert ch.road_load_f0 / f0_escape == pytest.approx(2.65, abs=0.05)
    v = 130 / 3.6

    def torque(f0):
        return (f0 + ch.road_load_f1 * v + ch.road_load_f2 * v**2) * ch.rolling_radius / (ax.ratio * ax.efficiency)

    assert torque(ch.road_load_f0) == pytest.approx(30.0, rel=0.05)  # seed Table 3.4
    assert torque(f0_escape) == pytest.approx(24.8, abs=0.1)


def test_with_a_published_rolling_resistance_method_1_meets_fig_4_5_in_part(vehicle_spec):
    """With the Escape's rolling resistance (f0 94 N) the stand-in's method 1 (eq 4.17) gives
    the WLTC a size (1.3 MJ, 7.6 Ah) where 250 N gives none (-285 kJ), the NEDC stays below the
    seed's 10 Ah (Fig 4.5: 8.4 Ah) and the Artemis grows (26 Ah; the seed: above 30 Ah). The
    shipped default keeps 250 N for Table 3.4 (the test above): the seed's chapter-3 and
    chapter-4 numbers cannot both be met by one road load of this car."""
    ch = vehicle_spec.chassis
    published = vehicle_spec.model_copy(update={"chassis": ch.model_copy(update={"road_load_f0": ESCAPE_RR * ch.mass * 9.81})})
    q = {c: recoverable_energy(published, c, 0.1) for c in ("nedc", "wltc_class3b", "artemis")}
    assert q["wltc_class3b"]["reg_pot"] > 1.0e6
    assert q["nedc"]["capacity_Ah"] < 10.0
    assert q["artemis"]["capacity_Ah"] > 25.0 > 18.5 > recoverable_energy(vehicle_spec, "artemis", 0.1)["capacity_Ah"]
    assert recoverable_energy(vehicle_spec, "wltc_class3b", 0.1)["reg_pot"] < 0


def test_the_seeds_10_ah_at_4_4_ah_is_not_the_cells_charge_limit(vehicle_spec, plant):
    """Seed Fig 4.7: a 4.4 Ah pack recovers about 10 Ah over the WLTP. Issue 12 asked whether the
    default cell's 12C charge limit is why the stand-in recovers 2.8 Ah: with the limit raised
    to 400C (1760 A, beyond the machine's generating envelope at 48 V) it recovers 5.0 Ah, with
    the published rolling resistance as well 5.7 Ah. The charge limit accounts for a factor of
    1.8, not the seed's 3.6: the rest is how much of its 2.2 Ah window (30-80 % SoC) the car
    empties by electric traction between brakings, which the seed's confidential car and
    strategy data set."""
    from vehicle.battery import CellTable

    def q_act(spec, c_rate):
        cell = CellTable.power_cell(capacity_Ah=4.4, r_discharge=3.0e-3, r_charge=3.3e-3, c_rate_discharge=max(20.0, c_rate),
                                    c_rate_charge=c_rate, source="test")  # fmt: skip
        return float(capacity_sweep(spec, build_plant(spec, cell=cell), cycles=("wltc_class3b",), strings=[1], progress=False).q_act_Ah[0, 0])

    default = q_act(vehicle_spec, 12.0)
    unlimited = q_act(vehicle_spec, 400.0)
    ch = vehicle_spec.chassis
    published = vehicle_spec.model_copy(update={"chassis": ch.model_copy(update={"road_load_f0": ESCAPE_RR * ch.mass * 9.81})})
    assert default == pytest.approx(2.8, abs=0.2)
    assert unlimited < 6.0 and unlimited / default < 2.0
    assert q_act(published, 400.0) < 6.0  # seed: about 10
