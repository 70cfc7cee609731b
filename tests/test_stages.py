"""Stages with frozen results; a report that formats them and computes nothing (issue 11).

- every stage result, the design result and the report data are frozen;
- the thermal stage reads the maps stage's maps and writes nothing into them: the maps of
  the file are a new object combined by the orchestrator;
- report.py imports no solver (field weakening, thermal, requirements, geometry, cycles);
- the report's values come from the result, the seed's from seed_reference: a spec with
  another coolant flow and jacket reads that flow and jacket in the thermal explanation.
"""

from __future__ import annotations

import ast
import dataclasses
import re
from pathlib import Path

import numpy as np
import pytest
import yaml

from motor_design import seed_reference as seed
from motor_design.pipeline import DesignResult, maps_for_file, run_design, thermal_stage
from motor_design.report import markdown_report
from motor_design.spec import parse_spec

ROOT = Path(__file__).resolve().parents[1]
STAGE_NAMES = ("requirements", "sizing", "winding", "geometry", "machine", "maps", "thermal")


def _explanation(report: str) -> str:
    (para,) = [p for p in report.split("\n\n") if p.startswith("The seed's Motor-CAD model gives")]
    return para


def test_every_stage_result_is_frozen(seed_result):
    assert tuple(seed_result.stage_results) == STAGE_NAMES
    objects = [seed_result, seed_result.report, seed_result.report.maps, seed_result.report.maps.circle,
               seed_result.report.thermal, seed_result.thermal, seed_result.thermal_reference,
               seed_result.thermal_reference.stressed, seed_result.thermal_reference.stressed.response,
               *seed_result.stage_results.values()]  # fmt: skip
    for obj in objects:
        assert dataclasses.is_dataclass(obj) and obj.__dataclass_params__.frozen, type(obj).__name__
        name = dataclasses.fields(obj)[0].name
        with pytest.raises(dataclasses.FrozenInstanceError):
            setattr(obj, name, None)
    with pytest.raises(TypeError):
        seed_result.stage_results["maps"] = None  # a read-only mapping
    with pytest.raises(dataclasses.FrozenInstanceError):
        seed_result.maps = None


def test_design_result_keeps_its_fields():
    names = {f.name for f in dataclasses.fields(DesignResult)}
    assert names >= {"spec", "spec_text", "requirements", "demand", "sizing_inputs", "geometry_sized", "geometry",
                     "layout", "turns_rule", "turns_exact", "parameters", "mesh", "machine", "maps", "thermal", "demag",
                     "thermal_reference", "stages_run", "warnings"}  # fmt: skip


def test_thermal_stage_leaves_the_maps_stage_output_alone(seed_result, seed_spec):
    st = seed_result.stage_results
    maps_out = st["maps"].maps
    grid_before = {k: v.copy() for k, v in maps_out.grid.items()}
    envelope_before = {k: v.copy() for k, v in maps_out.envelope.items()}
    machine_before = dict(maps_out.machine)
    th = thermal_stage(seed_spec, st["winding"], st["geometry"], st["machine"], st["maps"])
    assert st["maps"].maps is maps_out  # the same object before and after
    assert maps_out.thermal is None and "p_magnet" in maps_out.grid  # schema 1.1: the maps stage's own loss
    assert list(maps_out.grid) == list(grid_before) and dict(maps_out.machine) == machine_before
    for k, v in grid_before.items():
        np.testing.assert_array_equal(maps_out.grid[k], v, err_msg=k)
    for k, v in envelope_before.items():
        np.testing.assert_array_equal(maps_out.envelope[k], v, err_msg=k)
    # the file's maps: a new object, the maps stage's data plus the thermal stage's
    for mp in (seed_result.maps, maps_for_file(st["maps"], th)):
        assert mp is not maps_out
        assert mp.thermal is not None and "p_magnet" in mp.grid
        assert all(mp.grid[k] is maps_out.grid[k] for k in maps_out.grid)
    np.testing.assert_array_equal(seed_result.maps.grid["p_magnet"], th.p_magnet)
    np.testing.assert_array_equal(seed_result.maps.thermal.winding_K, th.thermal.maps.winding_K)


def test_stop_after_maps_gives_the_maps_stage_maps(seed_spec, seed_spec_text):
    res = run_design(seed_spec, seed_spec_text, stop_after="maps")
    assert res.stages_run == ("requirements", "sizing", "winding", "geometry", "maps")
    assert res.maps is res.stage_results["maps"].maps and res.maps.thermal is None
    assert res.thermal is None and res.thermal_reference is None and res.report.thermal is None


def _project_imports(path: Path, root: Path = ROOT) -> set[str]:
    """Every module ``path`` imports, relative imports resolved (lazy ones included)."""
    tree = ast.parse(path.read_text())
    package = ".".join(path.relative_to(root).with_suffix("").parts[:-1])
    out = set()
    for node in ast.walk(tree):
        if isinstance(node, ast.Import):
            out |= {a.name for a in node.names}
        elif isinstance(node, ast.ImportFrom):
            base = package.rsplit(".", node.level - 1)[0] if node.level else ""
            module = ".".join(p for p in (base, node.module or "") if p)
            if node.level and node.module is None:
                out |= {f"{module}.{a.name}" for a in node.names}
            else:
                out.add(module)
    return out


def test_report_imports_no_solver():
    imports = _project_imports(ROOT / "motor_design" / "report.py")
    forbidden = ("motor_design.field_weakening", "thermal", "motor_design.requirements", "motor_design.geometry",
                 "motor_design.sizing", "motor_design.parameters", "motor_design.operating_maps", "motor_design.pipeline",
                 "motor_design.analysis", "p4base.cycles", "casadi", "scipy")  # fmt: skip
    bad = sorted(m for m in imports if any(m == f or m.startswith(f + ".") for f in forbidden))
    assert not bad, f"report.py imports {bad}"
    assert "motor_design.seed_reference" in imports


def test_the_import_checker_resolves_relative_imports(tmp_path):
    d = tmp_path / "motor_design"
    d.mkdir()
    (d / "report.py").write_text("from . import seed_reference as s\nfrom .field_weakening import envelope\n"
                                 "def f():\n    from thermal.stage import point_transient\n")  # fmt: skip
    found = _project_imports(d / "report.py", tmp_path)
    assert found == {"motor_design.seed_reference", "motor_design.field_weakening", "thermal.stage"}


# seed numbers that once stood as literals in the report's strings
SEED_LITERALS = ("779", "251", "355", "26", "160", "72", "74", "82", "164", "148", "144", "4244", "13930", "14000",
                 "3000", "10.69", "0.84", "0.77", "0.87", "0.316", "0.300", "7.3", "1.6", "2.5", "110")  # fmt: skip


# and as numbers in the code
SEED_NUMBERS = {779, 251, 26, 160, 72, 74, 82, 4244, 13930, 14000, 3000, 48, 10.69, 0.87, 0.316}


def _constants(path: Path, kind):
    for node in ast.walk(ast.parse(path.read_text())):
        if isinstance(node, ast.Constant) and isinstance(node.value, kind) and not isinstance(node.value, bool):
            yield node.lineno, node.value


@pytest.mark.parametrize("module", ["report.py", "pipeline.py", "analysis.py"])
def test_no_seed_number_as_a_literal(module):
    path = ROOT / "motor_design" / module
    pattern = re.compile(r"(?<![\w.])(" + "|".join(re.escape(s) for s in SEED_LITERALS) + r")(?![\w.]*\d)")
    hits = [f"{module}:{line}: {text!r}" for line, text in _constants(path, str) if pattern.search(text)]
    hits += [f"{module}:{line}: {value!r}" for line, value in _constants(path, (int, float)) if value in SEED_NUMBERS]
    assert not hits, "seed numbers as literals (cite motor_design.seed_reference):\n" + "\n".join(hits)


def test_seed_explanation_reads_the_spec_and_the_seed_reference(seed_result):
    text = _explanation(markdown_report(seed_result, {}, []))
    c, t14 = seed_result.spec.cooling, seed.TABLE_3_14
    assert f"{c.coolant_flow * 60e3:g} l/min in one {c.jacket_channel_width * 1e3:g} x {c.jacket_channel_height * 1e3:g} mm channel" in text
    assert f"{t14['winding_steady_C']:g} degC (winding) and {t14['magnet_steady_C']:g} degC (magnet)" in text
    assert f"the Hanselman {2e3 * seed_result.geometry.R_ro:.0f} mm, not the seed's FEM-corrected {t14['D_ro'] * 1e3:.0f} mm" in text
    pt = seed_result.thermal_reference.seed_point
    assert f"{pt.response.steady_winding_no_magnet_loss:.0f} and {pt.response.steady_magnet_no_magnet_loss:.0f} degC" in text


def test_another_coolant_flow_reads_in_the_thermal_explanation(seed_spec_text):
    data = yaml.safe_load(seed_spec_text)
    data["cooling"].update(coolant_flow_l_min=12, jacket_channel_width_mm=8, jacket_channel_height_mm=5, liner_thickness_mm=0.4)
    data["maps"].update(n_speed=61, n_torque=61)
    text = yaml.safe_dump(data, sort_keys=False)
    res = run_design(parse_spec(text), text)
    report = markdown_report(res, {}, [])
    explanation = _explanation(report)
    assert "12 l/min in one 8 x 5 mm channel" in explanation and "0.4 mm liner" in explanation
    assert "30 l/min" not in report and "10 x 6 mm" not in report
    d = res.thermal.network.details
    assert f"a water jacket of {d['h_water'] / 1e3:.0f} kW/(m^2 K)" in explanation
    assert f"{d['Re_water']:.0f} Reynolds" in explanation
    assert f"at {12:g} l/min (water-side h = {d['h_water']:.0f} W/(m^2 K)" in report
