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
    return (EXAMPLES / "seed_48V.yaml").read_text()


@pytest.fixture(scope="session")
def seed_result(seed_spec, seed_spec_text):
    return run_design(seed_spec, seed_spec_text)
