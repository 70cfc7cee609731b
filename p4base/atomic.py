"""Atomic writes: single files and whole output sets.

A file is written to a temporary name in its folder and renamed into place
(:func:`atomic_path`), so a crash never leaves a half-written file under the final name.

An output set (a design, a study) is written into a temporary folder beside its target and
swapped in as a whole (:func:`output_folder`): whoever looks at the target, at any moment and
after a kill at any moment, finds either the previous complete set or the new one, never a new
map file beside the previous run's report. On Linux the swap is one ``renameat2`` call with
``RENAME_EXCHANGE``; elsewhere (or on a file system without it) it is two renames, and a run
killed between them is put back by the next run. Files in the target that an earlier run did
not write (an export beside the map file, your notes) are carried into the new set by hard
links, so the swap never loses them; the hidden ``.p4-output.json`` lists what each run wrote.

Temporary names end in ``.<pid>.tmp``; whatever a killed process left is removed when the next
writer starts. Every OS error (disk full, read-only, not a folder, a file too large) comes out
as :class:`OutputError`, one line that names the target.
"""

from __future__ import annotations

import contextlib
import ctypes
import errno
import json
import os
import re
import shutil
import sys
import tempfile
from datetime import datetime, timezone
from pathlib import Path

__all__ = ["MANIFEST", "OutputError", "atomic_path", "atomic_write_bytes", "atomic_write_text", "describe",
           "output_folder", "write_bytes"]

MANIFEST = ".p4-output.json"
_TMP = re.compile(r"^\.(?P<name>.+)\.[^.]+\.(?P<pid>\d+)\.(?P<kind>tmp|old)$")


class OutputError(Exception):
    """An output that cannot be written; the message is one line naming the target."""


def describe(e: OSError) -> str:
    """An OS error as a few words: ``No space left on device``, ``Permission denied``."""
    if isinstance(e, OSError) and e.errno is not None:
        return e.strerror or os.strerror(e.errno)
    return str(e).splitlines()[0][:200] if str(e) else type(e).__name__


def _alive(pid: int) -> bool:
    if pid == os.getpid():
        return True
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    except PermissionError:  # another user's process
        return True
    return True


def _clean_stale(folder: Path, name: str) -> None:
    """Remove the temporaries of ``name`` in ``folder`` that dead processes left; put back a
    previous output set that a kill left under its ``.old`` name (the two-rename swap)."""
    try:
        entries = list(os.scandir(folder))
    except OSError:
        return
    target = folder / name
    for entry in entries:
        m = _TMP.match(entry.name)
        if not m or m["name"] != name or _alive(int(m["pid"])):
            continue
        path = Path(entry.path)
        if m["kind"] == "old" and not os.path.lexists(target):
            with contextlib.suppress(OSError):
                os.rename(path, target)
                continue
        with contextlib.suppress(OSError):
            if entry.is_dir(follow_symlinks=False):
                shutil.rmtree(path)
            else:
                path.unlink()


def _tmp_name(name: str, kind: str = "tmp") -> tuple[str, str]:
    return f".{name}.", f".{os.getpid()}.{kind}"


@contextlib.contextmanager
def atomic_path(path: str | Path):
    """Yield a temporary path beside ``path``; on success rename it to ``path``.

    On any exception the temporary file is removed and ``path`` is left untouched.
    """
    path = Path(path)
    created = _make_parents(path.parent)
    try:
        _clean_stale(path.parent, path.name)
        prefix, suffix = _tmp_name(path.name)
        fd, tmp = tempfile.mkstemp(prefix=prefix, suffix=suffix, dir=path.parent)
    except BaseException:
        _remove(created)
        raise
    os.close(fd)
    os.chmod(tmp, 0o666 & ~_umask())  # mkstemp makes 0600; give the file the usual mode
    try:
        yield Path(tmp)
        os.replace(tmp, path)
    except BaseException:
        with contextlib.suppress(FileNotFoundError):
            os.unlink(tmp)
        _remove(created)
        raise


def _make_parents(folder: Path) -> list[Path]:
    """``mkdir -p folder``; the folders it created, outermost first."""
    created = []
    try:
        for parent in reversed([folder, *folder.parents]):
            if not parent.exists():
                parent.mkdir()
                created.append(parent)
        if not folder.is_dir():
            raise NotADirectoryError(errno.ENOTDIR, os.strerror(errno.ENOTDIR), str(folder))
    except BaseException:
        _remove(created)
        raise
    return created


def _remove(created: list[Path]) -> None:
    """Remove the folders :func:`_make_parents` created, if they are empty again."""
    for d in reversed(created):
        with contextlib.suppress(OSError):
            d.rmdir()


def write_bytes(path, data) -> None:
    """``data`` to ``path``; an OS error names the file (a failed ``write`` alone does not)."""
    try:
        with open(path, "wb") as f:
            f.write(data)
            f.flush()
            os.fsync(f.fileno())
    except OSError as e:
        if e.filename is None and e.errno is not None:
            raise OSError(e.errno, e.strerror, str(path)) from None
        raise


def atomic_write_bytes(path: str | Path, data: bytes) -> Path:
    with atomic_path(path) as tmp:
        write_bytes(tmp, data)
    return Path(path)


def atomic_write_text(path: str | Path, text: str) -> Path:
    return atomic_write_bytes(path, text.encode("utf-8"))


def _exchange(a: Path, b: Path) -> bool:
    """Swap two paths in one step (Linux ``renameat2(RENAME_EXCHANGE)``); False where the
    system or the file system cannot."""
    if not sys.platform.startswith("linux"):
        return False
    try:
        libc = ctypes.CDLL(None, use_errno=True)
        renameat2 = libc.renameat2
    except (OSError, AttributeError):
        return False
    AT_FDCWD, RENAME_EXCHANGE = -100, 2
    if renameat2(AT_FDCWD, os.fsencode(a), AT_FDCWD, os.fsencode(b), RENAME_EXCHANGE) == 0:
        return True
    err = ctypes.get_errno()
    if err in (errno.EINVAL, errno.ENOSYS, errno.ENOTSUP, errno.EOPNOTSUPP):
        return False
    raise OSError(err, os.strerror(err), str(b))


def _unsafe_target(path: Path) -> str | None:
    """Why ``path`` must not be replaced as a whole, or None."""
    real = path.resolve()
    if real == Path(real.anchor):
        return "the file system's root"
    if real == Path.home().resolve():
        return "your home folder"
    cwd = Path.cwd().resolve()
    if real == cwd or real in cwd.parents:
        return "the current folder or one that holds it"
    return None


def _carry_over(old: Path, new: Path) -> None:
    """Hard-link into ``new`` what ``old`` holds that no earlier run wrote and the new set does
    not hold (copies where links are not possible); the originals stay until the swap."""
    try:
        written = set(json.loads((old / MANIFEST).read_text("utf-8"))["files"])
    except (OSError, ValueError, KeyError, TypeError):
        written = set()
    for entry in os.scandir(old):
        if entry.name in written or entry.name == MANIFEST or _TMP.match(entry.name) or os.path.lexists(new / entry.name):
            continue
        src, dst = Path(entry.path), new / entry.name
        if entry.is_symlink():
            os.symlink(os.readlink(src), dst)
        elif entry.is_dir():
            shutil.copytree(src, dst, symlinks=True, copy_function=_link_or_copy)
        else:
            _link_or_copy(src, dst)


def _link_or_copy(src, dst):
    try:
        os.link(src, dst)
    except OSError:
        shutil.copy2(src, dst)
    return dst


def _fsync_dir(path: Path) -> None:
    with contextlib.suppress(OSError):
        fd = os.open(path, os.O_RDONLY)
        try:
            os.fsync(fd)
        finally:
            os.close(fd)


@contextlib.contextmanager
def output_folder(path: str | Path, generator: str = "p4-hybrid-motor"):
    """Yield an empty temporary folder beside ``path``; when the block ends without an
    exception the folder replaces ``path`` as a whole (see the module's text).

    On any exception nothing is left: the temporary folder and any parent folders this call
    created are removed, ``path`` is as it was. OS errors become :class:`OutputError`.
    """
    path = Path(path)
    why = _unsafe_target(path)
    if why:
        raise OutputError(f"{path}: is {why}; an output folder is replaced as a whole, give one of its own")
    if os.path.lexists(path) and not path.is_dir():
        raise OutputError(f"{path}: exists and is not a folder")
    created: list[Path] = []
    tmp: Path | None = None
    committed = False
    try:
        try:
            created = _make_parents(path.parent)
            _clean_stale(path.parent, path.name)
            prefix, suffix = _tmp_name(path.name)
            tmp = Path(tempfile.mkdtemp(prefix=prefix, suffix=suffix, dir=path.parent))
            os.chmod(tmp, 0o777 & ~_umask())
        except OSError as e:
            raise OutputError(f"{path}: cannot create the output folder ({describe(e)})") from None
        try:
            yield tmp
        except OSError as e:
            where = f" ({_final_name(e.filename)})" if getattr(e, "filename", None) else ""
            raise OutputError(f"{path}: cannot write the output{where}: {describe(e)}") from None
        try:
            _commit(tmp, path, generator)
        except OSError as e:
            raise OutputError(f"{path}: cannot put the output in place ({describe(e)})") from None
        tmp, committed = None, True
    finally:
        if tmp is not None:
            shutil.rmtree(tmp, ignore_errors=True)
        if not committed:
            _remove(created)


def _final_name(filename) -> str:
    """The name a temporary file was to take (``.maps.h5.x1y2.123.tmp`` -> ``maps.h5``)."""
    name = Path(os.fsdecode(filename)).name
    m = _TMP.match(name)
    return m["name"] if m else name


def _umask() -> int:
    u = os.umask(0)
    os.umask(u)
    return u


def _commit(tmp: Path, path: Path, generator: str) -> None:
    files = sorted(e.name for e in os.scandir(tmp))
    manifest = {"generator": generator, "created": datetime.now(timezone.utc).isoformat(timespec="seconds"), "files": files}
    (tmp / MANIFEST).write_text(json.dumps(manifest, indent=1) + "\n", "utf-8")
    if path.is_dir():
        _carry_over(path, tmp)
    _fsync_dir(tmp)
    if not os.path.lexists(path):
        os.rename(tmp, path)
    elif _exchange(tmp, path):
        shutil.rmtree(tmp, ignore_errors=True)  # now the previous set
    else:
        prefix, suffix = _tmp_name(path.name, "old")
        old = Path(tempfile.mktemp(prefix=prefix, suffix=suffix, dir=path.parent))
        os.rename(path, old)
        os.rename(tmp, path)  # a kill before this line: the next run renames `old` back
        shutil.rmtree(old, ignore_errors=True)
    _fsync_dir(path.parent)
