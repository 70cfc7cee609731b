"""The spec and the command line: bad input of every class, the schema, round trips."""

import json
import subprocess
import sys

import jsonschema
import pytest
import yaml
from hypothesis import given, settings
from hypothesis import strategies as st

from motor_design.cli import main
from p4base.atomic import MANIFEST
from motor_design.spec import Spec, SpecError, load_spec, parse_spec, spec_to_dict

from .conftest import EXAMPLES, ROOT


def _mutate(text: str, section: str, key: str, value=None, delete=False, rename=None) -> str:
    data = yaml.safe_load(text)
    target = data[section] if section else data
    if delete:
        del target[key]
    elif rename:
        target[rename] = target.pop(key)
    else:
        target[key] = value
    return yaml.safe_dump(data, sort_keys=False)


BAD = [
    # (id, mutation, text expected in the one-line message)
    ("missing", dict(section="motor", key="air_gap_mm", delete=True), "motor.air_gap_mm: missing"),
    ("unknown", dict(section="motor", key="air_gap_mm", rename="air_gap"), "motor.air_gap: unknown key (did you mean air_gap_mm?); expected one of: topology, poles"),
    ("wrong type", dict(section="motor", key="poles", value="four"), "motor.poles = 'four'"),
    ("negative", dict(section="motor", key="air_gap_mm", value=-0.5), "motor.air_gap_mm = -0.5: Input should be greater than 0"),
    ("magnet fraction", dict(section="motor", key="magnet_fraction", value=1.0), "motor.magnet_fraction = 1.0: Input should be less than 1"),
    ("radius ratio", dict(section="motor", key="rotor_to_stator_radius_ratio", value=1.2), "motor.rotor_to_stator_radius_ratio = 1.2"),
    ("unbalanced", dict(section="motor", key="slots", value=8), "slots = 8, poles = 4: no balanced 3-phase winding"),
    ("not tooth coils", dict(section="motor", key="slots", value=36), "slots = 36, poles = 4: the sizing assumes tooth-coil"),
    ("too few slots", dict(section="motor", key="poles", value=16), "slots = 6, poles = 16: the sizing assumes tooth-coil"),
    ("cycle", dict(section="duty", key="cycle", value="wltp"), "duty.cycle = 'wltp': unknown cycle"),
    ("ratio", dict(section="duty", key="rear_ratio", value=9), "duty.rear_ratio = 9 must be one of rear_ratio_candidates"),
    ("limit", dict(section="cooling", key="magnet_limit_C", value=40), "magnet_limit_C = 40 must be above the coolant inlet"),
    ("modulation", dict(section="supply", key="modulation", value="pwm"), "supply.modulation = 'pwm'"),
    ("top-level", dict(section=None, key="colour", value="red"), "colour: unknown key; expected one of: name, description, vehicle"),
    ("continuous J", dict(section="motor", key="current_density_continuous_A_mm2", value=30), "current_density_continuous_A_mm2 = 30 must not exceed"),
    ("fem layers", dict(section="fem", key="gap_layers", value=0), "fem.gap_layers = 0: Input should be greater than or equal to 1"),
    ("fem mesh", dict(section="fem", key="mesh_size_mm", value=float("nan")), "fem.mesh_size_mm"),
    ("fem map points", dict(section="fem", key="map_points", value=4), "fem.map_points = 4"),
    ("fem mesh tiny", dict(section="fem", key="mesh_size_mm", value=1e-6), "fem.mesh_size_mm = 1e-06: Input should be greater than or equal to 0.1"),
]


def _run_cli(tmp_path, text):
    spec = tmp_path / "spec.yaml"
    spec.write_text(text)
    out = tmp_path / "out"
    proc = subprocess.run(
        [sys.executable, "-m", "motor_design.cli", str(spec), "-o", str(out), "-q"],
        capture_output=True, text=True, cwd=ROOT,
    )  # fmt: skip
    return proc, out


@pytest.mark.parametrize("case", BAD, ids=[b[0] for b in BAD])
def test_bad_input_one_line_exit_2_no_output(tmp_path, seed_spec_text, case):
    _, mutation, expected = case
    proc, out = _run_cli(tmp_path, _mutate(seed_spec_text, **mutation))
    assert proc.returncode == 2, proc.stderr
    lines = proc.stderr.strip().splitlines()
    assert len(lines) == 1, proc.stderr
    assert expected in lines[0]
    assert not out.exists()


def test_design_torque_beyond_its_range(tmp_path, seed_spec_text):
    proc, out = _run_cli(tmp_path, _mutate(seed_spec_text, "motor", "design_torque_Nm", 1e9))
    assert proc.returncode == 2
    assert "motor.design_torque_Nm = 1000000000.0: Input should be less than or equal to 2000" in proc.stderr
    assert len(proc.stderr.strip().splitlines()) == 1
    assert not out.exists()


def test_design_that_cannot_reach_its_torque(tmp_path, seed_spec_text):
    """2000 N m on the seed's 48 V bus: a rotor is found, but no magnet gives psi_m / L_d above
    the current limit; one line, nothing written."""
    proc, out = _run_cli(tmp_path, _mutate(seed_spec_text, "motor", "design_torque_Nm", 2000))
    assert proc.returncode == 2
    assert "optimise_magnet_length: psi_m / L_d stays below i_max" in proc.stderr
    assert len(proc.stderr.strip().splitlines()) == 1
    assert not out.exists()


@pytest.mark.parametrize(
    "text, expected",
    [
        ("name: a\nname: b\n", "name: duplicate key at line 2"),
        ("name: [unclosed\n", "not valid YAML"),
        ("- 1\n- 2\n", "must be a mapping"),
    ],
)
def test_bad_yaml(text, expected):
    with pytest.raises(SpecError, match=expected):
        parse_spec(text)


def test_exactly_one_length_rule(seed_spec_text):
    with pytest.raises(SpecError, match="give exactly one of stack_length_mm, length_to_diameter, shear_stress_kN_m2"):
        parse_spec(_mutate(seed_spec_text, "motor", "length_to_diameter", 2.0))


def test_missing_spec_file_exit_2(tmp_path, capsys):
    assert main([str(tmp_path / "nope.yaml"), "-q"]) == 2
    assert "cannot read the spec" in capsys.readouterr().err


def test_schema_validates_the_examples(capsys):
    assert main(["--schema"]) == 0
    schema = json.loads(capsys.readouterr().out)
    validator = jsonschema.Draft202012Validator(schema)
    for path in EXAMPLES.glob("*.yaml"):
        # as written (issue 14: `vehicle: {from: ...}` was rejected) and as resolved by the loader
        assert not list(validator.iter_errors(yaml.safe_load(path.read_text()))), path
        assert not list(validator.iter_errors(yaml.safe_load(load_spec(path)[1]))), path
    with pytest.raises(jsonschema.ValidationError):
        jsonschema.validate({"name": "x", "bogus": 1}, schema)
    # only standard keywords (pydantic's raw gt/le were ignored by every validator) ...
    text = json.dumps(schema)
    assert '"gt"' not in text and '"le"' not in text
    # ... so the schema rejects what the loader rejects where a bound on one value says so
    doc = yaml.safe_load((EXAMPLES / "seed_48V.yaml").read_text())
    for section, key, bad in (("motor", "stack_length_mm", 5000), ("motor", "shear_stress_kN_m2", -1), ("maps", "speed_max_rpm", 0)):
        broken = json.loads(json.dumps(doc))
        broken.setdefault(section, {})[key] = bad
        assert list(validator.iter_errors(broken)), (key, bad)


def test_si_inside_units_outside(seed_spec):
    assert seed_spec.motor.air_gap == pytest.approx(0.5e-3)
    assert seed_spec.duty.max_electric_speed == pytest.approx(40 / 3.6)
    assert seed_spec.motor.current_density_peak == pytest.approx(20e6)
    assert seed_spec.cooling.coolant_flow == pytest.approx(30e-3 / 60)
    assert spec_to_dict(seed_spec)["motor"]["air_gap_mm"] == pytest.approx(0.5)


@settings(max_examples=40, deadline=None)
@given(
    gap=st.floats(0.2, 2.0),
    alpha=st.floats(0.5, 0.95),
    kcp=st.floats(0.2, 0.7),
    speed=st.floats(10, 80),
    flow=st.floats(1, 100),
)
def test_spec_round_trip(seed_spec_text, gap, alpha, kcp, speed, flow):
    """spec -> YAML (keys with units) -> spec is the identity."""
    data = yaml.safe_load(seed_spec_text)
    data["motor"].update(air_gap_mm=gap, magnet_fraction=alpha, packing_factor=kcp)
    data["duty"]["max_electric_speed_kmh"] = speed
    data["cooling"]["coolant_flow_l_min"] = flow
    spec = Spec.model_validate(data)
    again = parse_spec(yaml.safe_dump(spec_to_dict(spec)))
    assert again == spec


@pytest.mark.parametrize("example", sorted(p.name for p in EXAMPLES.glob("*.yaml")))
def test_examples_run_end_to_end(tmp_path, example):
    proc = subprocess.run(
        [sys.executable, "-m", "motor_design.cli", str(EXAMPLES / example), "-o", str(tmp_path), "-q"],
        capture_output=True, text=True, cwd=ROOT,
    )  # fmt: skip
    assert proc.returncode == 0, proc.stderr
    names = {p.name for p in tmp_path.iterdir()} - {MANIFEST}
    assert not [n for n in names if n.startswith(".")]  # no temporary files left
    assert not [p for p in tmp_path.parent.iterdir() if p.name.startswith(f".{tmp_path.name}.")]  # nor beside it
    assert set(json.loads((tmp_path / MANIFEST).read_text())["files"]) == names  # the manifest names this run's files
    maps_files = {"maps.h5", "fig_3_22_circle_diagram.png", "fig_3_23_torque_speed.png", "fig_3_24_current_density.png",
                  "fig_3_25_phase_current.png", "fig_3_26_dc_current.png", "efficiency_map.png"}  # fmt: skip
    assert {"design.json", "report.md"} | maps_files <= names
    summary = json.loads((tmp_path / "design.json").read_text())
    assert summary["meta"]["spec_sha256"]
    report = (tmp_path / "report.md").read_text()
    assert "Field weakening and maps" in report
    if "machine" in yaml.safe_load((EXAMPLES / example).read_text()):
        assert summary["stages"] == ["machine", "maps"]
    else:
        assert summary["stages"] == ["requirements", "sizing", "winding", "geometry", "maps", "thermal"]
        assert {"machine.glb", "cross_section.png", "fig_3_2_demand_history.png", "fig_3_33_study_points.png",
                "fig_3_34_transient.png", "fig_3_35_K_tau.png"} <= names  # fmt: skip
        assert "Thermal (seed 3.6)" in report
        assert "Table 3.4" in report
        # the report states the mass this design has (design.json's, itself the sum of the
        # parts), as the report's own roundings (2 decimals in the table, 1 in the text), and
        # cites the seed's 26 kg (Table 3.14) as the reference, not as this machine's mass
        mass = summary["mass"]["mass"]
        assert mass == pytest.approx(sum(p["mass"] for p in summary["mass"]["parts"]), rel=1e-12)
        assert f"{mass:.2f}" in report and f"{mass:.1f} kg" in report
        for part in summary["mass"]["parts"]:
            assert f"{part['mass']:.2f}" in report, part["name"]
        assert "26 kg" in report and "Table 3.14" in report


def test_readme_commands_and_ci_agree():
    """CI runs the README's test command; the README's first command runs a shipped spec."""
    readme = (ROOT / "README.md").read_text().splitlines()
    block = readme[readme.index("```sh") + 1 : readme.index("```sh") + 3]
    assert "design-motor examples/" in block[0]
    assert (ROOT / block[0].split("design-motor ")[1].split()[0]).exists()
    assert "pytest" in block[1]
    assert "README.md" in (ROOT / ".ci" / "run").read_text()
