"""Issue 18, part: the split laws of the kernel (prescribed, ECMS) and the dynamic programming on
the forward model's own step. References: the Simple Hybrid's own run (the prescribed law fed
its decisions must reproduce it exactly), charge sustenance, and the rule that no strategy may
beat the DP on the DP's own objective."""

from __future__ import annotations

import numpy as np
import pytest

from p4base.cycles import DriveCycle, load_cycle
from vehicle.kernel.layout import _X
from vehicle.model import simulate
from vehicle.optimal.dp import THERMAL_LEVELS, reference_states, solve
from vehicle.optimal.study import SOC_RANGE, SOC_TOLERANCE, _compare, tune_ecms
from vehicle.run import resample
from vehicle.spec import build_configs, build_plant

DT = 1.0  # the DP's step: the cycles are given at 1 Hz


@pytest.fixture(scope="module")
def car(vehicle_spec):
    return vehicle_spec, build_plant(vehicle_spec)


@pytest.fixture(scope="module")
def wltc_low(car):
    """The WLTC's low phase (0-589 s): stops, electric driving, regeneration, engine traction."""
    c = load_cycle("wltc_class3b")
    k = int(np.searchsorted(c.time, 589.0)) + 1
    return resample(DriveCycle("wltc_low", c.time[:k], c.speed[:k], c.source), DT, 1)[1]


def test_the_prescribed_law_fed_the_rules_decisions_is_the_rule(car, wltc_low):
    """The Simple Hybrid's recorded modes (electric or not), given to the prescribed law with
    no P4 torque while the engine drives, drive the same car: the same fuel and SoC to
    rounding. (The split law changes nothing else of the step.)"""
    spec, plant = car
    sh = build_configs(spec, 1, strategy="simple_hybrid")
    run = simulate(plant, sh, wltc_low, dt=DT, record=True)
    split = np.zeros((2, wltc_low.size))
    split[1, :-1] = run.trace["mode"][0] == 2
    again = simulate(plant, build_configs(spec, 1, strategy="prescribed"), wltc_low, dt=DT, split=split)
    assert again.energy["fuel_mass"][0] == pytest.approx(run.energy["fuel_mass"][0], rel=1e-12)
    assert again.final["soc"][0] == pytest.approx(run.final["soc"][0], rel=1e-12)


def test_a_prescribed_charging_torque_charges_and_costs_fuel(car, wltc_low):
    """Load-point shifting: -20 N m on the P4 whenever the engine drives raises the final SoC
    and the fuel against no split; +20 N m lowers both (the battery's energy balance closes
    either way, vehicle.run's residual)."""
    spec, plant = car
    cfg = build_configs(spec, 3, strategy="prescribed")
    split = np.zeros((3, 2, wltc_low.size))
    split[1, 0, :], split[2, 0, :] = -20.0, 20.0
    r = simulate(plant, cfg, wltc_low, dt=DT, split=split)
    fuel, soc = r.energy["fuel_mass"], r.final["soc"]
    assert soc[1] > soc[0] > soc[2] and fuel[1] > fuel[0] > fuel[2]


def test_ecms_tuned_for_charge_sustenance(car, wltc_low):
    spec, plant = car
    s0, err = tune_ecms(plant, spec, wltc_low, None, DT)
    assert abs(err) < SOC_TOLERANCE and 0.5 < s0 < 8.0
    conv = simulate(plant, build_configs(spec, 1, strategy="conventional"), wltc_low, dt=DT)
    ecms = simulate(plant, build_configs(spec, 1, strategy="ecms", ecms_s=s0), wltc_low, dt=DT)
    assert ecms.energy["fuel_mass"][0] < conv.energy["fuel_mass"][0]


@pytest.fixture(scope="module")
def dp_low(car, wltc_low):
    spec, plant = car
    states = reference_states(plant, build_configs(spec, 1, strategy="simple_hybrid"), wltc_low, None, DT)
    pres = build_configs(spec, 1, strategy="prescribed")
    grid = np.linspace(0.2, 0.9, 701)  # 0.1 % of SoC, the default of p4-vehicle optimal
    return solve(plant, pres, wltc_low, None, DT, grid, states=states, tolerance=SOC_TOLERANCE), states


def test_no_strategy_beats_the_dp_at_its_own_final_soc(car, wltc_low, dp_low):
    """The DP (charge-sustaining: final SoC >= SoC0 - 0.5 %) against ECMS tuned to the same
    condition and against the Simple Hybrid's decisions: each of them, if it ends at or above
    the DP's floor, must burn at least the DP's fuel (its optimum's run), less the grid's
    error: 0.5 %, the convergence tested on the NEDC below."""
    spec, plant = car
    dp, _ = dp_low
    assert dp.soc[-1] >= spec.battery.soc_initial - SOC_TOLERANCE
    s0, _ = tune_ecms(plant, spec, wltc_low, None, DT)
    ecms = simulate(plant, build_configs(spec, 1, strategy="ecms", ecms_s=s0), wltc_low, dt=DT)
    floor = spec.battery.soc_initial - SOC_TOLERANCE
    assert ecms.final["soc"][0] >= floor - 1e-3
    assert dp.fuel <= ecms.energy["fuel_mass"][0] * 1.005
    sh = simulate(plant, build_configs(spec, 1, strategy="simple_hybrid"), wltc_low, dt=DT)
    if sh.final["soc"][0] >= floor:
        assert dp.fuel <= sh.energy["fuel_mass"][0] * 1.005
    conv = simulate(plant, build_configs(spec, 1, strategy="conventional"), wltc_low, dt=DT)
    assert dp.fuel < conv.energy["fuel_mass"][0]


STANDARD = ("nedc", "wltc_class3b", "ftp75", "artemis")
# (cycle, SoC grid step): the shipped 0.1 % on the NEDC and the WLTC; on the FTP-75 and the
# Artemis, where the winding reaches the seed's 110-130 degC derating and the winding's rise
# becomes the DP's third state (11 levels, about 11 times the work), 0.2 % to keep the test's
# time (the command's default 0.1 % is measured by `p4-vehicle optimal`; from 0.2 % to 0.1 %
# the other cycles' DP fuel moved 0.16-0.50 %, and the claim holds at both)
CASES = [("nedc", 0.001), ("wltc_class3b", 0.001), ("ftp75", 0.002), ("artemis", 0.002)]


@pytest.mark.parametrize("cycle, soc_step", CASES, ids=[c for c, _ in CASES])
def test_the_dp_is_the_least_fuel_on_the_standard_cycles(car, cycle, soc_step):
    """Issue 18's "Done when", on the command's own path (``study._compare``, 1 s step, the
    seed's motor derating):

    - the DP's SoC-corrected fuel is at or below the conventional car's, the Simple Hybrid's
      and ECMS's (a DP that a rule beats is wrong), on each standard cycle, with no margin;
    - its optimum replayed through the forward model burns the DP's own cost (the cost-to-go
      at SoC0) within 0.5 %, and ends within the charge-sustaining band;
    - on the NEDC, halving the grid step (0.05 %) changes the DP's fuel by less than 0.5 %.
      The NEDC is the cycle that converges slowest (its long low-power electric stretches move
      the SoC by less than a grid step a second: from 0.2 % to 0.1 % it moved 0.50 %, the
      others 0.16-0.35 %), so it is the one checked here; `p4-vehicle optimal` reports all four.
    - where the winding reaches the derating, the DP carries its rise as a state."""
    spec, plant = car
    n_soc = int(round((SOC_RANGE[1] - SOC_RANGE[0]) / soc_step)) + 1
    _, res, tr, own, conv = _compare(plant, spec, cycle, DT, n_soc, soc_step, cycle == "nedc")
    best = res["dp"]["fuel_soc_corrected_l_100km"]
    for s in ("conventional", "simple_hybrid", "ecms"):
        assert best <= res[s]["fuel_soc_corrected_l_100km"], s
    assert abs(own["rel"]) < 0.005
    assert res["dp"]["soc_final"] >= spec.battery.soc_initial - SOC_TOLERANCE
    if cycle == "nedc":
        assert abs(conv["rel"]) < 0.005, conv
    if cycle in ("ftp75", "artemis"):
        assert own["rise_levels"] == THERMAL_LEVELS


def test_the_reference_states_are_the_forward_run(car, wltc_low):
    """reference_states runs the kernel's own step loop: its last state is the forward run's
    final state."""
    spec, plant = car
    sh = build_configs(spec, 1, strategy="simple_hybrid")
    xs, _ = reference_states(plant, sh, wltc_low, None, DT)
    run = simulate(plant, sh, wltc_low, dt=DT)
    assert xs[-1, _X.soc] == pytest.approx(run.final["soc"][0], rel=1e-12)
    assert xs[-1, _X.v] == pytest.approx(run.final["v"][0], abs=1e-12)


def test_the_optimal_command_writes_the_comparison(car, tmp_path, capsys, seed_map_path):
    """`p4-vehicle optimal` on the WLTC's low phase (a CSV), a coarse grid: optimal.md,
    optimal.json in the issue's layout, the figures; the DP's SoC-corrected fuel lowest."""
    import json

    from vehicle.cli import main

    from .conftest import EXAMPLES

    c = load_cycle("wltc_class3b")
    k = int(np.searchsorted(c.time, 589.0)) + 1
    csv = tmp_path / "wltc_low.csv"
    csv.write_text("time_s,speed_kmh\n" + "".join(f"{t:g},{3.6 * v:.4f}\n" for t, v in zip(c.time[:k], c.speed[:k])))
    out = tmp_path / "opt"
    code = main(["optimal", str(EXAMPLES / "vehicle" / "c_suv_p4.yaml"), "--motor-map", str(seed_map_path), "--cycle", str(csv),
                 "--soc-step", "0.004", "-o", str(out)])  # fmt: skip
    assert code == 0, capsys.readouterr().err
    data = json.loads((out / "optimal.json").read_text())
    row = data["wltc_low"]
    assert set(row) == {"conventional", "simple_hybrid", "ecms", "dp"}
    for s in row.values():
        assert {"fuel_l_100km", "fuel_soc_corrected_l_100km", "soc_final", "runtime_s"} <= set(s)
    corrected = {s: v["fuel_soc_corrected_l_100km"] for s, v in row.items()}
    assert corrected["dp"] <= min(corrected.values()) + 1e-12
    # the replay's check is the NEDC test above; here, a 0.4 % grid on a 589 s phase, the
    # cost-to-go's interpolation error is a few percent of 100 g: only that it is reported
    assert abs(row["dp"]["replay_vs_dp_cost"]) < 0.05
    assert (out / "optimal_fuel.png").is_file() and (out / "optimal_wltc_low.png").is_file()
    assert "behind DP" in (out / "optimal.md").read_text()


def test_the_closed_loop_controls_replay_to_the_same_run(car, wltc_low, dp_low):
    """The DP's policy is run on the forward model's own states (closed loop); its controls,
    given back to simulate open loop, drive the identical run."""
    spec, plant = car
    dp, _ = dp_low
    pres = build_configs(spec, 1, strategy="prescribed")
    a = simulate(plant, pres, wltc_low, dt=DT, split=dp.split)
    assert a.final["soc"][0] == pytest.approx(dp.soc[-1], abs=1e-12)
    assert a.energy["fuel_mass"][0] == pytest.approx(dp.fuel, rel=1e-12)


@pytest.mark.parametrize("strategy", ["ecms", "prescribed", "simple_hybrid"])
def test_recording_changes_nothing(car, wltc_low, strategy):
    """Regression: with a split law the charging side of the battery limits was computed only
    when the trace was recorded, so a recorded replay and an unrecorded one (the DP's stages)
    were two different cars (2.5 % of fuel on the NEDC)."""
    spec, plant = car
    cfg = build_configs(spec, 1, strategy=strategy, ecms_s=3.0)
    split = np.zeros((2, wltc_low.size))
    split[0, :] = -40.0  # charge hard whenever the engine drives: the charge limit binds
    a = simulate(plant, cfg, wltc_low, dt=DT, split=split)
    b = simulate(plant, cfg, wltc_low, dt=DT, split=split, record=True)
    assert a.energy["fuel_mass"][0] == b.energy["fuel_mass"][0] and a.final["soc"][0] == b.final["soc"][0]


def test_the_rise_interpolation_is_scipys_pchip():
    """The DP's cost-to-go in the winding rise: inside the rise grid (both neighbours of an
    interval on the grid) the monotone cubic equals scipy's PchipInterpolator (Fritsch-Carlson
    slopes, the independent reference) on the default non-uniform levels, for a convex, a
    concave and a kinked value; below and above the grid it is the end level's (clamped); in
    the SoC it is linear. An infeasible level (inf) leaves the nearer level to decide."""
    from scipy.interpolate import PchipInterpolator

    from vehicle.optimal.dp import _interp_value2, rise_levels

    grid = rise_levels(60.0, 80.0)
    soc = np.linspace(0.2, 0.9, 8)
    for f in (lambda r: 1e-4 * r**2, lambda r: np.sqrt(r + 1.0), lambda r: np.maximum(r - 57.0, 0.0) ** 1.5):
        levels = f(grid)
        value = levels[:, None] + 0.1 * soc[None, :]  # (n_rise, n_soc), linear in the SoC
        ref = PchipInterpolator(grid, levels)
        for r in np.linspace(grid[1], grid[-2], 97):
            got = _interp_value2(value, soc[0], soc[1] - soc[0], 0.45, grid, r)
            assert got == pytest.approx(float(ref(r)) + 0.1 * 0.45, rel=1e-12, abs=1e-12), r
        assert _interp_value2(value, soc[0], soc[1] - soc[0], 0.45, grid, -5.0) == pytest.approx(levels[0] + 0.045)
        assert _interp_value2(value, soc[0], soc[1] - soc[0], 0.45, grid, 95.0) == pytest.approx(levels[-1] + 0.045)
    value = np.ones((grid.size, soc.size))
    value[5] = np.inf  # 60 K infeasible
    assert _interp_value2(value, soc[0], soc[1] - soc[0], 0.45, grid, 56.0) == 1.0
    assert np.isinf(_interp_value2(value, soc[0], soc[1] - soc[0], 0.45, grid, 59.0))


def test_rise_levels_must_be_increasing(car, wltc_low):
    spec, plant = car
    states = reference_states(plant, build_configs(spec, 1, strategy="simple_hybrid"), wltc_low, None, DT)
    for bad in ([0.0, 40.0, 30.0], [0.0, np.nan, 60.0]):
        with pytest.raises(ValueError, match="strictly increasing"):
            solve(plant, build_configs(spec, 1, strategy="prescribed"), wltc_low, None, DT, np.linspace(0.2, 0.9, 8),
                  states=states, levels=bad)  # fmt: skip
