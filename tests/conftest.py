from pathlib import Path

import pytest

from motor_design.pipeline import run_design
from motor_design.spec import load_spec

ROOT = Path(__file__).resolve().parents[1]
EXAMPLES = ROOT / "examples"


@pytest.fixture(scope="session")
def seed_spec():
    spec, _ = load_spec(EXAMPLES / "seed_48V.yaml")
    return spec


@pytest.fixture(scope="session")
def seed_spec_text():
    """The spec's text as stored in the map file (its vehicle section inlined)."""
    return load_spec(EXAMPLES / "seed_48V.yaml")[1]


@pytest.fixture(scope="session")
def seed_result(seed_spec, seed_spec_text):
    return run_design(seed_spec, seed_spec_text)


@pytest.fixture(scope="session")
def seed_map_path(tmp_path_factory, seed_result, seed_spec_text):
    """The seed machine's map file (with its thermal group), written once per session."""
    from maps.io import write_map_file

    return write_map_file(tmp_path_factory.mktemp("seed_maps") / "maps.h5", seed_result.maps, seed_spec_text, "test")


@pytest.fixture(scope="session")
def vehicle_spec(seed_map_path):
    """The shipped vehicle with the seed machine's map file."""
    from vehicle.spec import load_vehicle_spec

    spec = load_vehicle_spec(EXAMPLES / "vehicle" / "c_suv_p4.yaml")
    return spec.model_copy(update={"rear_axle": spec.rear_axle.model_copy(update={"motor_map": str(seed_map_path)})})
