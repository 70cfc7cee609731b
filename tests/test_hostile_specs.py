"""Hostile spec files (issue 13, part): YAML attacks, encodings, NaN and infinity, huge
numbers, wrong shapes of sections: one line, a SpecError, in well under a second each; and a
fuzz of random text that finds no other exception."""

from __future__ import annotations

import time
from pathlib import Path

import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from motor_design.spec import load_spec, parse_spec
from p4base.specio import SpecError, load_yaml_mapping
from vehicle.spec import load_vehicle_spec, parse_vehicle_spec

ROOT = Path(__file__).resolve().parents[1]
CAR = (ROOT / "examples/vehicle/c_suv_p4.yaml").read_text()
LAUGHS = "a: &a [1,2,3,4,5,6,7,8,9]\n" + "".join(
    f"{chr(98 + i)}: &{chr(98 + i)} [" + ",".join([f"*{chr(97 + i)}"] * 9) + "]\n" for i in range(8))  # fmt: skip

ATTACKS = {
    "billion laughs": (LAUGHS, "aliases are expanded"),
    "many aliases": ("a: &a 1\nb: [" + ",".join(["*a"] * 500) + "]\n", "aliases"),
    "deep nesting": ("x: " + "[" * 20000 + "]" * 20000, "nested"),
    "complex key": ("? [a, b]\n: 1\n", "plain name"),
    "huge integer": ("x: " + "9" * 5000 + "\n", "digits"),
    "too large": ("x: 1\ny: " + "a" * 2_000_000, "at most"),
    "not a mapping": ("- a\n- b\n", "mapping"),
    "broken yaml": ("a: [1, 2\n", "not valid YAML"),
    "duplicate key": ("a: 1\na: 2\n", "duplicate"),
}


@pytest.mark.parametrize("case", list(ATTACKS))
def test_yaml_attacks_are_one_line_errors(case):
    text, expect = ATTACKS[case]
    t0 = time.perf_counter()
    with pytest.raises(SpecError) as e:
        load_yaml_mapping(text, "spec.yaml")
    assert time.perf_counter() - t0 < 2.0
    msg = str(e.value)
    assert expect in msg and "\n" not in msg and len(msg) < 300


@pytest.mark.parametrize("key, bad", [
    ("road_load_f0_N: 250", "road_load_f0_N: .inf"), ("mass_kg: 1600", "mass_kg: .nan"),
    ("coolant_temperature_C: 50", "coolant_temperature_C: .nan"), ("ratio: 12", "ratio: .inf"),
    ("time_step_s: 0.1", "time_step_s: -.inf"), ("n_parallel: 5", "n_parallel: true"),
])  # fmt: skip
def test_vehicle_spec_rejects_non_finite_and_wrong_types(key, bad):
    assert key in CAR
    with pytest.raises(SpecError) as e:
        parse_vehicle_spec(CAR.replace(key, bad, 1), "car.yaml")
    field = bad.split(":")[0]
    assert field in str(e.value) and "\n" not in str(e.value)


def test_design_spec_rejects_infinity():
    text = (ROOT / "examples/seed_table_3_10.yaml").read_text()
    import re

    m = re.search(r"^(\s*)(psi_m\w*|R_s\w*):\s*[-0-9.eE+]+", text, re.M)
    assert m, "the machine example names psi_m or R_s"
    bad = text[: m.start()] + f"{m.group(1)}{m.group(2)}: .inf" + text[m.end():]
    with pytest.raises(SpecError) as e:
        parse_spec(bad, "machine.yaml")
    assert m.group(2) in str(e.value) and "finite" in str(e.value)


@pytest.mark.parametrize("content", [
    CAR.encode("utf-16"), b"\xff\xfe\x00\x00binary\x00\x01", b"\x89PNG\r\n\x1a\n" + bytes(range(256)),
])  # fmt: skip
def test_encodings_and_binary_files(tmp_path, content):
    for loader, name in ((load_vehicle_spec, "car.yaml"), (load_spec, "design.yaml")):
        p = tmp_path / name
        p.write_bytes(content)
        with pytest.raises(SpecError, match="not UTF-8 text"):
            loader(p)


def test_a_vehicle_from_file_with_a_string_chassis(tmp_path):
    (tmp_path / "car.yaml").write_text("name: x\nchassis: just a string\nrear_axle: 3\n")
    design = (ROOT / "examples/seed_48V.yaml").read_text()
    import re

    design = re.sub(r"from:\s*\S+", "from: car.yaml", design, count=1)
    p = tmp_path / "design.yaml"
    p.write_text(design)
    with pytest.raises(SpecError, match="chassis"):
        load_spec(p)


@settings(max_examples=300, deadline=None, derandomize=True)
@given(text=st.text(max_size=400))
def test_random_text_is_a_spec_error_or_a_spec(text):
    """Fuzz: random text through both spec parsers: a SpecError or a valid spec, nothing else."""
    for parse in (parse_vehicle_spec, parse_spec):
        try:
            parse(text, "fuzz.yaml")
        except SpecError as e:
            assert "\n" not in str(e)


@settings(max_examples=200, deadline=None, derandomize=True)
@given(data=st.data())
def test_mutated_car_specs(data):
    """Fuzz: one line of the shipped car spec replaced by a random value: a SpecError or a spec."""
    lines = CAR.splitlines()
    i = data.draw(st.integers(0, len(lines) - 1))
    value = data.draw(st.one_of(st.floats(allow_nan=True, allow_infinity=True), st.integers(-10**30, 10**30), st.booleans(),
                                st.text(max_size=20), st.just("[1, 2]"), st.just("{a: 1}"), st.just("null")))  # fmt: skip
    if ":" in lines[i] and not lines[i].lstrip().startswith("#"):
        key = lines[i].split(":")[0]
        lines[i] = f"{key}: {value!r}" if isinstance(value, str) else f"{key}: {value}"
    try:
        parse_vehicle_spec("\n".join(lines), "car.yaml")
    except SpecError as e:
        assert "\n" not in str(e)


DESIGN = (ROOT / "examples/seed_48V.yaml").read_text()
_VALUES = st.one_of(st.floats(allow_nan=True, allow_infinity=True), st.integers(-10**30, 10**30), st.booleans(),
                    st.text(max_size=20), st.just("[1, 2]"), st.just("{a: 1}"), st.just("null"), st.just("*x"),
                    st.just("&x 1"), st.just("!!binary AAAA"))  # fmt: skip


@settings(max_examples=1000, deadline=None, derandomize=True)
@given(data=st.data())
def test_mutated_design_specs(data):
    """Fuzz: one or two lines of the shipped design spec replaced by a random value (numbers of
    every size, NaN, infinity, booleans, text, lists, mappings, null, aliases, tags): a
    SpecError in one line or a valid spec, never another exception."""
    lines = DESIGN.splitlines()
    for _ in range(data.draw(st.integers(1, 2))):
        i = data.draw(st.integers(0, len(lines) - 1))
        value = data.draw(_VALUES)
        if ":" in lines[i] and not lines[i].lstrip().startswith("#"):
            key = lines[i].split(":")[0]
            lines[i] = f"{key}: {value!r}" if isinstance(value, str) and not value.startswith(("*", "&", "!", "[", "{")) else f"{key}: {value}"
    try:
        parse_spec("\n".join(lines), str(ROOT / "examples/seed_48V.yaml"))
    except SpecError as e:
        assert "\n" not in str(e) and len(str(e)) < 600


_TREES = st.recursive(
    st.one_of(st.none(), st.booleans(), st.floats(), st.integers(-10**40, 10**40), st.text(max_size=10)),
    lambda children: st.one_of(st.lists(children, max_size=4),
                               st.dictionaries(st.sampled_from(["name", "vehicle", "chassis", "motor", "machine", "duty", "from",
                                                                "rear_axle", "mass_kg", "battery", "ems", "x"]), children, max_size=4)),
    max_leaves=25,
)  # fmt: skip


@settings(max_examples=1000, deadline=None, derandomize=True)
@given(tree=_TREES)
def test_random_yaml_documents(tree):
    """Fuzz: random YAML documents of the spec's own keys, nested at random, through both spec
    parsers: a one-line SpecError (or a spec), never another exception."""
    import yaml

    text = yaml.safe_dump(tree)
    for parse in (lambda t: parse_vehicle_spec(t, "fuzz.yaml"), lambda t: parse_spec(t, str(ROOT / "examples/fuzz.yaml"))):
        try:
            parse(text)
        except SpecError as e:
            assert "\n" not in str(e) and len(str(e)) < 600


def test_the_stored_spec_does_not_depend_on_how_its_path_was_written(monkeypatch):
    """Issue 13: the spec text stored in the map file (and its sha256) named the folder as
    typed, so `examples/x.yaml`, `./examples/../examples/x.yaml` and the absolute path gave
    three hashes of one design."""
    monkeypatch.chdir(ROOT)
    texts = {load_spec(p)[1] for p in ("examples/seed_48V.yaml", "./examples/../examples/seed_48V.yaml",
                                         str(ROOT / "examples" / "seed_48V.yaml"))}  # fmt: skip
    assert len(texts) == 1
