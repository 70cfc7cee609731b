"""Paths that line up (issue 14, item 2): the design's default output folder is where the
shipped car looks for its map file; a car runs with another machine's map; a relative path
that cannot be read says what it is relative to."""

import subprocess
import sys
from pathlib import Path

import yaml

from motor_design.cli import default_output
from motor_design.spec import SpecError, load_spec
from vehicle.spec import load_vehicle_spec

from .conftest import EXAMPLES, ROOT


def test_design_default_output_is_where_the_car_reads_its_map():
    out = (ROOT / default_output("examples/seed_48V.yaml")).resolve()
    car = load_vehicle_spec(EXAMPLES / "vehicle" / "c_suv_p4.yaml")
    assert Path(car.rear_axle.motor_map).resolve() == out / "maps.h5"


def test_a_car_runs_with_another_map_file(tmp_path, seed_map_path):
    doc = yaml.safe_load((EXAMPLES / "vehicle" / "c_suv_p4.yaml").read_text())
    doc["rear_axle"]["motor_map"] = "no_such_map.h5"
    spec = tmp_path / "car.yaml"
    spec.write_text(yaml.safe_dump(doc))
    cmd = [sys.executable, "-m", "vehicle.cli", "run", str(spec), "--cycle", "nedc", "-o", str(tmp_path / "out"), "--no-plots"]
    bad = subprocess.run(cmd, capture_output=True, text=True)
    assert bad.returncode == 2 and "relative to the vehicle spec's folder" in bad.stderr
    good = subprocess.run([*cmd, "--motor-map", str(seed_map_path)], capture_output=True, text=True)
    assert good.returncode == 0, good.stderr
    assert (tmp_path / "out" / "report.md").exists()


def test_vehicle_from_error_names_the_folder(tmp_path):
    text = (EXAMPLES / "seed_48V.yaml").read_text()
    copy = tmp_path / "copied.yaml"
    copy.write_text(text)  # vehicle: {from: vehicle/c_suv_p4.yaml} no longer resolves
    try:
        load_spec(copy)
    except SpecError as e:
        msg = str(e)
    else:
        raise AssertionError("the copied spec loaded")
    assert "relative to the spec's folder" in msg and str(tmp_path) in msg


def test_help_lists_the_cycles_and_the_defaults():
    """Issue 14, item 6: the run command's help describes itself, lists every cycle name and
    states its defaults; the CLIs share one error prefix (<program>: error:)."""
    from p4base.cycles import available_cycles

    out = subprocess.run([sys.executable, "-m", "vehicle.cli", "run", "--help"], capture_output=True, text=True).stdout
    flat = " ".join(out.split())
    assert all(name in flat for name in available_cycles())
    assert "(default: out/run)" in flat and "(default: 1)" in flat and "energy-management strategy" in flat
    err = subprocess.run([sys.executable, "-m", "vehicle.cli", "run", "no_such_spec.yaml"], capture_output=True, text=True)
    assert err.returncode == 2 and err.stderr.startswith("p4-vehicle: error: ")


def test_every_csv_column_of_a_car_run_names_its_unit(tmp_path, vehicle_spec):
    """Issue 14, item 5: energy.csv was in J under a report that says kJ, and trace_*.csv
    headers had no units. Every column now ends with one (cycle and car are labels)."""
    import csv

    from vehicle.report import run_and_report

    run_and_report(vehicle_spec, ["nedc"], tmp_path, plots=False)
    units = ("_J", "_kg", "_Ah", "_m2_s", "_m_s", "_s", "_m", "_rad_s", "_Nm", "_kg_s", "_N", "_1", "_A", "_V", "_K", "_degC")
    for name in ("energy.csv", "trace_nedc.csv"):
        header = next(csv.reader((tmp_path / name).open()))
        cols = [c for c in header if c not in ("cycle", "car", "follows_cycle")]  # labels and a 0/1 flag
        assert cols and all(c.endswith(units) for c in cols), [c for c in cols if not c.endswith(units)]
    energy = next(csv.reader((tmp_path / "energy.csv").open()))
    assert "road_load_J" in energy and "fuel_mass_kg" in energy and "distance_m" in energy


def test_export_without_output_goes_beside_the_map_file(tmp_path, seed_map_path):
    """Issue 14, item 6: `motor-maps export` needs no -o; the export lands beside its input."""
    import shutil

    from maps.cli import main

    src = tmp_path / "machine.h5"
    shutil.copy(seed_map_path, src)
    for fmt, name in (("mat", "machine.mat"), ("json", "machine.json"), ("fastsim", "machine_fastsim.yaml"), ("csv", "machine_csv")):
        assert main(["export", str(src), "--format", fmt]) == 0
        assert (tmp_path / name).exists(), name
