"""Exports (mat, csv, json, FASTSim) and the CSV import of third-party maps."""

import json
from importlib import resources
from pathlib import Path

import jsonschema
import numpy as np
import pytest
import scipy.io

from maps.cli import main as motor_maps
from maps.export import column_name, export_csv, export_fastsim, export_json, export_mat, fastsim_efficiency_curve
from maps.importers import ImportError_, import_csv_maps
from maps.io import read_map_file, write_map_file
from maps.schema import ENVELOPE_FIELDS, GRID_FIELDS


@pytest.fixture(scope="module")
def source(tmp_path_factory, seed_result, seed_spec_text):
    return read_map_file(write_map_file(tmp_path_factory.mktemp("src") / "maps.h5", seed_result.maps, seed_spec_text, "test"))


def _same(a, b):
    np.testing.assert_array_equal(np.asarray(a, float), np.asarray(b, float))  # NaN == NaN here


def test_mat_reproduces_the_map_exactly(source, tmp_path):
    p = export_mat(source, tmp_path / "maps.mat")
    m = scipy.io.loadmat(p, squeeze_me=True)
    _same(m["speed_rad_s"], source.speed)
    _same(m["torque_Nm"], source.torque)
    for name, (u, _) in GRID_FIELDS.items():
        _same(m[column_name(name, u)], source.grid[name])
        assert m[column_name(name, u)].shape == (len(source.speed), len(source.torque))
    for name, (u, _) in ENVELOPE_FIELDS.items():
        _same(m["envelope_" + column_name(name, u)], source.envelope[name])
        # both axes of every envelope table are in the file (issue 14, item 5)
        assert m["envelope_" + column_name(name, u)].shape == (len(m["envelope_current_density_A_mm2"]), len(m["envelope_speed_rad_s"]))
    _same(m["envelope_current_density_A_mm2"], source.current_density)
    assert str(m["units"]["envelope_current_density_A_mm2"]) == "A/mm^2"
    _same(m["thermal_winding_K_K_W"], source.thermal.winding_K)
    assert str(m["units"]["i_dc_A"]) == "A"
    assert "breakpoints 1 = speed_rad_s" in str(m["description"])


def test_csv_round_trip(source, tmp_path):
    """Export, import the exported CSV, export again: the same tables, every column."""
    export_csv(source, tmp_path / "a")
    maps = import_csv_maps(tmp_path / "a" / "grid_long.csv", tmp_path / "a" / "envelope.csv", dc_voltage=48.0)
    again = read_map_file(write_map_file(tmp_path / "imported.h5", maps))
    export_csv(again, tmp_path / "b")
    for f in ("grid_long.csv", "envelope.csv", "wide/i_dc_A.csv", "wide/efficiency.csv"):
        a = [l for l in (tmp_path / "a" / f).read_text().splitlines() if not l.startswith("#")]
        b = [l for l in (tmp_path / "b" / f).read_text().splitlines() if not l.startswith("#")]
        assert a == b, f
    for name in GRID_FIELDS:
        _same(again.grid[name], source.grid[name])


def test_json_validates_against_the_published_schema(source, tmp_path):
    schema = json.loads(resources.files("maps").joinpath("schemas/pmsm-maps.schema.json").read_text())
    jsonschema.Draft202012Validator.check_schema(schema)
    doc = json.loads(export_json(source, tmp_path / "maps.json").read_text())
    jsonschema.validate(doc, schema)
    _same(np.array(doc["grid"]["i_dc"]["values"], dtype=float), source.grid["i_dc"])
    doc["grid"]["i_dc"]["values"][0][0] = "not a number"
    with pytest.raises(jsonschema.ValidationError):
        jsonschema.validate(doc, schema)


def test_fastsim_curve_rule(source):
    frac, eff, p_max = fastsim_efficiency_curve(source)
    kp = source.current_density.tolist().index(20.0)
    assert p_max == pytest.approx(np.nanmax(source.envelope["power_max"][kp]))
    assert np.all((eff > 0) & (eff <= 1))
    # the median at 40 % of the peak power, recomputed by hand from the map
    w = source.speed[source.speed > 0]
    t = 0.4 * p_max / w
    ok = t <= source.torque_max(w)
    assert eff[list(frac).index(0.4)] == pytest.approx(np.nanmedian(source.efficiency(w[ok], t[ok])), rel=1e-12)


@pytest.mark.fastsim
def test_fastsim_loads_and_runs_a_cycle(source, tmp_path):
    """FASTSim's own loader takes the export; a FASTSim BEV with it drives UDDS."""
    import fastsim as fs  # in the test extras: CI installs it
    text = export_fastsim(source, tmp_path / "em.yaml").read_text()
    assert "reduced by this rule" in text
    em = fs.ElectricMachine.from_yaml(text)
    d = fs.Vehicle.from_resource("2022 Tesla Model 3 RWD thrml.yaml").to_dict()
    emd = em.to_dict()
    emd["mass_kilograms"] = None  # the donor vehicle fixes its total mass
    d["pt_type"]["BEV"]["em"] = emd
    params = fs.SimParams.default().to_dict()
    params["trace_miss_opts"] = "Allow"  # a 30 kW motor in a 1.75 t car cannot follow every UDDS peak
    sd = fs.SimDrive(fs.Vehicle.from_dict(d), fs.Cycle.from_resource("udds.csv"), fs.SimParams.from_dict(params))
    sd.run()
    df = sd.to_dataframe()
    p_out = df["veh.pt_type.BEV.em.history.pwr_out_req_watts"].to_numpy()
    assert p_out.max() <= em.to_dict()["pwr_out_max_watts"] * (1 + 1e-6)
    eff = df["veh.pt_type.BEV.em.history.eff"].to_numpy()
    # FASTSim runs on the exported curve: never above it, and it reaches its upper part (the
    # seed machine's curve is low at high power: the magnet loss at high speed, schema 1.1)
    curve = np.array(em.to_dict()["eff_interp_achieved"]["data"]["values"]["data"])
    assert np.nanmax(eff) <= curve.max() * (1 + 1e-9) and np.nanmax(eff) > 0.9 * curve.max()


def _write(p: Path, text: str) -> Path:
    p.write_text(text)
    return p


CATALOGUE = "speed_rpm,torque_Nm,efficiency_percent\n" + "\n".join(
    f"{s},{t},{e}" for s in (1000, 2000, 3000) for t, e in ((-40, 88), (-20, 85), (20, 86), (40, 90))
)
ENVELOPE = "speed_rpm,torque_max_Nm,torque_min_Nm\n1000,60,-60\n2000,50,-50\n3000,40,-40\n"


def test_catalogue_import_reports_what_is_missing(tmp_path):
    maps = import_csv_maps(_write(tmp_path / "m.csv", CATALOGUE), _write(tmp_path / "e.csv", ENVELOPE), dc_voltage=48)
    assert maps.grid["efficiency"][0, 3] == pytest.approx(0.90)
    w = 1000 * np.pi / 30
    assert maps.grid["p_loss"][0, 3] == pytest.approx(40 * w * (1 / 0.9 - 1))  # motoring: P (1/eta - 1)
    assert maps.grid["p_loss"][0, 0] == pytest.approx(40 * w * (1 - 0.88))  # generating: |P| (1 - eta)
    assert maps.grid["i_dc"][0, 3] == pytest.approx((40 * w + maps.grid["p_loss"][0, 3]) / 48)
    missing = maps.machine["missing_fields"].split(",")
    for name in ("i_d", "i_q", "v_d", "v_q", "p_copper", "p_iron", "current_density"):
        assert name in missing and not np.isfinite(maps.grid[name]).any()  # reported, not invented
    assert "mode" in missing and np.all(maps.grid["mode"] == 0)
    r = read_map_file(write_map_file(tmp_path / "cat.h5", maps))
    assert r.torque_max(2000 * np.pi / 30) == pytest.approx(50)
    assert r.i_dc(2000 * np.pi / 30, 30.0) > 0
    # schema 1.1: a catalogue knows its total loss only; the file names no components of it,
    # and what a thermal model would multiply is that total
    import h5py

    with h5py.File(r.path) as f:
        assert "components" not in f["grid/p_loss"].attrs
    assert r.loss_components == ()
    np.testing.assert_array_equal(r.thermal_loss_grid(), np.where(r.feasible, r.grid["p_loss"], np.nan))


@pytest.mark.parametrize(
    "map_text, env_text, message",
    [
        ("speed_rpm,efficiency\n1000,0.9\n", ENVELOPE, "missing column torque_Nm"),
        ("speed_kmh,torque_Nm,efficiency\n1,1,0.9\n", ENVELOPE, "column speed_kmh: unknown unit; allowed speed_rpm or speed_rad_s"),
        ("speed_rpm,torque_Nm,loss_kW\n1000,10,1\n1000,20,1\n", ENVELOPE, "column loss_kW: unknown unit; allowed loss_W"),
        ("speed_rpm,torque_Nm\n1000,10\n1000,20\n", ENVELOPE, "give efficiency, efficiency_percent or loss_W"),
        ("speed_rpm,torque_Nm,efficiency\n1000,10,0.9\n1000,20,abc\n", ENVELOPE, "row 3, column efficiency: not a number"),
        ("speed_rpm,torque_Nm,efficiency\n1000,20,0.9\n1000,10,0.9\n2000,10,0.9\n2000,20,0.9\n", ENVELOPE, "row 2: rows must run speed by speed"),
        ("speed_rpm,torque_Nm,efficiency\n1000,10,0.9\n1000,20,0.9\n2000,10,0.9\n", ENVELOPE, "do not form a grid"),
        ("speed_rpm,torque_Nm,efficiency\n1000,10,90\n1000,20,0.9\n", ENVELOPE, "row 2, column efficiency: 90 > 1"),
        # issue 14, item 9: a percent column above 100 was told to "use efficiency_percent", the column it used
        ("speed_rpm,torque_Nm,efficiency_percent\n1000,10,105\n1000,20,90\n", ENVELOPE,
         "row 2, column efficiency_percent: 105 > 100; an efficiency cannot exceed 100 %"),
        ("speed_rpm,torque_Nm,efficiency\n1000,10,0.9\n1000,20,0.9\n", "speed_rpm,torque_max_Nm,torque_min_Nm\n1000,60,-60\n900,50,-50\n", "row 3, column speed: the axis must increase"),
        ("speed_rpm,torque_Nm,efficiency\n1000,10,0.9\n1000,20,0.9\n", "speed_rpm,torque_max_Nm\n1000,60\n2000,50\n", "missing column torque_min_Nm"),
    ],
)
def test_bad_files_name_the_column_and_row(tmp_path, map_text, env_text, message):
    with pytest.raises(ImportError_, match=message.replace("(", r"\(")):
        import_csv_maps(_write(tmp_path / "m.csv", map_text), _write(tmp_path / "e.csv", env_text))


def test_cli_exit_codes(tmp_path, source, capsys):
    assert motor_maps(["export", str(source.path), "--format", "json", "-o", str(tmp_path / "x.json")]) == 0
    assert motor_maps(["export", str(tmp_path / "missing.h5"), "--format", "mat", "-o", str(tmp_path / "x.mat")]) == 2
    assert "no such file" in capsys.readouterr().err
    m = _write(tmp_path / "m.csv", "speed_rpm,efficiency\n1000,0.9\n")
    assert motor_maps(["import", str(m), str(_write(tmp_path / "e.csv", ENVELOPE)), "-o", str(tmp_path / "o.h5")]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "missing column torque_Nm" in err[0]
    assert not (tmp_path / "o.h5").exists()
