"""Strategies by name (vehicle.strategies): the registry, and strategies side by side in a batch."""

import numpy as np
import pytest

from p4base.specio import SpecError
from vehicle import strategies
from vehicle.run import run_cycle
from vehicle.spec import build_configs, build_plant


def test_the_seed_strategies_are_registered():
    assert list(strategies.STRATEGIES) == ["conventional", "p4_regen", "p1f_regen", "simple_hybrid", "ecms", "prescribed"]
    sh = strategies.get("simple_hybrid")
    assert (sh.use_p4, sh.battery_model, sh.electric_drive, sh.clutch_open_braking) == (True, True, True, True)
    assert not any(strategies.get("conventional").config_fields().values())


def test_unknown_and_duplicate_names_are_refused():
    with pytest.raises(SpecError, match="strategy = 'blended': allowed conventional, p4_regen, p1f_regen, simple_hybrid"):
        strategies.get("blended")
    with pytest.raises(ValueError, match="registered already"):
        strategies.register(strategies.Strategy("p4_regen", "again"))


def test_a_forced_clutch_wins_over_the_configuration(vehicle_spec):
    """The Simple Hybrid always opens the clutch to brake electrically (seed 4.3.2); P4
    regeneration takes the configuration's choice."""
    cfg = build_configs(vehicle_spec, 2, strategy=["simple_hybrid", "p4_regen"], clutch_open_braking=0.0)
    assert cfg.clutch_open_braking.tolist() == [1.0, 0.0]
    with pytest.raises(SpecError, match="3 names for 2 configurations"):
        build_configs(vehicle_spec, 2, strategy=["conventional"] * 3)


def test_a_new_strategy_is_an_entry_and_runs_beside_the_others(vehicle_spec):
    """Registering a combination of the kernel's capabilities is all a new strategy needs; in a
    mixed batch each configuration gives exactly what it gives alone (no cross-talk between
    the parallel runs)."""
    name = "p4_regen_battery_test"
    if name not in strategies.STRATEGIES:
        strategies.register(strategies.Strategy(name, "P4 regeneration with the battery modelled (test)", use_p4=True,
                                                battery_model=True))  # fmt: skip
    plant = build_plant(vehicle_spec)
    names = ["conventional", name, "simple_hybrid"]
    mixed = run_cycle(plant, build_configs(vehicle_spec, 3, strategy=names), "nedc", dt=0.5)
    for k, s in enumerate(names):
        alone = run_cycle(plant, build_configs(vehicle_spec, 1, strategy=s), "nedc", dt=0.5)
        for term, value in alone.energy.items():
            assert mixed.energy[term][k] == value[0], (s, term)
    # the new strategy books the battery (a SoC change) but never drives electrically
    assert mixed.final["soc"][1] != vehicle_spec.battery.soc_initial
    assert mixed.energy["p4_mech"][1] < 0 < mixed.energy["p4_mech"][2] + 1e9
    assert mixed.energy["battery_out"][1] < mixed.energy["battery_out"][2]
    assert np.isclose(mixed.energy["p4_mech"][0], 0.0)
