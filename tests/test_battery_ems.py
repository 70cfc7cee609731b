"""Battery, energy management and battery sizing (seed chapter 4)."""

import h5py
import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from vehicle.battery import ocv_nmc_graphite, pack_current
from vehicle.parameter_sets import CELL_4AH4_NMC
from p4base.cycles import load_cycle
from vehicle.model import MODE_ELECTRIC, simulate
from vehicle.run import resample, run_cycle
from vehicle.spec import build_configs, build_plant
from vehicle.studies.battery_sizing import (
    capacity_sweep,
    equilibrium_points,
    recoverable_energy,
    save_sweep,
    soc_corrected_fuel,
    speed_sweep,
)  # fmt: skip
from vehicle.studies.sizing_report import saturation_capacity
from vehicle.sweep import run_sweep


@pytest.fixture(scope="module")
def plant(vehicle_spec):
    return build_plant(vehicle_spec)


def test_ocv_default_matches_the_reference_data():
    """shared/docs/reference-data.md: the LG M50 full cell runs from about 3.3 V at 10 % to
    4.1 V at 90 % SoC (within 0.05 V), rising monotonically."""
    assert ocv_nmc_graphite(0.1) == pytest.approx(3.30, abs=0.05)
    assert ocv_nmc_graphite(0.9) == pytest.approx(4.10, abs=0.05)
    assert np.all(np.diff(ocv_nmc_graphite(np.linspace(0.05, 1, 50))) > 0)


@settings(max_examples=50, deadline=None)
@given(power=st.floats(-40e3, 40e3), n=st.integers(1, 10), soc=st.floats(0.15, 0.9))
def test_zero_order_current_solves_eq_4_3(power, n, soc):
    """Eq 4.4 is the physical root of P = V_oc I - R I^2 (eq 4.3)."""
    voc, r_dis, r_chg, *_ = CELL_4AH4_NMC.pack(n, soc)
    r = r_dis if power >= 0 else r_chg
    if power > voc**2 / (4 * r):
        return  # beyond the pack's largest power: no real current
    i = pack_current(voc, r, power)
    assert voc * i - r * i**2 == pytest.approx(power, abs=1e-6 * max(abs(power), 1.0))
    if power >= 0:
        assert i < voc / (2 * r) + 1e-9  # the smaller root (the other is beyond the largest power)


def test_soc_agrees_with_coulomb_counting(plant, vehicle_spec):
    """Seed eq 4.2: the SoC change equals the battery current integral (discharge / eta_c,
    charge x eta_c) over the capacity, to 1e-9; the counters equal the recorded current's
    own integral (numpy over the trace) to 1e-9."""
    cfg = build_configs(vehicle_spec, 3, n_parallel=np.array([1.0, 3, 8]), soc0=0.6)
    run = run_cycle(plant, cfg, "wltc_class3b", dt=0.1, record=True)
    e = run.energy
    eta = CELL_4AH4_NMC.eta_charge
    Q = cfg.n_parallel * CELL_4AH4_NMC.capacity_Ah
    expected = -(e["battery_discharge_Ah_out"] / eta - eta * e["battery_charge_Ah_in"]) / Q
    np.testing.assert_allclose(run.final["soc"] - 0.6, expected, rtol=1e-9, atol=1e-12)
    i = run.trace["battery_current"]
    np.testing.assert_allclose(np.maximum(i, 0).sum(axis=1) * 0.1 / 3600, e["battery_discharge_Ah_out"], rtol=1e-9)
    np.testing.assert_allclose(np.maximum(-i, 0).sum(axis=1) * 0.1 / 3600, e["battery_charge_Ah_in"], rtol=1e-9)
    assert np.all(e["battery_discharge_Ah_out"] > 1.0) and np.all(e["battery_charge_Ah_in"] > 1.0)  # the battery did work


def _first_limits(plant, spec, **kw):
    """P4 torque limits of the first step at 20 km/h, for configurations given by ``kw``."""
    n = len(next(iter(kw.values())))
    cfg = build_configs(spec, n, n_parallel=30.0, **kw)  # a pack whose currents do not bind
    res = simulate(plant, cfg, np.full(11, 20 / 3.6), dt=0.1, record=True)
    return res.trace["p4_torque_limit_max"][:, 0], res.trace["p4_torque_limit_min"][:, 0]


@pytest.mark.parametrize(
    ("field", "values", "expect_trac", "expect_regen"),
    [
        # seed 4.3.1: traction derated from 30 % to zero at 20 % SoC
        ("soc0", [0.5, 0.30, 0.25, 0.20, 0.15], [1, 1, 0.5, 0, 0], None),
        # regeneration derated from 80 % to zero at 90 % SoC
        ("soc0", [0.5, 0.80, 0.85, 0.90, 0.95], None, [1, 1, 0.5, 0, 0]),
        # winding temperature 110 -> 130 degC (coolant 50 degC + rise), both directions
        ("motor_rise0", [0.0, 60.0, 70.0, 80.0, 90.0], [1, 1, 0.5, 0, 0], [1, 1, 0.5, 0, 0]),
        # battery temperature 50 -> 60 degC
        ("battery_temperature0", [25.0, 50.0, 55.0, 60.0, 65.0], [1, 1, 0.5, 0, 0], [1, 1, 0.5, 0, 0]),
    ],
)
def test_each_derating_acts_where_the_seed_says(plant, vehicle_spec, field, values, expect_trac, expect_regen):
    tmax, tmin = _first_limits(plant, vehicle_spec, **{field: np.array(values)})
    assert tmax[0] > 50 and tmin[0] < -50  # the machine's own limits at 20 km/h
    if expect_trac is not None:
        np.testing.assert_allclose(tmax / tmax[0], expect_trac, atol=1e-9)
    if expect_regen is not None:
        np.testing.assert_allclose(tmin / tmin[0], expect_regen, atol=1e-9)


def test_battery_current_limit_binds_through_the_inverted_map(plant, vehicle_spec):
    """Eq 4.5: with one 4.4 Ah string (20C = 88 A) the traction limit is the torque whose DC
    current the battery can give, from the inverted DC-current map (well below the envelope)."""
    cfg = build_configs(vehicle_spec, 2, n_parallel=np.array([1.0, 30.0]), soc0=0.6)
    res = simulate(plant, cfg, np.full(11, 40 / 3.6), dt=0.1, record=True)
    t1, t30 = res.trace["p4_torque_limit_max"][:, 0]
    assert t1 < 0.5 * t30
    # the DC current at that torque is the battery's limit (less its voltage drop), as a DC-link current
    w = 40 / 3.6 / vehicle_spec.chassis.rolling_radius * vehicle_spec.rear_axle.ratio
    from maps.io import read_map_file

    maps = read_map_file(vehicle_spec.rear_axle.motor_map)
    voc, r, _, i_dis, _ = CELL_4AH4_NMC.pack(1, 0.6)
    i_dc_max = (voc - r * i_dis) * i_dis / maps.machine["V_dc"]
    assert float(maps.i_dc(w, t1)) == pytest.approx(i_dc_max, rel=0.02)


def test_simple_hybrid_rules(plant, vehicle_spec):
    """Seed 4.3.2 on the WLTC: pure electric only below V_max,PE with the clutch open and no
    fuel; no blended mode (the P4 gives no traction torque while the engine drives);
    regeneration first (friction brakes only with the P4 at its limit); start and stop: no
    idle fuel at standstill, which the conventional car burns (0.64 l/h)."""
    cfg = build_configs(vehicle_spec, 2, strategy=["simple_hybrid", "conventional"], start_stop=np.array([1.0, 0.0]), n_parallel=6.0)
    run = run_cycle(plant, cfg, "wltc_class3b", dt=0.1, record=True)
    tr = {k: v[0] for k, v in run.trace.items()}
    ev = tr["mode"] == MODE_ELECTRIC
    assert ev.sum() > 1000
    assert np.all(tr["clutch"][ev] == 0) and np.all(tr["engine_torque"][ev] == 0)
    # no fuel in electric mode but the idle flow while the engine finishes its minimum on-time (2 s)
    idle = 0.64 * 0.745 / 3600
    assert np.all((tr["fuel_rate"][ev] == 0) | np.isclose(tr["fuel_rate"][ev], idle, rtol=1e-12))
    assert np.mean(tr["fuel_rate"][ev] == 0) > 0.8
    assert np.all(tr["v_ref"][ev] <= vehicle_spec.ems.max_electric_speed + 0.5)
    engine = (tr["clutch"] == 1) & (tr["engine_torque"] > 0)
    assert engine.sum() > 1000 and np.all(tr["p4_torque"][engine] <= 0)
    braking = tr["brake_force"] > 1.0
    assert np.all(tr["p4_torque"][braking] <= tr["p4_torque_limit_min"][braking] + 1e-6)
    stopped = (tr["v"] == 0) & (tr["v_ref"] == 0)
    assert np.all(tr["fuel_rate"][stopped] == 0)
    conv_stopped = (run.trace["v"][1] == 0) & (run.trace["v_ref"][1] == 0)
    np.testing.assert_allclose(run.trace["fuel_rate"][1][conv_stopped], 0.64 * 0.745 / 3600, rtol=1e-12)


def test_recoverable_energy_closed_form(vehicle_spec, tmp_path):
    """Method 1 on a trapezoid trace (0 -> 72 km/h at 1 m/s^2, cruise, -> 0 at 0.8 m/s^2):
    E_kin+ = M V^2/2, and the resistance work while decelerating is f0 V^2/(2d) + f2 V^4/(4d)."""
    V, a, d = 20.0, 1.0, 0.8
    t = np.arange(0, V / a + 30 + V / d + 10 + 1e-9, 0.5)
    v = np.clip(np.minimum(a * t, V - d * (t - V / a - 30)), 0, V)
    path = tmp_path / "trapezoid.csv"
    path.write_text("time_s,speed_kmh\n" + "\n".join(f"{x:.1f},{y * 3.6:.6f}" for x, y in zip(t, v)))
    e = recoverable_energy(vehicle_spec, str(path), dt=0.05)
    M, ch = vehicle_spec.chassis.mass, vehicle_spec.chassis
    assert e["kin_plus"] == pytest.approx(0.5 * M * V**2, rel=0.01)
    assert e["res_minus"] == pytest.approx(ch.road_load_f0 * V**2 / (2 * d) + ch.road_load_f2 * V**4 / (4 * d), rel=0.01)
    assert e["reg_pot"] == pytest.approx(e["kin_plus"] - e["res_minus"])
    assert e["capacity_Ah"] == pytest.approx(e["reg_pot"] / 1e3 / (3.6 * 48.2), rel=0.01)


@pytest.fixture(scope="module")
def cap_sweep(plant, vehicle_spec):
    return capacity_sweep(vehicle_spec, plant, strings=[1, 2, 4, 6, 8, 10], progress=False)


@pytest.fixture(scope="module")
def cap_sweep_cool(plant, vehicle_spec):
    """The same sweep with the motor-temperature derating moved out of reach."""
    off = vehicle_spec.model_copy(update={"ems": vehicle_spec.ems.model_copy(update={"motor_temperature": (300.0, 320.0)})})
    return capacity_sweep(off, build_plant(off), strings=[1, 2, 4, 6, 8, 10], progress=False)


def test_recovered_energy_saturates_and_the_saturation_grows_with_severity(cap_sweep, cap_sweep_cool):
    """Seed Figs 4.6-4.7: the recovered energy rises with capacity and saturates; the seed's
    explanation of the saturation is the e-powertrain's limits, temperatures among them.

    Without the motor-temperature derating the capacity where it saturates grows with the
    cycle's severity, NEDC < FTP-75 < WLTC < Artemis (the order of Fig 4.7). With the seed's
    derating (110-130 degC, 4.3.1) and the winding rise the thermal K was identified for (the
    map file's loss basis, issue 12), three chained WLTC and Artemis cycles heat the winding
    into it: they recover at least 10 % less at the largest pack and saturate earlier, while
    the NEDC, which stays cool, is unchanged (to 1e-3). (Before the fix the car fed K copper and iron
    only, the winding rise was 30-40 % low, the derating never acted and the order held with
    it too: the order with the derating was an artefact of that bug.)"""
    for cs, drift in ((cap_sweep, 0.03), (cap_sweep_cool, 0.01)):
        r = cs.recovered
        assert np.all(np.diff(r, axis=1) > -0.01 * r[:, -1:])
        gains = np.diff(r, axis=1) / np.diff(cs.capacity_Ah)
        assert np.all(gains[:, -1] < 0.2 * gains[:, 0])
        # the chained runs are charge-sustaining: the last cycle's SoC change is small (1 %;
        # with the derating acting, 3 %: the winding still warms from the second cycle to the
        # third, so the third is not yet the periodic state: Artemis at 8.8 Ah, -2.7 %)
        assert np.all(np.abs(cs.delta_soc) < drift), cs.delta_soc
        assert np.all(cs.reduction > 0)
    assert cap_sweep.cycles == ("nedc", "ftp75", "wltc_class3b", "artemis")
    sat_cool = saturation_capacity(cap_sweep_cool)
    assert np.all(np.diff(sat_cool) > 0), sat_cool
    hot = np.array([c in ("wltc_class3b", "artemis") for c in cap_sweep.cycles])
    ratio = cap_sweep.recovered[:, -1] / cap_sweep_cool.recovered[:, -1]
    assert np.all(ratio[hot] < 0.9), ratio
    assert ratio[0] == pytest.approx(1.0, abs=1e-3)  # NEDC: the winding touches 110 degC at most (4e-7)
    assert np.all(saturation_capacity(cap_sweep)[hot] < sat_cool[hot]), (saturation_capacity(cap_sweep), sat_cool, cap_sweep.winding_end_C)
    # the derating acts on the hot cycles: their winding ends the chain near or in its band
    assert np.all(np.nanmax(cap_sweep.winding_end_C[hot], axis=1) > 100.0)
    assert np.nanmax(cap_sweep.winding_end_C[0]) < 110.0


def test_soc_correction_follows_the_soc_change(cap_sweep, plant, vehicle_spec):
    """The corrected fuel adds fuel where the SoC fell and credits it where the SoC rose, in
    proportion to the stored energy; a run that returns to its SoC is (nearly) uncorrected."""
    cfg = build_configs(vehicle_spec, 2, n_parallel=4.0, soc0=np.array([0.35, 0.85]), max_electric_speed=np.array([1e3, 0.0]))
    run = run_cycle(plant, cfg, "nedc", dt=0.1)
    corrected = soc_corrected_fuel(plant, run.energy, run.distance[0])
    dsoc = run.final["soc"] - np.array([0.35, 0.85])
    assert np.all(np.sign(corrected - run.fuel_l_per_100km) == -np.sign(dsoc)) and np.all(np.abs(dsoc) > 0.01)
    # charge-sustaining chained runs of method 2: the correction is below 0.05 l/100 km
    assert np.all(np.abs(cap_sweep.fuel_corrected - cap_sweep.fuel) < 0.05)


def test_higher_soc0_moves_equilibria_to_smaller_capacities(plant, vehicle_spec):
    """Seed Figs 4.12-4.15: the smallest capacity with an equilibrium point (Delta E = 0 at
    some V_max,PE) falls as the initial SoC rises."""
    sweep = speed_sweep(vehicle_spec, plant, cycles=("nedc",), strings=[2, 4, 5, 6, 8, 10], soc0=[0.5, 0.6, 0.7],
                        speeds_kmh=range(26, 37), progress=False)  # fmt: skip
    v_star = equilibrium_points(sweep)[0]
    smallest = [sweep.capacity_Ah[np.argmax(np.isfinite(v_star[:, z]))] if np.isfinite(v_star[:, z]).any() else np.inf for z in range(3)]
    assert smallest[2] < np.inf and smallest[0] >= smallest[1] >= smallest[2] and smallest[0] > smallest[2]
    # where an equilibrium exists, driving at V* leaves Delta E ~ 0 in the sweep's own terms
    assert np.nanmax(v_star) < 36 and np.nanmin(v_star) > 26


def test_dask_cluster_gives_the_same_sweep(plant, vehicle_spec):
    """A LocalCluster runs the chunks and returns what the local run returns."""
    from distributed import Client, LocalCluster

    _t, v = resample(load_cycle("nedc"), 0.1)
    cfg = build_configs(vehicle_spec, 12, n_parallel=np.arange(1, 13.0))
    local = run_sweep(plant, cfg, v, chunk=5, progress=False)
    with LocalCluster(n_workers=1, threads_per_worker=2, processes=False, dashboard_address=None) as cluster, Client(cluster) as client:
        remote = run_sweep(plant, cfg, v, chunk=5, scheduler=client, progress=False)
    for k in ("fuel_mass", "battery_in", "p4_mech"):
        np.testing.assert_array_equal(local["energy"][k], remote["energy"][k])
    np.testing.assert_array_equal(local["final"]["soc"], remote["final"]["soc"])


def test_sweep_results_are_saved_with_their_inputs(plant, vehicle_spec, tmp_path):
    sweep = speed_sweep(vehicle_spec, plant, cycles=("nedc",), strings=[2, 4], soc0=[0.6], speeds_kmh=[25, 35], progress=False)
    path = save_sweep(tmp_path / "s.h5", sweep, spec_text="name: x")
    with h5py.File(path, "r") as f:
        g = f["speed_sweep"]
        np.testing.assert_array_equal(g["capacity"][()], [8.8, 17.6])
        np.testing.assert_array_equal(g["speed"][()], [25, 35])
        assert g["recovered"].shape == (1, 2, 1, 2) and g["recovered"].dims[3][0].name.endswith("speed")
        assert f.attrs["spec_yaml"] == "name: x"
    assert not list(tmp_path.glob(".*tmp"))


def test_envelope_follows_the_battery_voltage(plant, vehicle_spec):
    """Above base speed the torque limit scales with the DC voltage (w psi <= V): a nearly
    empty pack (lower V_oc) gives less torque at 100 km/h than a full one, in proportion to
    the voltage to within 15 % (the map's envelope is interpolated at w V_map / V); at 10
    km/h (below base speed) the limit does not depend on it."""
    from vehicle.battery import ocv_nmc_graphite

    def limit(kmh, soc):
        cfg = build_configs(vehicle_spec, 1, n_parallel=30.0, soc0=soc)
        res = simulate(plant, cfg, np.full(21, kmh / 3.6), dt=0.1, record=True)
        return res.trace["p4_torque_limit_max"][0, 10], res.trace["battery_voltage"][0, 9]

    (t_lo, v_lo), (t_hi, v_hi) = limit(100, 0.35), limit(100, 0.78)
    assert t_lo < t_hi
    assert (t_hi / t_lo) == pytest.approx(v_hi / v_lo, rel=0.15)
    assert limit(10, 0.35)[0] == pytest.approx(limit(10, 0.78)[0], rel=1e-4)  # the envelope is flat there to 1e-5
    assert ocv_nmc_graphite(0.78) > ocv_nmc_graphite(0.35)


def test_electric_cruise_torque_is_the_road_load_through_the_rear_path(plant, vehicle_spec):
    """Pure electric at a constant 25 km/h on the flat: the P4 gives the road load through the
    reduction and differential, T = (f0 + f1 V + f2 V^2) R / (tau eta) (seed eqs 2.9,
    2.11-2.13, motoring: eta on the way to the wheels), and the rear path loses (1 - eta) of
    the shaft work. Expected values from the spec's numbers, not from the kernel's helpers."""
    ch, ax = vehicle_spec.chassis, vehicle_spec.rear_axle
    v, dt = 25 / 3.6, 0.5
    cfg = build_configs(vehicle_spec, 1, strategy="simple_hybrid", max_electric_speed=200 / 3.6, n_parallel=100.0)
    res = simulate(plant, cfg, np.full(241, v), dt=dt, record=True)
    assert np.all(res.trace["mode"][0] == MODE_ELECTRIC)
    road = ch.road_load_f0 + ch.road_load_f1 * v + ch.road_load_f2 * v**2
    expected = road * ch.rolling_radius / (ax.ratio * ax.efficiency)
    np.testing.assert_allclose(res.trace["p4_torque"][0][1:], expected, rtol=1e-9)
    e = res.energy
    assert e["rear_path_loss"][0] == pytest.approx((1 - ax.efficiency) * e["p4_mech"][0], rel=1e-9)


def test_regression_winding_rise_is_fed_every_loss(plant, vehicle_spec):
    """The thermal K of the map file is per watt of copper + iron + magnet loss (its
    ``loss_basis``); the car fed it copper + iron only, 30-40 % low on the seed machine. In a
    steady electric cruise the rise must follow K P (1 - exp(-t / tau)) with P the file's total
    loss at the operating point (first order from zero, seed eq 3.95; K, tau and P read from
    the map file by the reader, not by the kernel). 0.5 %: the kernel interpolates K, tau and
    P on the same grid the reader does, the small rest is the driver's speed ripple."""
    from maps.io import read_map_file

    mm = read_map_file(vehicle_spec.rear_axle.motor_map)
    v, T_end, dt = 30 / 3.6, 900.0, 0.5
    ref = np.full(int(T_end / dt) + 1, v)
    cfg = build_configs(vehicle_spec, 1, strategy="simple_hybrid", max_electric_speed=200 / 3.6, n_parallel=100.0, soc0=0.6)
    res = simulate(plant, cfg, ref, dt=dt, record=True)
    mode = res.trace["mode"][0]
    assert np.all(mode == MODE_ELECTRIC)  # the P4 alone drives the whole run
    w = float(np.median(res.trace["p4_speed"][0]))
    t = float(np.median(res.trace["p4_torque"][0]))
    assert np.ptp(res.trace["p4_torque"][0][10:]) < 1e-3 * abs(t)
    K, tau = (float(x) for x in mm.thermal_K_tau("winding", w, t))
    P = float(mm.losses(w, t))
    assert float(mm.p_magnet(w, t)) > 0.03 * P  # the magnet loss is 5 % of the total at this point
    expected = K * P * (1 - np.exp(-T_end / tau))
    assert res.final["winding_rise"][0] == pytest.approx(expected, rel=5e-3)
