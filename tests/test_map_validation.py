"""The map-file validator (issue 13, part): broken files are refused in one line by the
reader, `motor-maps check` and the car; a fuzz of flipped bytes never gets a traceback out."""

from __future__ import annotations

import shutil
import subprocess
import sys

import h5py
import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from maps.io import MapFileError, read_map_file
from maps.validate import check_map_file


def _feasible_point(f):
    i, k = np.argwhere(f["grid/feasible"][()] & (f["grid/torque"][()][None, :] > 5))[len(f["grid/speed"]) // 2]
    return int(i), int(k)


def _delete(f, name):
    del f[name]


def _set(f, name, fn):
    data = fn(f[name][()])
    attrs = dict(f[name].attrs)
    del f[name]
    f.create_dataset(name, data=data)
    for a, v in attrs.items():
        if a not in ("DIMENSION_LIST", "REFERENCE_LIST", "CLASS", "NAME"):
            f[name].attrs[a] = v


def _at_feasible(f, name, value):
    i, k = _feasible_point(f)
    d = f[name][()]
    d[i, k] = value
    f[name][...] = d


MUTATIONS = {
    "deleted i_dc": (lambda f: _delete(f, "grid/i_dc"), "/grid/i_dc: missing"),
    "torque in rad/s": (lambda f: f["grid/torque"].attrs.__setitem__("units", "rad/s"), "units 'rad/s', expected 'N m'"),
    "units deleted": (lambda f: f["grid/p_loss"].attrs.__delitem__("units"), "/grid/p_loss: units ''"),
    "NaN envelope": (lambda f: f["envelope/torque_max"].__setitem__(Ellipsis, np.nan), "empty envelope"),
    "negated envelope": (lambda f: f["envelope/torque_max"].__setitem__(Ellipsis, -np.abs(f["envelope/torque_max"][()])), "empty envelope"),
    "swapped limits": (lambda f: f["envelope/torque_max"].__setitem__(Ellipsis, f["envelope/torque_min"][()] - 1.0), "torque_max below torque_min"),
    "reversed speed": (lambda f: f["grid/speed"].__setitem__(Ellipsis, f["grid/speed"][()][::-1]), "strictly increasing"),
    "V_dc zero": (lambda f: f["machine"].attrs.__setitem__("V_dc", 0.0), "V_dc = 0.0"),
    "efficiency 1.7": (lambda f: _at_feasible(f, "grid/efficiency", 1.7), "outside (0, 1]"),
    "inf loss": (lambda f: _at_feasible(f, "grid/p_loss", np.inf), "non-finite values at feasible points"),
    "NaN i_d": (lambda f: _at_feasible(f, "grid/i_d", np.nan), "/grid/i_d: 1 non-finite"),
    "negative loss": (lambda f: _at_feasible(f, "grid/p_copper", -5.0), "negative loss"),
    "wrong shape": (lambda f: _set(f, "grid/v_d", lambda d: d[:-1]), "does not match its axes"),
    "no created": (lambda f: f.attrs.__delitem__("created"), "'created': missing"),
    "schema 2": (lambda f: f.attrs.__setitem__("schema_version", "2.0"), "version '2.0'"),
    "negative K": (lambda f: _at_feasible(f, "thermal/winding/K", -1.0), "/thermal/winding/K"),
    "no feasible point": (lambda f: f["grid/feasible"].__setitem__(Ellipsis, False), "no feasible point"),
    # schema 1.1: p_loss is the sum of the datasets it names; the magnet loss is a loss
    "p_loss not its sum": (lambda f: _set(f, "grid/p_loss", lambda d: d * 1.01), "not the sum of its components"),
    "component missing": (lambda f: _delete(f, "grid/p_magnet"), "components p_magnet missing"),
    "negative magnet loss": (lambda f: _at_feasible(f, "grid/p_magnet", -5.0), "/grid/p_magnet: negative loss"),
    "em limit of wrong shape": (lambda f: _set(f, "envelope/torque_em_max", lambda d: d[:, :-1]), "/envelope/torque_em_max: shape"),
}


@pytest.fixture(scope="module")
def good(seed_map_path):
    assert check_map_file(seed_map_path) == []  # the designed machine's file is valid
    return seed_map_path


@pytest.mark.parametrize("case", list(MUTATIONS))
def test_a_broken_file_is_refused_in_one_line(good, tmp_path, case):
    mutate, expect = MUTATIONS[case]
    bad = tmp_path / "bad.h5"
    shutil.copy(good, bad)
    with h5py.File(bad, "r+") as f:
        mutate(f)
    found = check_map_file(bad)
    assert any(expect in line for line in found), found
    with pytest.raises(MapFileError) as e:
        read_map_file(bad)
    msg = str(e.value)
    assert "\n" not in msg and len(msg) < 400 and str(bad) in msg


def test_check_command(good, tmp_path):
    ok = subprocess.run([sys.executable, "-m", "maps.cli", "check", str(good)], capture_output=True, text=True)
    assert ok.returncode == 0 and ok.stdout.strip().endswith(": ok")
    bad = tmp_path / "bad.h5"
    shutil.copy(good, bad)
    with h5py.File(bad, "r+") as f:
        f["machine"].attrs["V_dc"] = -48.0
        del f["grid/i_dc"]
    r = subprocess.run([sys.executable, "-m", "maps.cli", "check", str(good), str(bad)], capture_output=True, text=True)
    assert r.returncode == 2 and len(r.stderr.strip().splitlines()) == 2 and "V_dc" in r.stderr


def test_the_car_refuses_a_broken_map_in_one_line(good, tmp_path):
    bad = tmp_path / "bad.h5"
    shutil.copy(good, bad)
    with h5py.File(bad, "r+") as f:
        f["envelope/torque_max"][...] = np.nan
    r = subprocess.run([sys.executable, "-m", "vehicle.cli", "cornering", "examples/vehicle/c_suv_p4.yaml", "--motor-map", str(bad),
                        "-o", str(tmp_path / "out"), "--no-plots"], capture_output=True, text=True)  # fmt: skip
    assert r.returncode == 2 and r.stderr.count("\n") == 1 and "empty envelope" in r.stderr
    assert not (tmp_path / "out").exists()


@settings(max_examples=150, deadline=None, derandomize=True, suppress_health_check=[HealthCheck.function_scoped_fixture])
@given(offsets=st.lists(st.integers(0, 10**9), min_size=1, max_size=2000), value=st.integers(0, 255))
def test_flipped_bytes_never_give_a_traceback(good, tmp_path_factory, offsets, value):
    """Fuzz: up to 2000 bytes overwritten anywhere in the file: the reader gives a MapFileError
    (one line) or a file that passes the validator; nothing else escapes."""
    data = bytearray(good.read_bytes())
    for o in offsets:
        data[o % len(data)] = value
    bad = tmp_path_factory.mktemp("fuzz") / "bad.h5"
    bad.write_bytes(bytes(data))
    try:
        read_map_file(bad)
    except MapFileError as e:
        assert "\n" not in str(e)


def _paths(f) -> list[str]:
    out = []
    f.visititems(lambda name, obj: out.append(name) if isinstance(obj, h5py.Dataset) else None)
    return sorted(out)


_ARRAYS = st.one_of(
    st.just("delete"),
    st.sampled_from([np.nan, np.inf, -np.inf, 0.0, -1.0, 1e300]),
    st.tuples(st.integers(0, 3), st.sampled_from(["f8", "i4", "u1", "S4", "b1"])),  # (ndim, dtype): a wrong table
)


@settings(max_examples=400, deadline=None, derandomize=True, suppress_health_check=[HealthCheck.function_scoped_fixture])
@given(data=st.data())
def test_random_structural_damage_never_gives_a_traceback(good, tmp_path_factory, data):
    """Fuzz: one to three datasets or attributes of the file deleted, filled with NaN, inf, 0,
    -1 or 1e300, or replaced by an array of another shape or type (strings, booleans,
    integers); the root and /machine attributes likewise. The reader gives a MapFileError (one
    line) or a file the validator passes; nothing else escapes."""
    bad = tmp_path_factory.mktemp("struct") / "bad.h5"
    shutil.copy(good, bad)
    with h5py.File(bad, "r+") as f:
        names = _paths(f)
        attrs = [("", k) for k in f.attrs] + [("machine", k) for k in f["machine"].attrs]
        for _ in range(data.draw(st.integers(1, 3))):
            change = data.draw(_ARRAYS)
            if data.draw(st.booleans()):
                name = data.draw(st.sampled_from(names))
                if name not in f:
                    continue
                if change == "delete":
                    del f[name]
                elif isinstance(change, float):
                    if f[name].dtype.kind == "f":
                        f[name][...] = change
                else:
                    ndim, dtype = change
                    shape = tuple(data.draw(st.integers(0, 5)) for _ in range(ndim))
                    del f[name]
                    f.create_dataset(name, data=np.zeros(shape, dtype=dtype))
            else:
                group, key = data.draw(st.sampled_from(attrs))
                obj = f[group] if group else f
                if key not in obj.attrs:
                    continue
                if change == "delete":
                    del obj.attrs[key]
                elif isinstance(change, float):
                    obj.attrs[key] = change
                else:
                    obj.attrs[key] = np.zeros((2,) * change[0], dtype=change[1])
    try:
        read_map_file(bad)
    except MapFileError as e:
        assert "\n" not in str(e) and len(str(e)) < 600
    else:
        assert check_map_file(bad) == []
