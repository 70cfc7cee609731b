"""``p4base.atomic.output_folder``: an output set is replaced as a whole (issue 13)."""

from __future__ import annotations

import json
import os
import subprocess
import sys

import pytest

from p4base import atomic
from p4base.atomic import MANIFEST, OutputError, atomic_write_text, output_folder


def _write_set(target, files: dict, **kw):
    with output_folder(target, **kw) as tmp:
        assert tmp.parent == target.parent and tmp.is_dir() and not any(tmp.iterdir())
        for name, text in files.items():
            (tmp / name).parent.mkdir(parents=True, exist_ok=True)
            (tmp / name).write_text(text)


def _tree(folder):
    return {str(p.relative_to(folder)): p.read_text() for p in sorted(folder.rglob("*")) if p.is_file() and p.name != MANIFEST}


@pytest.fixture(params=["exchange", "two renames"])
def swap(request, monkeypatch):
    """Both ways of putting the new set in place: Linux's RENAME_EXCHANGE and the fallback."""
    if request.param == "two renames":
        monkeypatch.setattr(atomic, "_exchange", lambda a, b: False)
    return request.param


def test_a_new_set_then_a_replacement(tmp_path, swap):
    target = tmp_path / "deep" / "out"
    _write_set(target, {"a.txt": "1", "b.txt": "1", "sub/c.txt": "1"})
    assert _tree(target) == {"a.txt": "1", "b.txt": "1", "sub/c.txt": "1"}
    assert json.loads((target / MANIFEST).read_text())["files"] == ["a.txt", "b.txt", "sub"]
    (target / "notes.txt").write_text("mine")  # a file the user put there
    _write_set(target, {"a.txt": "2"})  # the new run writes no b.txt and no sub/
    assert _tree(target) == {"a.txt": "2", "notes.txt": "mine"}  # the old run's files gone, the user's kept
    assert [p.name for p in tmp_path.joinpath("deep").iterdir()] == ["out"]  # nothing beside it


def test_an_error_leaves_the_previous_set_and_no_folder_it_made(tmp_path, swap):
    target = tmp_path / "out"
    _write_set(target, {"a.txt": "1"})
    with pytest.raises(RuntimeError):
        with output_folder(target) as tmp:
            (tmp / "a.txt").write_text("half")
            raise RuntimeError("the study failed")
    assert _tree(target) == {"a.txt": "1"}
    with pytest.raises(RuntimeError):
        with output_folder(tmp_path / "new" / "deeper" / "out"):
            raise RuntimeError("bad input")
    assert sorted(p.name for p in tmp_path.iterdir()) == ["out"]


def test_os_errors_are_one_line(tmp_path):
    (tmp_path / "file").write_text("x")
    for target, expect in ((tmp_path / "file", "not a folder"), (tmp_path / "file" / "x", "Not a directory"),
                           (tmp_path, None)):  # fmt: skip
        if expect is None:
            with pytest.raises(OutputError, match="No space left on device"):
                with output_folder(target / "out") as tmp:
                    raise OSError(28, os.strerror(28), str(tmp / ".maps.h5.ab12cd.123.tmp"))
            continue
        with pytest.raises(OutputError, match=expect) as e:
            with output_folder(target):
                pass
        assert "\n" not in str(e.value)


def test_the_temporary_name_is_not_in_the_message(tmp_path):
    with pytest.raises(OutputError) as e:
        with output_folder(tmp_path / "out") as tmp:
            raise OSError(27, os.strerror(27), str(tmp / ".maps.h5.ab12cd.123.tmp"))
    assert "(maps.h5): File too large" in str(e.value)


@pytest.mark.parametrize("where", ["cwd", "a parent of cwd", "home", "root"])
def test_a_folder_that_holds_more_than_an_output_is_refused(where, tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    target = {"cwd": ".", "a parent of cwd": "..", "home": os.path.expanduser("~"), "root": "/"}[where]
    with pytest.raises(OutputError, match="replaced as a whole"):
        with output_folder(target):
            pass


def test_what_a_killed_run_left_is_cleaned_and_a_half_swap_undone(tmp_path):
    dead = subprocess.run([sys.executable, "-c", "import os; print(os.getpid())"], capture_output=True, text=True)
    pid = int(dead.stdout)  # a process that has ended
    target = tmp_path / "out"
    stale = tmp_path / f".out.k3j2h1.{pid}.tmp"
    stale.mkdir()
    (stale / "maps.h5").write_text("half")
    mine = tmp_path / f".out.a1b2c3.{os.getpid()}.tmp"  # a live process's: left alone
    mine.mkdir()
    old = tmp_path / f".out.z9y8x7.{pid}.old"  # the two-rename swap killed between its renames
    old.mkdir()
    (old / "a.txt").write_text("previous")
    _write_set(tmp_path / "other", {"x": "1"})  # another target's run does not touch them
    assert stale.exists() and old.exists()
    with output_folder(target) as tmp:
        assert not stale.exists() and not old.exists()
        assert _tree(target) == {"a.txt": "previous"}  # put back before the new set is made
        (tmp / "a.txt").write_text("new")
    assert _tree(target) == {"a.txt": "new"} and mine.exists()
    f = tmp_path / "single.txt"
    stale_file = tmp_path / f".single.txt.q1w2e3.{pid}.tmp"
    stale_file.write_text("half")
    atomic_write_text(f, "whole")
    assert f.read_text() == "whole" and not stale_file.exists()


@pytest.mark.parametrize("damage", ["empty envelope", "no feasible point", "NaN losses"])
def test_maps_that_are_not_a_result_are_not_written_as_a_design(damage, seed_result, tmp_path, monkeypatch, capsys):
    """Issue 13: a machine whose envelope is empty or whose maps are NaN ends with one line
    and exit 2, and nothing at the output path, not "wrote 19 files"."""
    import dataclasses

    import numpy as np

    import motor_design.pipeline
    from motor_design.cli import main

    from .conftest import EXAMPLES

    m = seed_result.maps
    if damage == "empty envelope":
        m = dataclasses.replace(m, envelope={k: np.full(np.shape(v), np.nan) for k, v in m.envelope.items()})
        expect = "empty envelope"
    elif damage == "no feasible point":
        m = dataclasses.replace(m, feasible=np.zeros_like(m.feasible))
        expect = "no feasible point"
    else:
        m = dataclasses.replace(m, grid={**m.grid, "p_loss": np.full_like(m.grid["p_loss"], np.nan)})
        expect = "/grid/p_loss"
    bad = dataclasses.replace(seed_result, maps=m)
    monkeypatch.setattr(motor_design.pipeline, "run_design", lambda *a, **k: bad)
    out = tmp_path / "out"
    assert main([str(EXAMPLES / "seed_48V.yaml"), "-o", str(out), "-q"]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "the machine's maps are not a result" in err[0] and expect in err[0], err
    assert not out.exists() and not [p for p in tmp_path.iterdir() if p.name.startswith(".out.")]
