"""The car at the edges (issue 12): limits that must hold at every step, the distance that
was driven, grades, a machine spun past its map. Expected values from independent models
(the Python engine model, the cell table, numpy's integral of the recorded trace)."""

import numpy as np
import pytest

from p4base.cycles import DriveCycle, load_cycle
from vehicle.model import simulate
from vehicle.parameter_sets import CELL_4AH4_NMC, ENGINE_1_4_TURBO
from vehicle.run import resample, run_cycle
from vehicle.spec import build_configs, build_plant


@pytest.fixture(scope="module")
def plant(vehicle_spec):
    return build_plant(vehicle_spec)


def test_regression_engine_torque_never_exceeds_full_load(plant, vehicle_spec):
    """The full-load limit was taken at the speed predicted half a step ahead, so in a launch
    on the rising part of the curve (130 N m at 1000 rpm to 230 N m at 1750 rpm) the engine
    gave up to 6 N m more than it can at the speed it ran at. Every locked sample of a
    full-throttle run must stay within the Python engine model's full load at the recorded
    engine speed (0.05 N m: the table's chord error on the constant-power part)."""
    t = np.arange(0, 40.01, 0.1)
    ref = np.minimum(t * 4.0, 120 / 3.6)  # more than the car can: full load all the way
    cfg = build_configs(vehicle_spec, 1, strategy="conventional", start_stop=0.0)
    res = simulate(plant, cfg, ref, dt=0.1, record=True)
    tr = {k: v[0] for k, v in res.trace.items()}
    locked = (tr["clutch"] == 1) & (tr["engine_torque"] > 0)
    assert locked.sum() > 100
    limit = ENGINE_1_4_TURBO.max_torque(tr["engine_speed"][locked])
    assert np.max(tr["engine_torque"][locked] - limit) <= 0.05
    assert np.max(tr["engine_torque"][locked] / limit) > 0.99  # it does reach full load


def test_regression_charge_current_stays_within_the_cell_limit(plant, vehicle_spec):
    """Near 80-95 % SoC the charge limit falls to zero; the inverted DC-current map's
    interpolation let the charge current exceed the limit by up to 3 % (braking at 3 m/s^2
    from 60 km/h at 78 % SoC on one string). Over SoC 78-94 %, one to four strings and
    several decelerations the pack current must stay within n_par times the cell's charge
    limit at the SoC the step starts with (the cell table). 1e-4: the limit is checked at
    the speed predicted for the step, the DC power booked at its mean speed."""
    t = np.arange(0, 45.01, 0.1)
    socs = np.linspace(0.78, 0.94, 9)
    worst = 0.0
    for v0, dec in ((60, 3.0), (60, 2.0), (100, 1.5)):
        ref = np.where(t < 20, v0 / 3.6, np.maximum(v0 / 3.6 - dec * (t - 20), 0.0))
        for n in (1.0, 2.0, 4.0):
            cfg = build_configs(vehicle_spec, len(socs), strategy="simple_hybrid", soc0=socs, n_parallel=n)
            res = simulate(plant, cfg, ref, dt=0.1, record=True)
            for k, soc0 in enumerate(socs):
                soc, i_b = res.trace["soc"][k], res.trace["battery_current"][k]
                soc_start = np.r_[soc0, soc[:-1]]  # the trace records the SoC at the end of each step
                limit = np.interp(soc_start, CELL_4AH4_NMC.soc, CELL_4AH4_NMC.i_charge_max) * n
                charging = (i_b < 0) & (limit > 0)
                if charging.any():
                    worst = max(worst, float(np.max(-i_b[charging] / limit[charging])))
    assert 0.99 < worst <= 1 + 1e-4  # the limit binds, and holds


def test_regression_fuel_per_100_km_uses_the_distance_driven(plant, vehicle_spec):
    """A car that cannot follow its cycle drives less than the reference: fuel per 100 km
    divides by the distance driven (numpy's integral of the recorded speed), and the
    reference distance is kept beside it."""
    cyc = load_cycle("us06")
    heavy = build_configs(vehicle_spec, 1, strategy="conventional", mass=6000.0)  # far more than 100 kW can follow
    run = run_cycle(plant, heavy, cyc, dt=0.1, record=True)
    driven = np.trapezoid(np.r_[run.trace["v"][0], run.final["v"][0]], dx=0.1)
    assert run.distance[0] == pytest.approx(driven, rel=1e-3)
    assert run.distance[0] < 0.995 * run.distance_reference[0]
    expected = run.energy["fuel_mass"][0] / 0.745 / (driven / 1e5)
    assert run.fuel_l_per_100km[0] == pytest.approx(expected, rel=1e-3)


def test_regression_a_graded_cycle_is_driven_on_its_grade(plant, vehicle_spec):
    """DriveCycle.grade never reached the kernel: a graded cycle ran flat. On a constant 3 %
    the grade work is M g sin(atan 0.03) times the distance driven."""
    t = np.arange(0, 301.0)
    v = np.full_like(t, 50 / 3.6)
    cyc = DriveCycle("flat50", t, v, "test", grade=np.full_like(t, 0.03))
    cfg = build_configs(vehicle_spec, 1, strategy="conventional", start_stop=0.0)
    run = run_cycle(plant, cfg, cyc, dt=0.1)
    M = vehicle_spec.chassis.mass
    expected = M * 9.80665 * np.sin(np.arctan(0.03)) * run.distance[0]
    assert run.energy["grade"][0] == pytest.approx(expected, rel=1e-9)
    flat = run_cycle(plant, cfg, DriveCycle("flat50", t, v, "test"), dt=0.1)
    assert flat.energy["grade"][0] == 0.0


def test_a_grade_column_in_a_user_cycle(tmp_path):
    p = tmp_path / "hill.csv"
    p.write_text("# a test hill\ntime_s,speed_kmh,grade_percent\n0,0,0\n10,36,5\n20,36,5\n")
    c = load_cycle(p)
    np.testing.assert_allclose(c.grade, [0.0, 0.05, 0.05])
    t, v = resample(c, 1.0)
    assert len(t) == 21


def test_regression_a_machine_past_its_map_is_flagged(vehicle_spec):
    """Rear ratio 14 spins the seed machine to 16,253 rpm at the WLTC's 131 km/h on a
    14,000 rpm map: it ran with zero torque there and no word. The run says how long the
    machine was past its map (time above map speed while moving, from the recorded trace)."""
    spec = vehicle_spec.model_copy(update={"rear_axle": vehicle_spec.rear_axle.model_copy(update={"ratio": 14.0})})
    plant = build_plant(spec)
    run = run_cycle(plant, build_configs(spec, 1), "wltc_class3b", dt=0.1, record=True)
    w_max = plant.m_speed_max
    w = run.trace["v"][0] / spec.chassis.rolling_radius * 14.0
    over = np.sum(w > w_max) * 0.1
    assert over > 10.0
    assert run.p4_overspeed_time[0] == pytest.approx(over, abs=1.0)  # 1 s: mean vs start-of-step speed
    assert any("past its map" in w for w in run.warnings)
    ok = run_cycle(plant if False else build_plant(vehicle_spec), build_configs(vehicle_spec, 1), "wltc_class3b", dt=0.1)
    assert ok.p4_overspeed_time[0] == 0.0 and ok.warnings == []


def test_a_car_that_cannot_follow_its_cycle_is_not_reported_as_a_result(tmp_path, seed_map_path, capsys):
    """Issue 13: US06 on a 10 % grade is beyond the 1.4 l engine (11.9 of 12.9 km driven): the
    run's files are written with the flag (report first, energy.csv follows_cycle 0), and the
    command says so on stderr with exit code 3, not "wrote 3 files" and 0."""
    import csv

    from vehicle.cli import main

    from .conftest import EXAMPLES

    out = tmp_path / "run"
    code = main(["run", str(EXAMPLES / "vehicle" / "c_suv_p4.yaml"), "--motor-map", str(seed_map_path), "--cycle", "us06",
                 "--grade-percent", "10", "--no-plots", "-o", str(out)])  # fmt: skip
    err = capsys.readouterr().err
    assert code == 3
    assert "not a result: us06: the car drove" in err and "cannot follow the cycle" in err
    report = (out / "report.md").read_text()
    assert report.index("## Warnings") < report.index("| cycle |") and "its fuel is not a result" in report
    rows = list(csv.DictReader((out / "energy.csv").open()))
    assert [r["follows_cycle"] for r in rows] == ["0", "0"]
    code = main(["run", str(EXAMPLES / "vehicle" / "c_suv_p4.yaml"), "--motor-map", str(seed_map_path), "--cycle", "nedc",
                 "--no-plots", "-o", str(out)])  # fmt: skip
    assert code == 0 and [r["follows_cycle"] for r in csv.DictReader((out / "energy.csv").open())] == ["1", "1"]
