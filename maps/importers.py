"""Build a map file from a third-party map in CSV (catalogue efficiency or loss maps).

Input: a long table over a regular (speed, torque) grid and a torque envelope:

    map CSV       speed_rpm | speed_rad_s, torque_Nm, and efficiency (0-1) | efficiency_percent
                  | loss_W, plus any columns of this project's own export (i_dc_A, p_copper_W...)
    envelope CSV  speed_rpm | speed_rad_s, torque_max_Nm, torque_min_Nm

Columns carry their unit in the name; an unknown unit or a missing column is an error that
names the column, a non-monotonic or irregular axis one that names the row. What the input
does not give (currents, voltages, loss split...) stays NaN and is listed in the file's
``/machine`` attribute ``missing_fields``: nothing is invented, with one exception said in the
file: an efficiency gives no loss where the shaft power is zero (zero torque, standstill), so
the loss there is interpolated (``_loss_at_zero_power``; attribute ``loss_at_zero_power``).
Losses and efficiency are converted into each other where one is given, and the DC current
follows from the power balance when a DC voltage is given.
"""

from __future__ import annotations

import csv
from pathlib import Path

import numpy as np

from .schema import efficiency as efficiency_of
from .schema import ENVELOPE_FIELDS, GRID_FIELDS, OperatingMaps

__all__ = ["ImportError_", "read_table", "import_csv_maps"]

RPM = np.pi / 30
MAX_CSV_BYTES = 100_000_000  # a 1000 x 1000 grid with twenty columns is about 200 MB of text; 100 MB is plenty


class ImportError_(ValueError):
    """A bad input file: the message names the file, the column and the row."""


def read_table(path) -> tuple[list[str], np.ndarray, list[int]]:
    """Columns, float data (NaN for empty cells) and the file line number of each row."""
    from p4base.specio import SpecError, read_limited

    path = Path(path)
    if not path.exists():
        raise ImportError_(f"{path}: no such file")
    try:
        text = read_limited(path, MAX_CSV_BYTES, "a CSV map").decode("utf-8-sig")
    except SpecError as e:
        raise ImportError_(str(e)) from None
    except UnicodeDecodeError as e:
        raise ImportError_(f"{path.name}: not UTF-8 text (byte {e.start}); save the CSV as UTF-8") from None
    rows, lines, header = [], [], None
    for lineno, raw in enumerate(csv.reader(text.splitlines()), start=1):
        if not raw or (raw[0].strip().startswith("#")):
            continue
        cells = [c.strip() for c in raw]
        if header is None:
            header = cells
            continue
        if len(cells) != len(header):
            raise ImportError_(f"{path.name}: row {lineno}: {len(cells)} cells, the header has {len(header)}")
        vals = []
        for col, c in zip(header, cells):
            if c == "":
                vals.append(np.nan)
                continue
            try:
                x = float(c)
            except ValueError:
                raise ImportError_(f"{path.name}: row {lineno}, column {col}: not a number: {c!r}") from None
            if not np.isfinite(x):
                raise ImportError_(f"{path.name}: row {lineno}, column {col}: {c!r} is not a finite number (leave the cell "
                                   "empty where there is no data)")  # fmt: skip
            vals.append(x)
        rows.append(vals)
        lines.append(lineno)
    if header is None or not rows:
        raise ImportError_(f"{path.name}: no header or no data rows")
    return header, np.array(rows, dtype=float), lines


def _speed(path, header, data, lines):
    if "speed_rad_s" in header:
        return data[:, header.index("speed_rad_s")]
    if "speed_rpm" in header:
        return data[:, header.index("speed_rpm")] * RPM
    bad = [h for h in header if h.startswith("speed")]
    if bad:
        raise ImportError_(f"{Path(path).name}: column {bad[0]}: unknown unit; allowed speed_rpm or speed_rad_s")
    raise ImportError_(f"{Path(path).name}: missing column speed_rpm (or speed_rad_s)")


def _column(path, header, data, name, allowed):
    if name in header:
        return data[:, header.index(name)]
    stem = name.rsplit("_", 1)[0]
    bad = [h for h in header if h.startswith(stem) and h not in allowed]
    if bad:
        raise ImportError_(f"{Path(path).name}: column {bad[0]}: unknown unit; allowed {', '.join(allowed)}")
    return None


def _axis(path, name, values, lines):
    d = np.diff(values)
    if np.any(d <= 0):
        k = int(np.argmax(d <= 0)) + 1
        raise ImportError_(f"{Path(path).name}: row {lines[k]}, column {name}: the axis must increase strictly "
                           f"({values[k - 1]:g} then {values[k]:g})")  # fmt: skip


def _loss_at_zero_power(loss, zero, torque):
    """Fill the loss where the shaft power is zero (zero torque, or standstill), which an
    efficiency cannot give: linear in torque between the neighbouring points of the same speed
    (held flat past the ends), and at a speed with no other point (standstill) the next speed's
    row. The machine's no-load loss and its standstill copper loss are what is estimated; the
    file's ``/machine`` attribute ``loss_at_zero_power`` says it was."""
    loss = loss.copy()
    filled = np.zeros(loss.shape[0], bool)
    for i in range(loss.shape[0]):
        known = np.isfinite(loss[i]) & ~zero[i]
        if known.any():
            loss[i, zero[i]] = np.interp(torque[zero[i]], torque[known], loss[i, known])
            filled[i] = True
    if filled.any():
        rows = np.flatnonzero(filled)
        for i in np.flatnonzero(~filled):
            j = rows[np.argmin(np.abs(rows - i))]
            loss[i, zero[i]] = np.interp(torque[zero[i]], torque[np.isfinite(loss[j])], loss[j, np.isfinite(loss[j])])
    return loss


def import_csv_maps(map_csv, envelope_csv, dc_voltage: float | None = None, name: str = "imported") -> OperatingMaps:
    """Maps from a third-party long table and envelope (see the module docstring)."""
    header, data, lines = read_table(map_csv)
    fname = Path(map_csv).name
    speed = _speed(map_csv, header, data, lines)
    torque = _column(map_csv, header, data, "torque_Nm", ["torque_Nm"])
    if torque is None:
        raise ImportError_(f"{fname}: missing column torque_Nm")
    # the long table must be a full grid: speed-major, torque increasing within each speed
    s_axis = np.unique(speed)
    t_axis = np.unique(torque)
    if len(speed) != len(s_axis) * len(t_axis):
        raise ImportError_(f"{fname}: {len(speed)} rows do not form a grid of {len(s_axis)} speeds x {len(t_axis)} torques")
    order = np.lexsort((torque, speed))
    if np.any(order != np.arange(len(speed))):
        k = int(np.argmax(order != np.arange(len(speed))))
        raise ImportError_(f"{fname}: row {lines[k]}: rows must run speed by speed with torque increasing "
                           f"(speed {speed[k]:g} rad/s, torque {torque[k]:g} N m out of order)")  # fmt: skip
    shape = (len(s_axis), len(t_axis))
    W, T = speed.reshape(shape), torque.reshape(shape)
    if not (np.allclose(W, W[:, :1]) and np.allclose(T, T[:1, :])):
        raise ImportError_(f"{fname}: the (speed, torque) pairs are not a regular grid")
    grid = {n: np.full(shape, np.nan) for n in GRID_FIELDS}
    given = []
    from .export import column_name

    for n, (u, _) in GRID_FIELDS.items():
        col = column_name(n, u)
        if col in header and n not in ("efficiency", "p_loss"):
            grid[n] = data[:, header.index(col)].reshape(shape)
            given.append(n)
    eff = _column(map_csv, header, data, "efficiency", ["efficiency", "efficiency_percent"])
    if eff is None and "efficiency_percent" in header:
        eff = data[:, header.index("efficiency_percent")] / 100
    loss = _column(map_csv, header, data, "loss_W", ["loss_W"])
    if loss is None and "p_loss_W" in header:
        loss = data[:, header.index("p_loss_W")]
    if eff is not None and np.nanmax(eff) > 1.0 + 1e-9:
        k = int(np.nanargmax(eff))
        if "efficiency" in header:
            raise ImportError_(f"{fname}: row {lines[k]}, column efficiency: {eff[k]:g} > 1; give a fraction (0-1) or name "
                               "the column efficiency_percent")  # fmt: skip
        raise ImportError_(f"{fname}: row {lines[k]}, column efficiency_percent: {100 * eff[k]:g} > 100; an efficiency "
                           "cannot exceed 100 %")  # fmt: skip
    p_mech = W * T
    interpolated = False
    if loss is not None:
        loss = loss.reshape(shape)
        if np.nanmin(loss) < 0:
            k = int(np.nanargmin(loss.ravel()))
            raise ImportError_(f"{fname}: row {lines[k]}, column loss_W: negative loss {loss.ravel()[k]:g}")
    elif eff is not None:
        e = eff.reshape(shape)
        if np.nanmin(e) <= 0:
            k = int(np.nanargmin(eff))
            raise ImportError_(f"{fname}: row {lines[k]}, column efficiency: {eff[k]:g}; an efficiency is above 0 "
                               "(give loss_W where the machine only dissipates)")  # fmt: skip
        with np.errstate(divide="ignore", invalid="ignore"):
            loss = np.where(p_mech > 0, p_mech * (1 / e - 1), np.where(p_mech < 0, -p_mech * (1 - e), np.nan))
        zero_power = (p_mech == 0) & np.isfinite(e)
        if zero_power.any():
            loss = _loss_at_zero_power(loss, zero_power, t_axis)
            e = np.where(zero_power, np.nan, e)  # not defined at zero shaft power (maps.schema.efficiency)
            eff = e.ravel()
            interpolated = True
    elif all(n in given for n in ("p_copper", "p_iron")):
        loss = grid["p_copper"] + grid["p_iron"]
    else:
        raise ImportError_(f"{fname}: missing column: give efficiency, efficiency_percent or loss_W")
    if "p_copper" not in given and "p_iron" not in given:
        grid["p_copper"] = np.full(shape, np.nan)  # the split is not known
    feasible = np.isfinite(loss) | (np.isfinite(eff.reshape(shape)) if eff is not None else False)
    if eff is not None:
        feasible = np.isfinite(loss)
    if "feasible" in header:
        feasible = data[:, header.index("feasible")].reshape(shape) > 0.5
    p_el = p_mech + loss
    grid["efficiency"] = efficiency_of(p_mech, p_el) if eff is None else np.where(feasible, eff.reshape(shape), np.nan)
    if "i_dc" not in given and dc_voltage is not None:
        grid["i_dc"] = p_el / dc_voltage
    grid["p_loss"] = np.where(feasible, loss, np.nan)
    missing = [n for n in GRID_FIELDS if n != "mode" and not np.isfinite(grid[n]).any()]
    # envelope
    eh, ed, el = read_table(envelope_csv)
    ename = Path(envelope_csv).name
    es = _speed(envelope_csv, eh, ed, el)
    _axis(envelope_csv, "speed", es, el)
    env = {n: np.full((1, len(es)), np.nan) for n in ENVELOPE_FIELDS}
    for n, (u, _) in ENVELOPE_FIELDS.items():
        col = column_name(n, u)
        if col in eh:
            env[n][0] = ed[:, eh.index(col)]
    for need in ("torque_max", "torque_min"):
        if not np.isfinite(env[need]).any():
            raise ImportError_(f"{ename}: missing column {column_name(need, 'N m')}")
    if not np.isfinite(env["power_max"]).any():
        env["power_max"][0] = env["torque_max"][0] * es
        env["power_min"][0] = env["torque_min"][0] * es
    env["mode"] = np.where(np.isfinite(env["mode"]), env["mode"], 0).astype(np.int8)
    env["mode_generating"] = np.where(np.isfinite(env["mode_generating"]), env["mode_generating"], 0).astype(np.int8)
    if "mode" in given:
        grid["mode"] = np.nan_to_num(grid["mode"]).astype(np.int8)
    else:
        grid["mode"] = np.zeros(shape, np.int8)  # 0: not known (see missing_fields)
        missing.append("mode")
    machine = {"source": f"imported from {fname} and {ename}", "name": name, "missing_fields": ",".join(sorted(set(missing)))}
    if interpolated:
        machine["loss_at_zero_power"] = "interpolated (an efficiency gives no loss at zero shaft power)"
    if dc_voltage is not None:
        machine["V_dc"] = float(dc_voltage)
    return OperatingMaps(
        speed=s_axis, torque=t_axis, grid=grid, feasible=feasible, envelope_speed=es, current_density=np.array([np.nan]),
        envelope=env, machine=machine, current_density_peak=float("nan"), current_density_continuous=float("nan"),
    )  # fmt: skip
