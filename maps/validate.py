"""The map-file validator: what ``docs/map-file.md`` promises, checked (``motor-maps check``).

:func:`problems` lists, one line each, what is wrong with an open file: a missing group,
dataset or attribute, a shape that does not match its axes, an axis that is not finite and
strictly increasing, a ``units`` attribute other than the contract's, a non-finite value where
the machine is marked feasible, an efficiency outside (0, 1], a negative loss, a motoring limit
below zero or a generating one above, an empty envelope, a DC link that is not a positive
voltage, a schema this reader does not know. The reader (``maps.io.read_map_file``) refuses a
file with any of them, so a broken file never becomes a silently wrong car run.
"""

from __future__ import annotations

from pathlib import Path

import h5py
import numpy as np

from .schema import ENVELOPE_FIELDS, GRID_FIELDS, SCHEMA, SCHEMA_VERSION

__all__ = ["check_map_file", "problems"]

ROOT_ATTRS = ("schema", "schema_version", "created", "generator", "spec_yaml", "spec_sha256")
# the /grid datasets a file must hold (a dataset that is NaN everywhere says "not provided",
# allowed for all but the total loss); the others may be absent in older files
GRID_REQUIRED = ("i_d", "i_q", "i_dc", "p_copper", "p_iron", "p_loss", "efficiency")
THERMAL_FIELDS = {"K": "K/W", "tau": "s"}
# efficiency has no value where no power flows one way (zero speed or torque; generating where
# the losses exceed the shaft power): NaN is allowed there, finite values must lie in (0, 1]
MAY_BE_UNDEFINED = ("efficiency",)


def _units(ds) -> str:
    u = ds.attrs.get("units", None)
    return u.decode() if isinstance(u, bytes) else str(u) if u is not None else ""


def _axis(out, group, name, units, where, least=2):
    if name not in group:
        out.append(f"{where}/{name}: missing")
        return None
    a = np.asarray(group[name][()], float)
    if a.ndim != 1 or a.size < least:
        out.append(f"{where}/{name}: must be a 1-D axis of at least {least} values, has shape {a.shape}")
        return None
    if least == 1 and a.size == 1:
        return a  # one rating, its value may be unknown (NaN: a catalogue import)
    if not np.all(np.isfinite(a)) or not np.all(np.diff(a) > 0):
        out.append(f"{where}/{name}: must be finite and strictly increasing")
        return None
    if _units(group[name]) != units:
        out.append(f"{where}/{name}: units {_units(group[name])!r}, expected {units!r}")
    return a


def _table(out, group, name, units, shape, where):
    if name not in group:
        out.append(f"{where}/{name}: missing")
        return None
    ds = group[name]
    if ds.shape != shape:
        out.append(f"{where}/{name}: shape {ds.shape} does not match its axes {shape}")
        return None
    if _units(ds) != units:
        out.append(f"{where}/{name}: units {_units(ds)!r}, expected {units!r}")
    return np.asarray(ds[()], float)


def _root(f, out):
    for a in ROOT_ATTRS:
        if a not in f.attrs:
            out.append(f"root attribute {a!r}: missing")
    schema = f.attrs.get("schema")
    version = str(f.attrs.get("schema_version", ""))
    if schema is not None and (schema != SCHEMA or version.split(".")[0] != SCHEMA_VERSION.split(".")[0]):
        out.append(f"schema {schema!r} version {version!r}: this reader reads {SCHEMA} {SCHEMA_VERSION.split('.')[0]}.x")
    if "machine" not in f:
        out.append("/machine: missing")
        return
    m = f["machine"].attrs
    v_dc = m.get("V_dc")  # absent from a catalogue import without --dc-voltage (the car then refuses it)
    if v_dc is not None and not (np.isfinite(float(v_dc)) and float(v_dc) > 0):
        out.append(f"/machine V_dc = {v_dc}: must be a positive voltage [V]")
    p = m.get("pole_pairs")  # absent from a catalogue import
    if p is not None and not float(p) >= 1:
        out.append(f"/machine pole_pairs = {p}: must be >= 1")
    j = m.get("inertia")
    if j is not None and not (np.isfinite(float(j)) and float(j) >= 0):
        out.append(f"/machine inertia = {j}: must be finite and >= 0 [kg m^2]")


def _envelope(f, out):
    if "envelope" not in f:
        out.append("/envelope: missing")
        return
    e = f["envelope"]
    speed = _axis(out, e, "speed", "rad/s", "/envelope")
    jd = _axis(out, e, "current_density", "A/mm^2", "/envelope", least=1)  # a catalogue map: one rating
    if speed is None or jd is None:
        return
    shape = (jd.size, speed.size)
    t_max = _table(out, e, "torque_max", ENVELOPE_FIELDS["torque_max"][0], shape, "/envelope")
    t_min = _table(out, e, "torque_min", ENVELOPE_FIELDS["torque_min"][0], shape, "/envelope")
    for name in ("power_max", "power_min", "mode", "mode_generating", "torque_em_max", "torque_em_min"):
        if name in e:
            _table(out, e, name, ENVELOPE_FIELDS[name][0], shape, "/envelope")
    # (a motoring limit may dip below zero near the top speed, where the iron drag wins; it
    # may never fall below the generating limit)
    if t_max is not None:
        if np.any(np.isinf(t_max)):
            out.append("/envelope/torque_max: infinite values")
        if not np.isfinite(t_max).any() or np.nanmax(t_max, initial=0.0) <= 0:
            out.append("/envelope/torque_max: empty envelope (no positive finite torque)")
    if t_min is not None:
        if np.any(np.isinf(t_min)):
            out.append("/envelope/torque_min: infinite values")
        if not np.isfinite(t_min).any() or np.nanmin(t_min, initial=0.0) >= 0:
            out.append("/envelope/torque_min: empty generating envelope (no negative finite torque)")
    if t_max is not None and t_min is not None:
        both = np.isfinite(t_max) & np.isfinite(t_min)
        if np.any(t_max[both] < t_min[both]):
            out.append(f"/envelope: torque_max below torque_min at {int(np.sum(t_max[both] < t_min[both]))} points (limits swapped or negated?)")
    peak = e.attrs.get("current_density_peak")
    if t_max is not None and peak is not None and np.isfinite(float(peak)):
        k = int(np.argmin(np.abs(jd - float(peak))))
        if np.isnan(t_max[k, 0]):
            out.append("/envelope/torque_max: NaN at standstill on the peak rating")
    for a in ("current_density_peak", "current_density_continuous"):  # NaN allowed: a machine given by parameters
        if e.attrs.get(a) is None:
            out.append(f"/envelope attribute {a!r}: missing")


def _grid(f, out):
    if "grid" not in f:
        out.append("/grid: missing")
        return None
    g = f["grid"]
    speed = _axis(out, g, "speed", "rad/s", "/grid")
    torque = _axis(out, g, "torque", "N m", "/grid")
    if speed is None or torque is None:
        return None
    shape = (speed.size, torque.size)
    if "feasible" not in g or g["feasible"].shape != shape:
        out.append(f"/grid/feasible: missing or not of shape {shape}")
        return None
    feasible = np.asarray(g["feasible"][()], bool)
    if not feasible.any():
        out.append("/grid/feasible: no feasible point (an empty machine)")
    for name, (units, _) in GRID_FIELDS.items():
        if name not in g:
            if name in GRID_REQUIRED:
                out.append(f"/grid/{name}: missing")
            continue
        d = _table(out, g, name, units, shape, "/grid")
        if d is None:
            continue
        if name != "p_loss" and not np.isfinite(d).any():
            continue  # all NaN: the file does not provide it (a catalogue import has no dq currents)
        bad = feasible & (np.isinf(d) if name in MAY_BE_UNDEFINED else ~np.isfinite(d))
        if bad.any():
            out.append(f"/grid/{name}: {int(bad.sum())} non-finite values at feasible points")
        if name == "efficiency":
            fin = d[np.isfinite(d) & feasible]
            if fin.size and (fin.min() <= 0 or fin.max() > 1):
                out.append(f"/grid/efficiency: values outside (0, 1] at feasible points ({fin.min():.3g} ... {fin.max():.3g})")
        if name in ("p_copper", "p_iron", "p_magnet", "p_loss"):
            fin = d[np.isfinite(d) & feasible]
            if fin.size and fin.min() < 0:
                out.append(f"/grid/{name}: negative loss at feasible points (min {fin.min():.3g} W)")
    _loss_sum(g, shape, feasible, out)
    return feasible


def _loss_sum(g, shape, feasible, out):
    """Schema 1.1: ``p_loss`` names the datasets it sums (attribute ``components``) and is their sum."""
    if "p_loss" not in g or "components" not in g["p_loss"].attrs:
        return
    names = [c.decode() if isinstance(c, bytes) else str(c) for c in np.atleast_1d(g["p_loss"].attrs["components"])]
    missing = [c for c in names if c not in g or g[c].shape != shape]
    if missing:
        out.append(f"/grid/p_loss: components {', '.join(missing)} missing or not of the grid's shape")
        return
    total = np.asarray(g["p_loss"][()], float)
    parts = sum(np.asarray(g[c][()], float) for c in names)
    ok = feasible & np.isfinite(total) & np.isfinite(parts)
    off = ok & (np.abs(total - parts) > 1e-9 * np.maximum(np.abs(total), 1.0))  # rounding of a sum: 1e-9 W or relative
    if off.any():
        out.append(f"/grid/p_loss: not the sum of its components ({', '.join(names)}) at {int(off.sum())} feasible points")


def _thermal(f, out, feasible):
    if "thermal" not in f or feasible is None:
        return
    t = f["thermal"]
    for part in ("winding", "magnet"):
        for q, units in THERMAL_FIELDS.items():
            name = f"{part}/{q}"
            if name not in t:
                out.append(f"/thermal/{name}: missing")
                continue
            ds = t[name]
            if ds.shape != feasible.shape:
                out.append(f"/thermal/{name}: shape {ds.shape} does not match the grid {feasible.shape}")
                continue
            if _units(ds) != units:
                out.append(f"/thermal/{name}: units {_units(ds)!r}, expected {units!r}")
            d = np.asarray(ds[()], float)
            bad = feasible & ~(np.isfinite(d) & (d > 0))
            if bad.any():
                out.append(f"/thermal/{name}: {int(bad.sum())} values not finite and positive at feasible points")


def _flux_map(f, out):
    """(1.2, optional) the flux-linkage tables: axes in A, psi_d and psi_q in Wb over them, finite."""
    if "flux_map" not in f:
        return
    g = f["flux_map"]
    i_d = _axis(out, g, "i_d", "A", "/flux_map", least=4)
    i_q = _axis(out, g, "i_q", "A", "/flux_map", least=4)
    if i_d is None or i_q is None:
        return
    for name in ("psi_d", "psi_q"):
        d = _table(out, g, name, "Wb", (i_d.size, i_q.size), "/flux_map")
        if d is not None and not np.all(np.isfinite(d)):
            out.append(f"/flux_map/{name}: {int(np.sum(~np.isfinite(d)))} non-finite values")


def problems(f: h5py.File) -> list[str]:
    """Every way the open file breaks the contract, one line each (empty: a valid file)."""
    out: list[str] = []
    try:
        _root(f, out)
        _envelope(f, out)
        feasible = _grid(f, out)
        _thermal(f, out, feasible)
        _flux_map(f, out)
    except (KeyError, ValueError, TypeError, OSError, RuntimeError) as e:  # a damaged file: h5py or numpy cannot read a part
        out.append(f"unreadable part ({' '.join(str(e).split())[:160]})")
    return out


def check_map_file(path) -> list[str]:
    """:func:`problems` of the file at ``path`` (a file that does not open is one problem)."""
    path = Path(path)
    if not path.is_file():
        return ["no such file" if not path.exists() else "not a file"]
    try:
        with h5py.File(path, "r") as f:
            return problems(f)
    except (OSError, RuntimeError) as e:
        return [f"not an HDF5 file ({' '.join(str(e).split())[:160]})"]
