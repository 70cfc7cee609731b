"""Read a machine's flux-linkage tables from the files other tools write (issue 17, item 4).

A machine given by flux-linkage maps instead of L_d, L_q, psi_m (``machine.flux_map`` in a
machine spec). Formats, by the file's extension or ``format``:

* ``syre``: a MATLAB file of SyR-e (github.com/SyR-e/syre_public): its ``motorModel.FluxMap_dq``
  struct or the top-level variables ``Id, Iq, Fd, Fq`` (the ``idiq_fdfq_n256.mat`` of its
  manipulation tool), meshgrid matrices, peak values, amplitude-invariant. SyR-e's synchronous-
  reluctance axes put the magnet along -q (``axes: SR``); they are turned into the PM axes used
  here, i_d = -Iq, i_q = Id, psi_d = -Fq, psi_q = Fd, as motulator's ``import_syre_data`` does.
  ``axes: auto`` takes SR when the flux linkage at zero current lies along -q, PM when along +d.
  MATLAB 7.3 files (HDF5) are read with h5py.
* ``npz``: numpy arrays ``i_d``, ``i_q`` (axes, or meshgrid matrices) with ``psi_d``, ``psi_q``
  indexed [i_d, i_q], or motulator's layout (``MagneticModel``): complex ``i_s_dq`` and
  ``psi_s_dq`` grids, PM axes.
* ``csv``: a long table with the columns ``i_d_A, i_q_A, psi_d_Wb, psi_q_Wb`` (others ignored),
  one row per point of a full rectangular grid, PM axes.

Tables that hold only i_q >= 0 (SyR-e's usual quadrant) are mirrored to i_q < 0 by the machine's
symmetry, psi_d(i_d, -i_q) = psi_d(i_d, i_q) and psi_q(i_d, -i_q) = -psi_q(i_d, i_q). Every
problem is one line naming the file and what is wrong (``p4base.specio.SpecError``).
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from p4base.specio import SpecError

__all__ = ["read_flux_tables", "FORMATS"]

FORMATS = ("auto", "syre", "npz", "csv")
MAX_POINTS = 2000  # per axis: a flux map is tens to hundreds of currents, more is not a table
MAX_BYTES = 200e6


def read_flux_tables(path, fmt: str = "auto", axes: str = "auto") -> dict:
    """{i_d, i_q, psi_d, psi_q, source} from ``path``: 1-D increasing axes [A] and (n_d, n_q)
    tables [Wb] in the PM axes (magnet on +d), amplitude-invariant peak values."""
    path = Path(path)
    if not path.is_file():
        what = "not a file" if path.exists() else "no such file"
        raise SpecError(f"machine.flux_map.file = {str(path)!r}: {what} (a relative path is relative to the spec's folder)")
    if path.stat().st_size > MAX_BYTES:
        raise SpecError(f"machine.flux_map.file = {path.name!r}: {path.stat().st_size / 1e6:.0f} MB; allowed up to {MAX_BYTES / 1e6:.0f} MB")
    if fmt == "auto":
        fmt = {".mat": "syre", ".npz": "npz", ".csv": "csv"}.get(path.suffix.lower(), "")
        if not fmt:
            raise SpecError(f"machine.flux_map.file = {path.name!r}: extension {path.suffix!r} unknown; allowed .mat (SyR-e), "
                            f".npz, .csv, or say machine.flux_map.format")  # fmt: skip
    where = f"machine.flux_map.file = {path.name!r}"
    try:
        if fmt == "syre":
            i_d, i_q, psi_d, psi_q, what = _syre(path, axes, where)
        elif fmt == "npz":
            i_d, i_q, psi_d, psi_q, what = _npz(path, where)
        elif fmt == "csv":
            i_d, i_q, psi_d, psi_q, what = _csv(path, where)
        else:
            raise SpecError(f"machine.flux_map.format = {fmt!r}; allowed: {', '.join(FORMATS)}")
    except SpecError:
        raise
    except (OSError, ValueError, KeyError, IndexError, TypeError, NotImplementedError) as e:  # a damaged or foreign file
        raise SpecError(f"{where}: not a readable {fmt} flux map ({' '.join(str(e).split())[:120]})") from None
    i_d, i_q, psi_d, psi_q = _rectangular(i_d, i_q, psi_d, psi_q, where)
    i_q, psi_d, psi_q = _mirror(i_q, psi_d, psi_q)
    return {"i_d": i_d, "i_q": i_q, "psi_d": psi_d, "psi_q": psi_q, "source": f"{path.name} ({what})"}


# --------------------------------------------------------------------------- formats


def _syre(path: Path, axes: str, where: str):
    from scipy.io import loadmat

    try:
        mat = loadmat(str(path))
        get = _matlab_getter(mat)
    except NotImplementedError:  # MATLAB 7.3: HDF5
        import h5py

        with h5py.File(path, "r") as f:
            data = {}
            node = f["motorModel/FluxMap_dq"] if "motorModel" in f and "FluxMap_dq" in f["motorModel"] else f
            for k in ("Id", "Iq", "Fd", "Fq"):
                if k not in node:
                    raise SpecError(f"{where}: no {k} in the MATLAB file (SyR-e's Id, Iq, Fd, Fq)")
                data[k] = np.asarray(node[k][()], float).T  # MATLAB is column-major

        def get(k):
            return data[k]

    Id, Iq, Fd, Fq = (np.asarray(get(k), float) for k in ("Id", "Iq", "Fd", "Fq"))
    conv = axes
    if conv == "auto":
        k = np.unravel_index(np.argmin(np.hypot(Id, Iq)), Id.shape)
        fd0, fq0 = float(Fd[k]), float(Fq[k])
        if fq0 < 0 and abs(fq0) > 3 * abs(fd0):
            conv = "SR"
        elif fd0 > 0 and fd0 > 3 * abs(fq0):
            conv = "PM"
        else:
            raise SpecError(f"{where}: the flux linkage at the least current ({fd0:.4g}, {fq0:.4g}) Wb lies along neither -q "
                            "(SyR-e's SR axes) nor +d (PM axes); say machine.flux_map.axes")  # fmt: skip
    if conv == "SR":
        return -Iq, Id, -Fq, Fd, "SyR-e, SR axes turned to PM axes"
    if conv == "PM":
        return Id, Iq, Fd, Fq, "SyR-e, PM axes"
    raise SpecError(f"machine.flux_map.axes = {axes!r}; allowed: auto, SR, PM")


def _matlab_getter(mat: dict):
    if "motorModel" in mat:
        try:
            fm = mat["motorModel"][0, 0]["FluxMap_dq"][0, 0]
        except (KeyError, IndexError, ValueError) as e:
            raise KeyError(f"motorModel has no FluxMap_dq ({e})") from None
        return lambda k: fm[k]
    missing = [k for k in ("Id", "Iq", "Fd", "Fq") if k not in mat]
    if missing:
        raise SpecError(f"no {', '.join(missing)} in the MATLAB file (SyR-e's motorModel.FluxMap_dq, or Id, Iq, Fd, Fq)")
    return lambda k: mat[k]


def _npz(path: Path, where: str):
    with np.load(path, allow_pickle=False) as z:
        keys = set(z.files)
        if {"i_s_dq", "psi_s_dq"} <= keys:
            i, psi = np.asarray(z["i_s_dq"]), np.asarray(z["psi_s_dq"])
            return i.real, i.imag, psi.real, psi.imag, "motulator layout"
        need = {"i_d", "i_q", "psi_d", "psi_q"}
        if not need <= keys:
            raise SpecError(f"{where}: arrays {sorted(keys)}; needed i_d, i_q, psi_d, psi_q (or motulator's i_s_dq, psi_s_dq)")
        i_d, i_q, psi_d, psi_q = (np.asarray(z[k], float) for k in ("i_d", "i_q", "psi_d", "psi_q"))
    if i_d.ndim == 1 and i_q.ndim == 1:
        i_d, i_q = np.meshgrid(i_d, i_q, indexing="ij")
    return i_d, i_q, psi_d, psi_q, "numpy arrays"


def _csv(path: Path, where: str):
    raw = path.read_bytes()
    try:
        text = raw.decode("utf-8-sig")
    except UnicodeDecodeError:
        raise SpecError(f"{where}: not UTF-8 text") from None
    lines = [ln for ln in text.splitlines() if ln.strip() and not ln.lstrip().startswith("#")]
    if len(lines) < 2:
        raise SpecError(f"{where}: no data rows")
    header = [h.strip() for h in lines[0].split(",")]
    cols = {}
    for name in ("i_d_A", "i_q_A", "psi_d_Wb", "psi_q_Wb"):
        if name not in header:
            raise SpecError(f"{where}: no column {name!r}; columns {header[:8]}")
        cols[name] = header.index(name)
    rows = []
    for n, ln in enumerate(lines[1:], start=2):
        parts = ln.split(",")
        try:
            rows.append([float(parts[cols[k]]) for k in cols])
        except (ValueError, IndexError):
            raise SpecError(f"{where}: row {n} is not numbers in the columns {list(cols)}") from None
    a = np.array(rows)
    d_ax, q_ax = np.unique(a[:, 0]), np.unique(a[:, 1])
    if d_ax.size * q_ax.size != a.shape[0]:
        raise SpecError(f"{where}: {a.shape[0]} rows are not the full grid of {d_ax.size} i_d by {q_ax.size} i_q values")
    order = np.lexsort((a[:, 1], a[:, 0]))
    a = a[order]
    shape = (d_ax.size, q_ax.size)
    D, Q = a[:, 0].reshape(shape), a[:, 1].reshape(shape)
    if not (np.all(D == d_ax[:, None]) and np.all(Q == q_ax[None, :])):
        raise SpecError(f"{where}: repeated (i_d, i_q) rows")
    return D, Q, a[:, 2].reshape(shape), a[:, 3].reshape(shape), "CSV long table"


# --------------------------------------------------------------------------- the grid


def _rectangular(i_d, i_q, psi_d, psi_q, where: str):
    """Axes and [i_d, i_q]-indexed tables from meshgrid matrices in either orientation."""
    arrs = [np.asarray(x, float) for x in (i_d, i_q, psi_d, psi_q)]
    if any(a.ndim != 2 for a in arrs) or len({a.shape for a in arrs}) != 1:
        raise SpecError(f"{where}: i_d, i_q, psi_d, psi_q must be 2-D grids of one shape, have {[a.shape for a in arrs]}")
    D, Q, Pd, Pq = arrs
    if max(D.shape) > MAX_POINTS:
        raise SpecError(f"{where}: grid {D.shape}; allowed up to {MAX_POINTS} points per axis")
    for name, a in zip(("i_d", "i_q", "psi_d", "psi_q"), arrs):
        bad = int(np.sum(~np.isfinite(a)))
        if bad:
            raise SpecError(f"{where}: {name} holds {bad} non-finite values")
    if np.allclose(D, D[:1, :]) and np.allclose(Q, Q[:, :1]):  # MATLAB meshgrid: i_d along columns
        D, Q, Pd, Pq = D.T, Q.T, Pd.T, Pq.T
    if not (np.allclose(D, D[:, :1]) and np.allclose(Q, Q[:1, :])):
        raise SpecError(f"{where}: the currents are not a rectangular grid (i_d constant along one axis, i_q along the other)")
    d_ax, q_ax = D[:, 0], Q[0, :]
    if d_ax.size > 1 and d_ax[1] < d_ax[0]:
        d_ax, Pd, Pq = d_ax[::-1], Pd[::-1], Pq[::-1]
    if q_ax.size > 1 and q_ax[1] < q_ax[0]:
        q_ax, Pd, Pq = q_ax[::-1], Pd[:, ::-1], Pq[:, ::-1]
    for name, ax in (("i_d", d_ax), ("i_q", q_ax)):
        if ax.size < 4 or not np.all(np.diff(ax) > 0):
            raise SpecError(f"{where}: the {name} axis ({ax.size} values) must hold at least 4 strictly increasing values")
    return d_ax, q_ax, Pd, Pq


def _mirror(i_q, psi_d, psi_q):
    """A table of i_q >= 0 only, mirrored to i_q < 0 (psi_d even, psi_q odd in i_q)."""
    scale = max(abs(i_q[-1]), 1e-300)
    if abs(i_q[0]) > 1e-12 * scale or i_q[-1] <= 0:
        return i_q, psi_d, psi_q
    return (np.r_[-i_q[:0:-1], i_q], np.concatenate([psi_d[:, :0:-1], psi_d], axis=1),
            np.concatenate([-psi_q[:, :0:-1], psi_q], axis=1))  # fmt: skip
