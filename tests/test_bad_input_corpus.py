"""Issue 13: a corpus of bad inputs, every one of which must end with exit code 2, one line on
stderr and nothing under the output path (nor a temporary beside it), within a few seconds.

The cases are generated, not listed by hand, so that every field is reached:

- every number in every shipped example (the three design specs and the vehicle spec) set to
  NaN, +-inf, +-1e300 (past every field's range), true, a word, a list and a mapping;
- YAML attacks (alias bombs, deep nesting, huge integers, complex keys, tags, duplicate keys,
  merge bombs) and broken YAML, through both spec-reading commands;
- encodings and files that are not text (UTF-16, UTF-32, Latin-1, binary, gzip, NUL bytes) and
  paths that are not a spec (a folder, a missing file, /dev/zero, a FIFO);
- malformed cycle CSV files, given to the car and to the design's duty;
- corrupted map files (the mutations of ``test_map_validation``), given to the car and to the
  exporter, and bad CSV maps given to the importer;
- outputs that cannot be written (not a folder, below a file, a read-only file system, the
  current folder) and a full disk (``RLIMIT_FSIZE``: a file-size limit makes ``write`` fail with
  EFBIG as a full disk fails with ENOSPC; a small tmpfs needs root to mount);
- command-line values out of range.

Most cases call the commands' ``main`` in this process (a subprocess per case would take
minutes): that checks the exit code and the text; the process-level behaviour (no crash at
exit, no traceback from the interpreter) is checked by the subprocess cases, and a deadline
(SIGALRM) turns a hang into a failure instead of a stuck CI.
"""

from __future__ import annotations

import contextlib
import copy
import gzip
import json
import math
import os
import random
import resource
import shutil
import signal
import subprocess
import sys
from pathlib import Path

import h5py
import pytest
import yaml

from maps.cli import main as maps_main
from motor_design.cli import main as design_main
from p4base.atomic import MANIFEST
from vehicle.cli import main as vehicle_main

from .conftest import EXAMPLES, ROOT
from .test_map_validation import MUTATIONS as MAP_MUTATIONS

DEADLINE_S = 20  # "within a few seconds": a rejected input takes milliseconds; 20 s leaves room for a loaded CI machine

DESIGN_EXAMPLES = sorted(p.name for p in EXAMPLES.glob("*.yaml"))
VEHICLE_EXAMPLE = EXAMPLES / "vehicle" / "c_suv_p4.yaml"
NUMBER_MUTATIONS = {
    "nan": math.nan, "inf": math.inf, "-inf": -math.inf, "1e300": 1e300, "-1e300": -1e300,
    "true": True, "word": "many", "list": [1.0, 2.0], "mapping": {"a": 1.0},
}  # fmt: skip


class _Hang(Exception):
    pass


@contextlib.contextmanager
def deadline(seconds: int):
    def alarm(signum, frame):
        raise _Hang(f"no answer within {seconds} s")

    old = signal.signal(signal.SIGALRM, alarm)
    signal.alarm(seconds)
    try:
        yield
    finally:
        signal.alarm(0)
        signal.signal(signal.SIGALRM, old)


def refused(main, argv, capsys, out: Path | None, expect: str | None = None) -> str:
    """Run ``main(argv)``; assert exit 2, one line on stderr, nothing at ``out`` nor beside it."""
    capsys.readouterr()
    with deadline(DEADLINE_S):
        code = main([str(a) for a in argv])
    err = capsys.readouterr().err
    lines = err.strip().splitlines()
    assert code == 2, f"{argv}: exit {code}, stderr {err[-300:]!r}"
    assert len(lines) == 1, f"{argv}: {len(lines)} lines: {err[-500:]!r}"
    assert len(lines[0]) < 500, lines[0]
    if expect is not None:
        assert expect in lines[0], lines[0]
    if out is not None:
        assert not os.path.lexists(out), f"{argv}: left {out}"
        beside = [p.name for p in out.parent.iterdir() if p.name.startswith(f".{out.name}.")] if out.parent.is_dir() else []
        assert not beside, f"{argv}: left {beside}"
    return lines[0]


# --- every number of every example -------------------------------------------------------------


def _numbers(node, path=()):
    """Paths to every number (not bool) in a YAML tree, list items included."""
    if isinstance(node, dict):
        for k, v in node.items():
            yield from _numbers(v, (*path, k))
    elif isinstance(node, list):
        for i, v in enumerate(node):
            yield from _numbers(v, (*path, i))
    elif isinstance(node, (int, float)) and not isinstance(node, bool):
        yield path


def _set(tree, path, value):
    tree = copy.deepcopy(tree)
    node = tree
    for k in path[:-1]:
        node = node[k]
    node[path[-1]] = value
    return tree


@pytest.fixture(scope="module")
def spec_folder(tmp_path_factory):
    """A folder laid out like examples/ (design specs read their vehicle from vehicle/)."""
    d = tmp_path_factory.mktemp("specs")
    shutil.copytree(EXAMPLES / "vehicle", d / "vehicle")
    return d


def _leaves(example: str) -> tuple[dict, list]:
    tree = yaml.safe_load((EXAMPLES / example).read_text())
    return tree, list(_numbers(tree))


@pytest.mark.parametrize("kind", list(NUMBER_MUTATIONS))
@pytest.mark.parametrize("example", DESIGN_EXAMPLES)
def test_every_number_of_the_design_examples(example, kind, spec_folder, tmp_path, capsys):
    tree, leaves = _leaves(example)
    assert len(leaves) >= 10  # the walk found the spec's numbers
    failures = []
    for i, path in enumerate(leaves):
        out = tmp_path / f"out{i}" / "x"
        spec = spec_folder / f"{Path(example).stem}_{kind}_{i}.yaml"
        spec.write_text(yaml.safe_dump(_set(tree, path, NUMBER_MUTATIONS[kind])))
        try:
            line = refused(design_main, [spec, "-o", out, "-q"], capsys, out.parent)
            field = str(path[-1]) if not isinstance(path[-1], int) else str(path[-2])
            assert field in line, f"the message does not name {field}: {line}"
        except AssertionError as e:
            failures.append(f"{'.'.join(map(str, path))} = {kind}: {str(e).splitlines()[0][-200:]}")
    assert not failures, "\n".join(failures)


@pytest.mark.parametrize("kind", list(NUMBER_MUTATIONS))
def test_every_number_of_the_vehicle_example(kind, tmp_path, capsys):
    tree = yaml.safe_load(VEHICLE_EXAMPLE.read_text())
    leaves = list(_numbers(tree))
    assert len(leaves) >= 10
    failures = []
    for i, path in enumerate(leaves):
        out = tmp_path / f"out{i}" / "x"
        spec = tmp_path / f"car_{kind}_{i}.yaml"
        spec.write_text(yaml.safe_dump(_set(tree, path, NUMBER_MUTATIONS[kind])))
        try:
            line = refused(vehicle_main, ["run", spec, "--cycle", "nedc", "-o", out], capsys, out.parent)
            field = str(path[-1]) if not isinstance(path[-1], int) else str(path[-2])
            assert field in line, f"the message does not name {field}: {line}"
        except AssertionError as e:
            failures.append(f"{'.'.join(map(str, path))} = {kind}: {str(e).splitlines()[0][-200:]}")
    assert not failures, "\n".join(failures)


# --- YAML attacks, broken YAML, encodings, paths that are not a spec -----------------------------

_LAUGHS = "a: &a [x, x, x, x, x, x, x, x, x]\n" + "".join(
    f"{chr(98 + i)}: &{chr(98 + i)} [{', '.join(['*' + chr(97 + i)] * 9)}]\n" for i in range(8)
)
YAML_ATTACKS = {
    "billion laughs": _LAUGHS,
    "laughs in the name": _LAUGHS.replace("a: &a", "x: &a") + "name: *i\n",
    "merge bomb": "a: &a {x: 1}\n" + "".join(f"m{i}: &m{i} {{<<: [*{'a' if i == 0 else f'm{i - 1}'}], k{i}: 1}}\n" for i in range(200)),
    "deep nesting": "a: " + "[" * 20000 + "]" * 20000 + "\n",
    "deep mappings": "a: " + "{b: " * 5000 + "1" + "}" * 5000 + "\n",
    "5000-digit integer": "name: x\nnumber: " + "9" * 5000 + "\n",
    "complex key": "? [a, b]\n: 1\n",
    "python tag": "!!python/object/apply:os.system [\"echo pwned\"]\n",
    "custom tag": "name: !secret x\n",
    "duplicate keys": "name: a\nname: b\n",
    "a list": "- 1\n- 2\n",
    "a scalar": "hello\n",
    "empty": "",
    "only a comment": "# nothing\n",
    "tab indentation": "a:\n\tb: 1\n",
    "unterminated string": 'name: "abc\n',
    "two documents": "name: a\n---\nname: b\n",
    "over a megabyte": "name: x\ndescription: " + "y" * 1_100_000 + "\n",
    "NUL bytes": "name: a\x00b\n",
    "flow style": "{name: x, vehicle: {from: nowhere.yaml}}\n",
    "quoted vehicle key": '"vehicle": 3\n',
    "null document": "null\n",
}


def _write(path: Path, content) -> Path:
    (path.write_bytes if isinstance(content, bytes) else path.write_text)(content)
    return path


@pytest.mark.parametrize("command", ["design-motor", "p4-vehicle"])
@pytest.mark.parametrize("case", list(YAML_ATTACKS))
def test_yaml_attacks_and_broken_yaml(case, command, tmp_path, capsys):
    spec = _write(tmp_path / "spec.yaml", YAML_ATTACKS[case])
    out = tmp_path / "out" / "x"
    if command == "design-motor":
        refused(design_main, [spec, "-o", out, "-q"], capsys, out.parent)
    else:
        refused(vehicle_main, ["run", spec, "-o", out], capsys, out.parent)


def _encodings() -> dict:
    text = (EXAMPLES / "seed_48V.yaml").read_text().replace("name:", "name: Ünïcode é", 1)
    rng = random.Random(13)
    return {
        "utf-16": text.encode("utf-16"),
        "utf-16-le without BOM": text.encode("utf-16-le"),
        "utf-32": text.encode("utf-32"),
        "latin-1": text.encode("latin-1", errors="replace"),
        "random bytes": bytes(rng.randrange(256) for _ in range(4096)),
        "gzip": gzip.compress(text.encode()),
        "PNG header": b"\x89PNG\r\n\x1a\n" + bytes(100),
    }


ENCODINGS = _encodings()


@pytest.mark.parametrize("command", ["design-motor", "p4-vehicle"])
@pytest.mark.parametrize("case", list(ENCODINGS))
def test_encodings_and_binary(case, command, tmp_path, capsys):
    spec = _write(tmp_path / "spec.yaml", ENCODINGS[case])
    out = tmp_path / "out" / "x"
    if command == "design-motor":
        refused(design_main, [spec, "-o", out, "-q"], capsys, out.parent)
    else:
        refused(vehicle_main, ["run", spec, "-o", out], capsys, out.parent)


def _not_a_spec(tmp_path: Path, case: str) -> Path:
    if case == "a folder":
        (tmp_path / "folder.yaml").mkdir()
        return tmp_path / "folder.yaml"
    if case == "missing":
        return tmp_path / "missing.yaml"
    if case == "/dev/zero":
        return Path("/dev/zero")
    if case == "a FIFO":
        os.mkfifo(tmp_path / "fifo.yaml")  # reading it would block for ever
        return tmp_path / "fifo.yaml"
    if case == "a symlink loop":
        os.symlink(tmp_path / "loop.yaml", tmp_path / "loop.yaml")
        return tmp_path / "loop.yaml"
    raise KeyError(case)


@pytest.mark.parametrize("command", ["design-motor", "p4-vehicle"])
@pytest.mark.parametrize("case", ["a folder", "missing", "/dev/zero", "a FIFO", "a symlink loop"])
def test_paths_that_are_not_a_spec(case, command, tmp_path, capsys):
    spec = _not_a_spec(tmp_path, case)
    out = tmp_path / "out" / "x"
    if command == "design-motor":
        refused(design_main, [spec, "-o", out, "-q"], capsys, out.parent)
    else:
        refused(vehicle_main, ["run", spec, "-o", out], capsys, out.parent)


# --- cycle files ------------------------------------------------------------------------------

BAD_CYCLES = {
    "no header": "0,0\n1,5\n",
    "wrong header": "t,v\n0,0\n1,5\n",
    "one sample": "time_s,speed_kmh\n0,0\n",
    "only a header": "time_s,speed_kmh\n",
    "a word": "time_s,speed_kmh\n0,0\n1,fast\n",
    "three columns under two": "time_s,speed_kmh\n0,0,0\n1,5,0\n",
    "NaN speed": "time_s,speed_kmh\n0,0\n1,nan\n2,0\n",
    "NaN time": "time_s,speed_kmh\n0,0\nnan,3\n2,0\n",
    "inf speed": "time_s,speed_kmh\n0,0\n1,inf\n2,0\n",
    "negative speed": "time_s,speed_kmh\n0,0\n1,-5\n2,0\n",
    "absurd speed": "time_s,speed_kmh\n0,0\n1,1e9\n2,0\n",
    "time going back": "time_s,speed_kmh\n0,0\n2,5\n1,0\n",
    "repeated time": "time_s,speed_kmh\n0,0\n1,5\n1,0\n",
    "a year long": "time_s,speed_kmh\n0,0\n31536000,0\n",
    "grade 80 %": "time_s,speed_kmh,grade_percent\n0,0,0\n1,5,80\n2,0,0\n",
    "NaN grade": "time_s,speed_kmh,grade_percent\n0,0,0\n1,5,nan\n2,0,0\n",
    "binary": bytes(range(256)) * 4,
    "utf-16": "time_s,speed_kmh\n0,0\n1,5\n2,0\n".encode("utf-16"),
}


@pytest.mark.parametrize("case", list(BAD_CYCLES))
def test_bad_cycle_files_for_the_car(case, tmp_path, capsys):
    cyc = _write(tmp_path / "bad.csv", BAD_CYCLES[case])
    out = tmp_path / "out" / "x"
    refused(vehicle_main, ["run", VEHICLE_EXAMPLE, "--cycle", cyc, "-o", out], capsys, out.parent)


@pytest.mark.parametrize("case", ["NaN speed", "time going back", "binary", "a year long"])
def test_bad_cycle_files_for_the_design(case, spec_folder, tmp_path, capsys):
    cyc = _write(tmp_path / "bad.csv", BAD_CYCLES[case])
    tree = yaml.safe_load((EXAMPLES / "seed_48V.yaml").read_text())
    tree["duty"]["cycle"] = str(cyc)
    spec = _write(spec_folder / f"cycle_{case.replace(' ', '_')}.yaml", yaml.safe_dump(tree))
    out = tmp_path / "out" / "x"
    refused(design_main, [spec, "-o", out, "-q"], capsys, out.parent, expect="cycle")


# --- map files --------------------------------------------------------------------------------


@pytest.fixture(scope="module")
def broken_maps(seed_map_path, tmp_path_factory):
    d = tmp_path_factory.mktemp("broken_maps")
    files = {}
    for name, (mutate, _) in MAP_MUTATIONS.items():
        path = d / (name.replace(" ", "_").replace("/", "_") + ".h5")
        shutil.copy(seed_map_path, path)
        with h5py.File(path, "r+") as f:
            mutate(f)
        files[name] = path
    files["truncated"] = d / "truncated.h5"
    files["truncated"].write_bytes(Path(seed_map_path).read_bytes()[:5000])
    files["not HDF5"] = _write(d / "text.h5", "not a map file\n")
    files["empty"] = _write(d / "empty.h5", b"")
    return files


@pytest.mark.parametrize("case", [*MAP_MUTATIONS, "truncated", "not HDF5", "empty"])
def test_broken_map_files(case, broken_maps, tmp_path, capsys):
    bad = broken_maps[case]
    out = tmp_path / "out" / "x"
    refused(vehicle_main, ["run", VEHICLE_EXAMPLE, "--motor-map", bad, "--cycle", "nedc", "-o", out], capsys, out.parent)
    refused(vehicle_main, ["cornering", VEHICLE_EXAMPLE, "--motor-map", bad, "-o", out], capsys, out.parent)
    refused(maps_main, ["export", bad, "--format", "json", "-o", out], capsys, out)
    refused(maps_main, ["export", bad, "--format", "csv", "-o", out], capsys, out)


_MAP_CSV = "speed_rpm,torque_Nm,efficiency\n" + "".join(
    f"{n},{t},{0.9 if t else 0.5}\n" for n in (0, 1000, 2000, 3000) for t in (-20, -10, 0, 10, 20)
)
_ENVELOPE_CSV = "speed_rpm,torque_max_Nm,torque_min_Nm\n0,20,-20\n1000,20,-20\n2000,20,-20\n3000,15,-15\n"
BAD_IMPORTS = {
    "efficiency 0": (_MAP_CSV.replace("1000,10,0.9", "1000,10,0"), _ENVELOPE_CSV, []),
    "efficiency -0.5": (_MAP_CSV.replace("1000,10,0.9", "1000,10,-0.5"), _ENVELOPE_CSV, []),
    "efficiency 1.7": (_MAP_CSV.replace("1000,10,0.9", "1000,10,1.7"), _ENVELOPE_CSV, []),
    "irregular axes": (_MAP_CSV.replace("2000,10,0.9\n", ""), _ENVELOPE_CSV, []),
    "NaN envelope speed": (_MAP_CSV, _ENVELOPE_CSV.replace("2000,20", "nan,20"), []),
    "NaN efficiency": (_MAP_CSV.replace("1000,10,0.9", "1000,10,nan"), _ENVELOPE_CSV, []),
    "no efficiency column": (_MAP_CSV.replace("efficiency", "eff"), _ENVELOPE_CSV, []),
    "dc voltage inf": (_MAP_CSV, _ENVELOPE_CSV, ["--dc-voltage", "inf"]),
    "dc voltage nan": (_MAP_CSV, _ENVELOPE_CSV, ["--dc-voltage", "nan"]),
    "dc voltage negative": (_MAP_CSV, _ENVELOPE_CSV, ["--dc-voltage", "-48"]),
    "binary map": (bytes(range(256)), _ENVELOPE_CSV, []),
    "empty envelope": (_MAP_CSV, "speed_rpm,torque_max_Nm,torque_min_Nm\n", []),
}


@pytest.mark.parametrize("case", list(BAD_IMPORTS))
def test_bad_imports(case, tmp_path, capsys):
    grid, env, extra = BAD_IMPORTS[case]
    out = tmp_path / "out" / "maps.h5"
    refused(maps_main, ["import", _write(tmp_path / "map.csv", grid), _write(tmp_path / "env.csv", env), "-o", out,
                        "--dc-voltage", "48", *extra], capsys, out)  # fmt: skip


def test_the_valid_import_is_accepted(tmp_path, capsys):
    """The importer's corpus is not refused for being an import: the good CSVs give a file."""
    out = tmp_path / "maps.h5"
    code = maps_main(["import", str(_write(tmp_path / "map.csv", _MAP_CSV)), str(_write(tmp_path / "env.csv", _ENVELOPE_CSV)),
                      "-o", str(out), "--dc-voltage", "48"])  # fmt: skip
    assert code == 0 and out.is_file(), capsys.readouterr().err


# --- outputs that cannot be written -------------------------------------------------------------


def _targets(tmp_path: Path) -> dict:
    (tmp_path / "a_file").write_text("x")
    return {
        "an existing file": (tmp_path / "a_file", "not a folder"),
        "below a file": (tmp_path / "a_file" / "x", "Not a directory"),
        "below /dev/null": (Path("/dev/null/x"), "Not a directory"),
        "a read-only file system": (Path("/sys/p4_hybrid_motor_test"), "cannot create"),
        "the current folder": (Path("."), "replaced as a whole"),
        "the root": (Path("/"), "replaced as a whole"),
    }


TARGETS = ["an existing file", "below a file", "below /dev/null", "a read-only file system", "the current folder", "the root"]


@pytest.mark.parametrize("case", TARGETS)
@pytest.mark.parametrize("command", ["design-motor", "p4-vehicle run", "p4-vehicle cornering", "motor-maps export csv"])
def test_outputs_that_cannot_be_written(command, case, tmp_path, capsys, seed_map_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    target, expect = _targets(tmp_path)[case]
    before = sorted(p.name for p in tmp_path.iterdir())
    if command == "design-motor":
        refused(design_main, [EXAMPLES / "seed_table_3_10.yaml", "-o", target, "-q"], capsys, None, expect)
    elif command == "motor-maps export csv":
        refused(maps_main, ["export", seed_map_path, "--format", "csv", "-o", target], capsys, None, expect)
    else:
        cmd = command.split()[1]
        extra = ["--cycle", "nedc"] if cmd == "run" else []
        refused(vehicle_main, [cmd, VEHICLE_EXAMPLE, "--motor-map", seed_map_path, *extra, "-o", target], capsys, None, expect)
    assert sorted(p.name for p in tmp_path.iterdir()) == before  # nothing left, not even a temporary
    assert (tmp_path / "a_file").read_text() == "x"


def _fsize_limit(n: int):
    def limit():
        signal.signal(signal.SIGXFSZ, signal.SIG_IGN)  # write() then fails with EFBIG instead of killing the process
        resource.setrlimit(resource.RLIMIT_FSIZE, (n, n))

    return limit


FULL_DISK = {
    "design-motor": (["-m", "motor_design.cli", str(EXAMPLES / "seed_table_3_10.yaml"), "-q"], [2_000, 300_000]),
    "p4-vehicle driveability": (["-m", "vehicle.cli", "driveability", str(VEHICLE_EXAMPLE), "--motor-map", "{map}"], [2_000, 100_000]),
    "motor-maps export mat": (["-m", "maps.cli", "export", "{map}", "--format", "mat"], [2_000]),
    "motor-maps export csv": (["-m", "maps.cli", "export", "{map}", "--format", "csv"], [2_000]),
}


@pytest.mark.parametrize("command", list(FULL_DISK))
def test_a_full_disk(command, tmp_path, seed_map_path):
    """A file-size limit in a child process: every write past it fails as on a full disk. The
    run ends with exit 2, one line, no segmentation fault (the HDF5 library once crashed at
    exit) and nothing at the target."""
    args, limits = FULL_DISK[command]
    args = [a.replace("{map}", str(seed_map_path)) for a in args]
    for n in limits:
        out = tmp_path / f"out_{n}" / "x"
        proc = subprocess.run([sys.executable, *args, "-o", str(out)], capture_output=True, text=True, cwd=ROOT,
                              preexec_fn=_fsize_limit(n), timeout=300)  # fmt: skip
        lines = proc.stderr.strip().splitlines()
        assert proc.returncode == 2, (n, proc.returncode, proc.stderr[-800:])
        assert len(lines) == 1 and "File too large" in lines[0], (n, proc.stderr[-800:])
        assert not (tmp_path / f"out_{n}").exists()


# --- command-line values ----------------------------------------------------------------------

BAD_OPTIONS = [
    ["run", "--dt-not-an-option"],
    ["run", "--cycle", "no_such_cycle"],
    ["run", "--grade-percent", "nan"],
    ["run", "--grade-percent", "inf"],
    ["run", "--grade-percent", "60"],
    ["run", "--repeat", "0"],
    ["run", "--repeat", "1000000"],
    ["braking-study", "--decelerations", "-1"],
    ["braking-study", "--decelerations", "nan"],
    ["braking-study", "--speeds-kmh", "0"],
    ["braking-study", "--speeds-kmh", "1e9"],
    ["battery-sizing", "--dt", "nan"],
    ["battery-sizing", "--dt", "1e-6"],
    ["battery-sizing", "--strings", "0"],
    ["battery-sizing", "--strings", "1000"],
    ["battery-sizing", "--soc0-percent", "100"],
    ["battery-sizing", "--soc0-percent", "nan"],
    ["battery-sizing", "--cycles", "no_such_cycle"],
    ["cornering", "--dt", "nan"],
    ["cornering", "--dt", "1"],
    ["cornering", "--dt", "4e-3", "--fixed-step"],
    ["optimal", "--dt", "5"],
    ["optimal", "--dt", "nan"],
    ["optimal", "--soc-step", "0"],
    ["optimal", "--soc-step", "0.5"],
    ["optimal", "--strings", "0"],
    ["optimal", "--cycle", "no_such_cycle"],
]


@pytest.mark.parametrize("argv", BAD_OPTIONS, ids=[" ".join(a) for a in BAD_OPTIONS])
def test_bad_options(argv, tmp_path, capsys):
    out = tmp_path / "out" / "x"
    if argv[-1] == "--dt-not-an-option":  # argparse's own: exit 2 with usage (two lines), by convention
        with pytest.raises(SystemExit) as e:
            vehicle_main([argv[0], str(VEHICLE_EXAMPLE), argv[1]])
        assert e.value.code == 2
        return
    refused(vehicle_main, [argv[0], VEHICLE_EXAMPLE, *argv[1:], "-o", out], capsys, out.parent)


def test_the_corpus_is_large_enough():
    """Issue 13 asks for at least 150 bad inputs; count what the tests above feed."""
    n_design = sum(len(_leaves(e)[1]) for e in DESIGN_EXAMPLES) * len(NUMBER_MUTATIONS)
    n_vehicle = len(list(_numbers(yaml.safe_load(VEHICLE_EXAMPLE.read_text())))) * len(NUMBER_MUTATIONS)
    n_other = (2 * len(YAML_ATTACKS) + 2 * len(ENCODINGS) + 2 * 5 + len(BAD_CYCLES) + 4 + 4 * (len(MAP_MUTATIONS) + 3)
               + len(BAD_IMPORTS) + 4 * len(TARGETS) + sum(len(v[1]) for v in FULL_DISK.values()) + len(BAD_OPTIONS))  # fmt: skip
    assert n_other >= 150 and n_design + n_vehicle >= 500, (n_other, n_design, n_vehicle)


# --- a kill at any moment -----------------------------------------------------------------------


def _set_id(folder: Path) -> str | None:
    """Which run a complete output folder holds (the spec's hash), or None if it is not one
    complete set: the design summary, the report and the map file present and made from the
    same spec, and every file the manifest names present."""
    if not folder.exists():
        return "absent"
    try:
        design = json.loads((folder / "design.json").read_text())["meta"]["spec_sha256"]
        in_report = (folder / "report.md").read_text().split("spec sha256: `")[1].split("`")[0]
        with h5py.File(folder / "maps.h5", "r") as f:
            in_map = str(f.attrs["spec_sha256"])
        files = json.loads((folder / MANIFEST).read_text())["files"]
    except (OSError, ValueError, KeyError, IndexError):
        return None
    if not all((folder / f).exists() for f in files):
        return None
    return design if design == in_map == in_report else None


def _new_files(folder: Path, since: float) -> int:
    """Files under ``folder`` (hidden temporaries included) modified after ``since``."""
    n = 0
    for root, _, names in os.walk(folder):
        for name in names:
            with contextlib.suppress(OSError):
                n += os.stat(os.path.join(root, name)).st_mtime > since
    return n


def test_a_kill_at_any_moment_leaves_one_complete_set(tmp_path):
    """``design-motor`` killed (SIGKILL) at many moments: when the k-th file of the new set
    appears, for k from the first to one past the last (the writing lasts a few tens of
    milliseconds, a random time would rarely fall in it), and at three random times of the run. The output folder
    holds the previous complete set or the new one, never a mix, and the next run cleans what
    the killed one left beside it."""
    import time

    specs = []
    for k in range(2):  # two specs that differ only in their name, so the sets are told apart
        text = (EXAMPLES / "seed_table_3_10.yaml").read_text().replace("name:", f"name: kill-test-{k}", 1)
        specs.append(_write(tmp_path / f"spec{k}.yaml", text))
    out = tmp_path / "out"
    cmd = [sys.executable, "-m", "motor_design.cli", "-q", "-o", str(out)]
    t0 = time.perf_counter()
    assert subprocess.run([*cmd, str(specs[0])], cwd=ROOT, capture_output=True).returncode == 0
    duration = time.perf_counter() - t0
    first = _set_id(out)
    assert first not in (None, "absent")
    n_files = len(json.loads((out / MANIFEST).read_text())["files"])
    rng = random.Random(2026)
    moments = [("file", k) for k in (1, 2, 3, n_files // 2, n_files - 1, n_files, n_files + 1)]
    moments += [("time", rng.uniform(0.3, 1.1) * duration) for _ in range(3)]
    for i, (how, when) in enumerate(moments):
        spec = specs[(i + 1) % 2]
        start = time.time()
        time.sleep(0.01)  # file times after `start` are the new run's
        p = subprocess.Popen([*cmd, str(spec)], cwd=ROOT, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
        if how == "time":
            with contextlib.suppress(subprocess.TimeoutExpired):
                p.wait(timeout=when)
        else:
            while p.poll() is None and _new_files(tmp_path, start) < when:
                time.sleep(0.001)
        p.kill()
        p.wait()
        now = _set_id(out)
        assert now is not None, f"kill at {how} {when}: a mixed or incomplete set"
        assert now != "absent", f"kill at {how} {when}: no set at all"
    leftovers = [p.name for p in tmp_path.iterdir() if p.name.startswith(".out.")]
    assert subprocess.run([*cmd, str(specs[0])], cwd=ROOT, capture_output=True).returncode == 0
    assert not [p.name for p in tmp_path.iterdir() if p.name.startswith(".out.")], leftovers  # cleaned on start
    assert _set_id(out) == first
