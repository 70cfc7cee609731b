"""The HDF5 map file: writer and the one reader (``docs/map-file.md``, the contract).

The file opens with h5py alone, with MATLAB's ``h5read`` and with
``xarray.open_dataset(path, engine="h5netcdf", group="grid")``: axes are HDF5 dimension
scales, every dataset has ``units`` and ``long_name``, infeasible points hold NaN.

:func:`read_map_file` returns a :class:`MotorMaps` whose methods are the interpolators the
vehicle model uses; nothing else in the project opens a map file.
"""

from __future__ import annotations

import contextlib
import hashlib
import io
from datetime import datetime, timezone
from pathlib import Path

import h5py
import numpy as np
from scipy.interpolate import RegularGridInterpolator

from p4base.atomic import atomic_path, write_bytes
from .schema import (
    ENVELOPE_FIELDS, GRID_FIELDS, LOSS_COMPONENTS, LOSS_COMPONENTS_1_0, SCHEMA, SCHEMA_VERSION, OperatingMaps, ThermalMaps,
)  # fmt: skip

# datasets schema 1.1 added: a 1.0 file is read without them (p_magnet: zero, the em limits: NaN);
# 1.2 added the /machine attribute ``model`` (a 1.0 or 1.1 file's is "dq_linear") and /flux_map
_NEW_IN_1_1 = {"p_magnet", "torque_em_max", "torque_em_min"}

__all__ = ["write_map_file", "read_map_file", "MotorMaps", "MapFileError", "grid_interpolator", "fill_along_torque", "h5_create"]


class MapFileError(ValueError):
    """A file that is not a map file of a schema this reader knows."""


def _dataset(group, name, data, units, long_name, dims=()):
    ds = group.create_dataset(name, data=data)
    ds.attrs["units"] = units
    ds.attrs["long_name"] = long_name
    for k, scale in enumerate(dims):
        ds.dims[k].attach_scale(scale)
    return ds


def _scale(group, name, data, units, long_name):
    ds = _dataset(group, name, np.asarray(data, dtype=float), units, long_name)
    ds.make_scale(name)
    return ds


def _attr(value):
    if isinstance(value, (bool, np.bool_)):
        return np.int8(value)
    return value


@contextlib.contextmanager
def h5_create(path: str | Path):
    """A new HDF5 file at ``path``, built in memory and written in one plain write when the
    block ends. The HDF5 library itself never writes to the disk: on a full disk or a file
    over its size limit it reports failures from its destructors, prints its error stack and
    can crash the interpreter at exit; here the write fails as the ``OSError`` it is."""
    buf = io.BytesIO()
    with h5py.File(buf, "w") as f:
        yield f
    write_bytes(path, buf.getbuffer())


def write_map_file(path, maps: OperatingMaps, spec_yaml: str = "", generator: str = "") -> Path:
    """Write ``maps`` to ``path`` (atomically: a temporary name, then a rename)."""
    path = Path(path)
    with atomic_path(path) as tmp:
        with h5_create(tmp) as f:
            f.attrs["schema"] = SCHEMA
            f.attrs["schema_version"] = SCHEMA_VERSION
            f.attrs["created"] = datetime.now(timezone.utc).isoformat(timespec="seconds")
            f.attrs["generator"] = generator
            f.attrs["spec_yaml"] = spec_yaml
            f.attrs["spec_sha256"] = hashlib.sha256(spec_yaml.encode()).hexdigest()
            m = f.create_group("machine")
            for k, v in maps.machine.items():
                if v is not None:
                    m.attrs[k] = _attr(v)
            e = f.create_group("envelope")
            e.attrs["current_density_peak"] = maps.current_density_peak
            e.attrs["current_density_continuous"] = maps.current_density_continuous
            e.attrs["current_density_units"] = "A/mm^2"
            es = _scale(e, "speed", maps.envelope_speed, "rad/s", "mechanical speed")
            ej = _scale(e, "current_density", maps.current_density, "A/mm^2", "current density, rms")
            for name, (units, long_name) in ENVELOPE_FIELDS.items():
                _dataset(e, name, maps.envelope[name], units, long_name, (ej, es))
            g = f.create_group("grid")
            gs = _scale(g, "speed", maps.speed, "rad/s", "mechanical speed")
            gt = _scale(g, "torque", maps.torque, "N m", "shaft torque, negative when generating")
            for name, (units, long_name) in GRID_FIELDS.items():
                ds = _dataset(g, name, maps.grid[name], units, long_name, (gs, gt))
                if name == "p_loss" and _sums_its_components(maps):
                    ds.attrs["components"] = np.array(LOSS_COMPONENTS, dtype=h5py.string_dtype())
            _dataset(g, "feasible", maps.feasible.astype(bool), "1", "operating point within the current and voltage limits", (gs, gt))
            if maps.thermal is not None:
                _write_thermal(f, maps.thermal, gs, gt)
            if maps.flux_map is not None:
                _write_flux_map(f, maps.flux_map)
    return path


def _write_flux_map(f, fm: dict):
    """(1.2) The flux-linkage tables the maps were solved from: psi_d, psi_q over (i_d, i_q)."""
    g = f.create_group("flux_map")
    g.attrs["source"] = str(fm.get("source", ""))
    sd = _scale(g, "i_d", fm["i_d"], "A", "d-axis current, peak (amplitude-invariant)")
    sq = _scale(g, "i_q", fm["i_q"], "A", "q-axis current, peak (amplitude-invariant)")
    _dataset(g, "psi_d", np.asarray(fm["psi_d"], float), "Wb", "d-axis flux linkage", (sd, sq))
    _dataset(g, "psi_q", np.asarray(fm["psi_q"], float), "Wb", "q-axis flux linkage", (sd, sq))


def _write_thermal(f, th: ThermalMaps, grid_speed, grid_torque):
    t = f.create_group("thermal")
    # its own copies of the axes, so that xarray opens /thermal on its own
    gs = _scale(t, "speed", grid_speed[()], "rad/s", "mechanical speed")
    _scale(t, "torque", grid_torque[()], "N m", "shaft torque, negative when generating")
    for k, v in th.attrs.items():
        t.attrs[k] = np.array(list(v), dtype=h5py.string_dtype()) if k == "loss_basis" else _attr(v)
    # the study points with their own dimension scales (no phony dimensions in xarray)
    pts = np.asarray(th.points, float)
    sp = _scale(t, "point", np.arange(pts.shape[0], dtype=float), "1", "study point index")
    sq = _scale(t, "quantity", np.arange(pts.shape[1], dtype=float), "1", "0: speed [rad/s], 1: torque [N m]")
    _dataset(t, "points", pts, "rad/s, N m", "study points simulated (speed, torque)", (sp, sq))
    for name, units, long_name in (
        ("continuous_torque_max", "N m", "largest motoring torque within the steady temperature limits"),
        ("continuous_torque_min", "N m", "largest generating torque within the steady temperature limits"),
        ("peak_hold_time", "s", "time the peak envelope can be held from the no-load state"),
    ):
        if getattr(th, name) is not None:
            _dataset(t, name, getattr(th, name), units, long_name, (gs,))
    for part in ("winding", "magnet"):
        sub = t.create_group(part)
        ss = _scale(sub, "speed", grid_speed[()], "rad/s", "mechanical speed")
        st = _scale(sub, "torque", grid_torque[()], "N m", "shaft torque, negative when generating")
        _dataset(sub, "K", getattr(th, f"{part}_K"), "K/W", f"{part}: steady rise per watt of total loss", (ss, st))
        _dataset(sub, "tau", getattr(th, f"{part}_tau"), "s", f"{part}: first-order time constant", (ss, st))


# --------------------------------------------------------------------------- reader


def fill_along_torque(table: np.ndarray) -> np.ndarray:
    """NaN replaced by the nearest finite value along the torque axis (rows with none: the
    nearest finite row), so that linear interpolation next to the envelope stays finite.
    The lookups mask what lies outside the envelope afterwards."""
    out = np.array(table, dtype=float)
    idx = np.arange(out.shape[1])
    for k in range(out.shape[0]):
        good = np.flatnonzero(np.isfinite(out[k]))
        if 0 < good.size < idx.size:
            pos = np.searchsorted(good, idx)
            left = good[np.clip(pos - 1, 0, good.size - 1)]
            right = good[np.clip(pos, 0, good.size - 1)]
            out[k] = out[k][np.where(np.abs(idx - left) <= np.abs(right - idx), left, right)]
    good_rows = np.flatnonzero(np.isfinite(out).all(axis=1))
    for k in np.flatnonzero(~np.isfinite(out).all(axis=1)):
        if good_rows.size:
            out[k] = out[good_rows[np.argmin(np.abs(good_rows - k))]]
    return out


def grid_interpolator(speed, torque, table, feasible=None, fill_value=np.nan) -> RegularGridInterpolator:
    """Bilinear interpolator of a (speed, torque) table, NaN (and points outside ``feasible``)
    filled along the torque axis first so that it stays finite next to the envelope."""
    data = np.asarray(table, float) if feasible is None else np.where(feasible, table, np.nan)
    return RegularGridInterpolator((speed, torque), fill_along_torque(data), bounds_error=False, fill_value=fill_value)


def _sums_its_components(maps: OperatingMaps) -> bool:
    """Whether every loss component is given wherever the total is (a designed machine; a
    catalogue import knows its total loss only, and its file then names no components)."""
    total = np.isfinite(maps.grid["p_loss"]) & maps.feasible
    return all(np.all(np.isfinite(maps.grid[c])[total]) for c in LOSS_COMPONENTS)


def _strings(value) -> tuple:
    """A list-of-names attribute (an HDF5 string array, or one string) as a tuple of str."""
    if value is None:
        return ()
    if isinstance(value, (str, bytes)):
        value = [value]
    return tuple(v.decode() if isinstance(v, bytes) else str(v) for v in np.atleast_1d(value))


class MotorMaps:
    """A map file in memory, with interpolators. All inputs and outputs SI (current
    density in A/mm^2)."""

    def __init__(self, path):
        self.path = Path(path)
        try:
            self._read()
        except MapFileError:
            raise
        except (KeyError, ValueError, TypeError, OSError, RuntimeError) as e:  # a part h5py or numpy cannot read
            raise MapFileError(f"{self.path}: unreadable ({' '.join(str(e).split())[:160]})") from None
        self._k_peak = 0 if not np.isfinite(self.current_density_peak) else int(np.argmin(np.abs(self.current_density - self.current_density_peak)))
        self._interp = {}
        self._inverse = None

    def _read(self):
        from .validate import problems

        try:
            handle = h5py.File(self.path, "r")
        except OSError as e:
            first = " ".join(str(e).split())[:200]  # h5py's messages run over several lines
            raise MapFileError(f"{self.path}: not an HDF5 file ({first})") from None
        with handle as f:
            schema = f.attrs.get("schema")
            version = str(f.attrs.get("schema_version", ""))
            if schema != SCHEMA or version.split(".")[0] != SCHEMA_VERSION.split(".")[0]:  # 1.x: 1.0 and 1.1
                raise MapFileError(f"{self.path}: schema {schema!r} version {version!r}; this reader reads {SCHEMA} {SCHEMA_VERSION}")
            found = problems(f)
            if found:
                more = f" (and {len(found) - 1} more: motor-maps check {self.path} lists them)" if len(found) > 1 else ""
                raise MapFileError(f"{self.path}: {found[0]}{more}")
            self.attrs = {k: f.attrs[k] for k in f.attrs}
            self.machine = {k: f["machine"].attrs[k] for k in f["machine"].attrs}
            e, g = f["envelope"], f["grid"]
            self.envelope_speed = e["speed"][()]
            self.current_density = e["current_density"][()]
            self.current_density_peak = float(e.attrs["current_density_peak"])
            self.current_density_continuous = float(e.attrs["current_density_continuous"])
            self.schema_version = version
            env_shape = (len(e["current_density"]), len(e["speed"]))
            self.envelope = {name: e[name][()] if name in e else np.full(env_shape, np.nan) for name in ENVELOPE_FIELDS}
            self.speed = g["speed"][()]
            self.torque = g["torque"][()]
            shape = (len(g["speed"]), len(g["torque"]))
            self.grid = {name: g[name][()] if name in g else np.full(shape, np.nan) for name in GRID_FIELDS}
            self.feasible = g["feasible"][()].astype(bool)
            if "p_magnet" not in g:  # a 1.0 file: no magnet loss in its p_loss, i_dc and efficiency
                self.grid["p_magnet"] = np.where(self.feasible, 0.0, np.nan)
            self.loss_components = _strings(g["p_loss"].attrs.get("components")) if "p_loss" in g else ()
            if not self.loss_components and version.startswith("1.0"):
                self.loss_components = LOSS_COMPONENTS_1_0  # what a 1.0 file's p_loss held
            # (a 1.1 file without components, a catalogue import, knows its total loss only)
            self.flux_map = None
            if "flux_map" in f:  # 1.2: the tables a flux-map machine's maps were solved from
                fm = f["flux_map"]
                self.flux_map = {k: fm[k][()] for k in ("i_d", "i_q", "psi_d", "psi_q")}
                self.flux_map["source"] = str(fm.attrs.get("source", ""))
            self.thermal = None
            if "thermal" in f:
                t = f["thermal"]
                self.thermal = ThermalMaps(
                    points=t["points"][()],
                    winding_K=t["winding/K"][()], winding_tau=t["winding/tau"][()],
                    magnet_K=t["magnet/K"][()], magnet_tau=t["magnet/tau"][()],
                    attrs={k: (_strings(t.attrs[k]) if k == "loss_basis" else t.attrs[k]) for k in t.attrs},
                    **{k: t[k][()] for k in ("continuous_torque_max", "continuous_torque_min", "peak_hold_time") if k in t},
                )  # fmt: skip

    @property
    def model(self) -> str:
        """Which machine model the maps were solved with: "dq_linear" (constant L_d, L_q, psi_m;
        every file before 1.2) or "flux_map" (flux-linkage tables, in ``self.flux_map``)."""
        return str(self.machine.get("model", "dq_linear"))

    # ---- data as OperatingMaps (for round trips and exports)
    def to_operating_maps(self) -> OperatingMaps:
        return OperatingMaps(
            speed=self.speed, torque=self.torque, grid=dict(self.grid), feasible=self.feasible,
            envelope_speed=self.envelope_speed, current_density=self.current_density, envelope=dict(self.envelope),
            machine=dict(self.machine), current_density_peak=self.current_density_peak,
            current_density_continuous=self.current_density_continuous, thermal=self.thermal, flux_map=self.flux_map,
        )  # fmt: skip

    # ---- torque limits
    def _limit(self, name, speed, current_density):
        speed = np.asarray(speed, dtype=float)
        table = np.nan_to_num(self.envelope[name], nan=0.0)  # beyond the maximum speed: no torque
        if current_density is None:
            out = np.interp(speed, self.envelope_speed, table[self._k_peak])
        else:
            f = RegularGridInterpolator((self.current_density, self.envelope_speed), table, bounds_error=False, fill_value=None)
            J = np.clip(np.asarray(current_density, float), self.current_density[0], self.current_density[-1])
            out = f(np.stack(np.broadcast_arrays(J, speed), axis=-1))
        return np.where((speed < 0) | (speed > self.envelope_speed[-1] * (1 + 1e-12)), np.nan, out)

    def torque_max(self, speed, current_density=None):
        """Largest motoring shaft torque [N m] at ``speed`` [rad/s] (peak rating by default)."""
        return self._limit("torque_max", speed, current_density)

    def torque_min(self, speed, current_density=None):
        """Largest generating shaft torque [N m] (negative)."""
        return self._limit("torque_min", speed, current_density)

    # ---- tables over (speed, torque)
    def _table(self, name):
        if name not in self._interp:
            data = self.grid["p_loss"] if name == "losses" else self.grid[name]
            self._interp[name] = grid_interpolator(self.speed, self.torque, data)
        return self._interp[name]

    def _lookup(self, name, speed, torque):
        speed, torque = np.broadcast_arrays(np.asarray(speed, float), np.asarray(torque, float))
        out = self._table(name)(np.stack([speed, torque], axis=-1)).reshape(speed.shape)
        tol = 1e-9 * max(abs(self.torque[0]), abs(self.torque[-1]))
        inside = (torque <= self.torque_max(speed) + tol) & (torque >= self.torque_min(speed) - tol)
        return np.where(inside, out, np.nan)

    def i_dc(self, speed, torque):
        """DC-link current [A] (positive discharging); NaN outside the peak envelope."""
        return self._lookup("i_dc", speed, torque)

    def losses(self, speed, torque):
        """Total loss [W], the file's ``p_loss`` (copper + iron + magnet in a 1.1 file; the
        components are in ``loss_components``)."""
        return self._lookup("losses", speed, torque)

    def p_magnet(self, speed, torque):
        return self._lookup("p_magnet", speed, torque)

    @property
    def thermal_loss_basis(self) -> tuple:
        """The loss datasets whose sum the thermal K multiplies (``/thermal`` ``loss_basis``;
        a 1.0 file: copper + iron, what its p_loss held)."""
        if self.thermal is None:
            return ()
        return tuple(self.thermal.attrs.get("loss_basis", ())) or LOSS_COMPONENTS_1_0

    def thermal_loss_grid(self) -> np.ndarray:
        """The (n_speed, n_torque) loss the thermal K multiplies [W] (NaN outside the machine)."""
        basis = self.thermal_loss_basis or self.loss_components or ("p_loss",)  # an import: its total
        return sum(np.where(self.feasible, self.grid[name], np.nan) for name in basis)

    def p_copper(self, speed, torque):
        return self._lookup("p_copper", speed, torque)

    def p_iron(self, speed, torque):
        return self._lookup("p_iron", speed, torque)

    def efficiency(self, speed, torque):
        return self._lookup("efficiency", speed, torque)

    def phase_current_rms(self, speed, torque):
        return self._lookup("i_phase_rms", speed, torque)

    # ---- the inverse DC-current map (seed 4.3.1)
    def _inverse_tables(self, n_levels=1025):
        i_dc = np.where(self.feasible, self.grid["i_dc"], np.nan)
        tol = 1e-9 * np.max(np.abs(self.torque))
        pos = self.torque >= -tol
        neg = self.torque <= tol
        top = np.nanmax(i_dc[:, pos])
        bottom = np.nanmin(i_dc[:, neg])
        up = np.linspace(0.0, top, n_levels)
        down = np.linspace(bottom, 0.0, n_levels)
        t_up = np.zeros((len(self.speed), n_levels))
        t_down = np.zeros((len(self.speed), n_levels))
        t_max = np.nan_to_num(self.torque_max(self.speed))
        t_min = np.nan_to_num(self.torque_min(self.speed))
        for k in range(len(self.speed)):
            # motoring: torque rising from 0 up to the envelope; the running maximum of i_dc
            # makes the bound monotone; above the DC current at the envelope: the envelope
            t_up[k] = self._inverse_row(self.torque[pos], i_dc[k, pos], up, t_max[k])
            # generating: torque falling from 0 (levels and currents negated to rise)
            t_down[k] = -self._inverse_row(-self.torque[neg][::-1], -i_dc[k, neg][::-1], -down, -t_min[k])
        self._inverse = (
            RegularGridInterpolator((self.speed, up), t_up, bounds_error=False, fill_value=None),
            RegularGridInterpolator((self.speed, down), t_down, bounds_error=False, fill_value=None),
            top,
            bottom,
        )

    @staticmethod
    def _inverse_row(torque, current, levels, t_limit):
        """Largest torque in [0, t_limit] whose current (rising with torque) stays <= level.

        The curve is extended from the last feasible grid torque to the envelope t_limit by
        linear extrapolation of the current, so that levels the envelope allows give it."""
        ok = np.isfinite(current)
        if ok.sum() < 2 or t_limit <= 0:
            return np.zeros_like(levels)
        tq, cur = torque[ok], np.maximum.accumulate(current[ok])
        if t_limit > tq[-1]:
            slope = (cur[-1] - cur[-2]) / (tq[-1] - tq[-2])
            tq, cur = np.r_[tq, t_limit], np.r_[cur, cur[-1] + max(slope, 0.0) * (t_limit - tq[-1])]
        return np.where(levels >= cur[0], np.interp(levels, cur, tq), 0.0)

    def max_torque_for_dc_current(self, speed, i_dc_max):
        """Largest motoring torque [N m] whose DC current does not exceed ``i_dc_max`` [A] > 0
        (the inverted DC-current map of seed eq 4.5), never above the envelope."""
        if self._inverse is None:
            self._inverse_tables()
        f_up, _, top, _ = self._inverse
        speed, lim = np.broadcast_arrays(np.asarray(speed, float), np.asarray(i_dc_max, float))
        t = f_up(np.stack([speed, np.clip(lim, 0.0, top)], axis=-1)).reshape(speed.shape)
        env = self.torque_max(speed)
        at_env = self.i_dc(speed, env * (1 - 1e-9))  # the limit does not bind: the envelope
        return np.where(lim <= 0, 0.0, np.where(lim >= at_env, env, np.minimum(t, env)))

    def min_torque_for_dc_current(self, speed, i_dc_min):
        """Most negative (generating) torque [N m] such that every torque between it and zero
        keeps the DC current at or above ``i_dc_min`` [A] < 0 (the battery's charge-current
        limit)."""
        if self._inverse is None:
            self._inverse_tables()
        _, f_down, _, bottom = self._inverse
        speed, lim = np.broadcast_arrays(np.asarray(speed, float), np.asarray(i_dc_min, float))
        t = f_down(np.stack([speed, np.clip(lim, bottom, 0.0)], axis=-1)).reshape(speed.shape)
        # i_dc need not fall monotonically with the braking torque (at low speed the copper
        # loss wins): the bound is the first crossing from zero torque (running minimum), so
        # every torque between it and zero meets the limit; no shortcut to the envelope here
        env = self.torque_min(speed)
        return np.where(lim >= 0, 0.0, np.where(lim <= bottom, env, np.maximum(t, env)))  # below every current: no limit

    # ---- plain tables for compiled consumers (the vehicle kernels)
    def lookup_tables(self, n_levels: int = 257) -> dict:
        """The maps as plain float arrays on the regular (speed, torque) grid, for consumers
        that interpolate in compiled loops (``vehicle.model``): NaN outside the machine
        filled along the torque axis as in :func:`grid_interpolator`, peak torque limits on
        the grid's speeds (zero beyond the maximum speed), the inverse DC-current tables of
        seed eq 4.5 on ``n_levels`` regular current levels, and K/tau where the file has
        them (NaN otherwise). Axes are checked to be regular."""
        v_dc = self.machine.get("V_dc")
        if v_dc is None or not np.isfinite(float(v_dc)) or not np.isfinite(self.grid["i_dc"][self.feasible]).any():
            raise MapFileError(f"{self.path}: no DC link voltage or DC current: the car needs both "
                               "(a catalogue map: import it with --dc-voltage)")  # fmt: skip
        for name, axis in (("speed", self.speed), ("torque", self.torque)):
            step = np.diff(axis)
            if len(axis) < 2 or not np.allclose(step, step[0], rtol=1e-9, atol=0):
                raise MapFileError(f"{self.path}: /grid/{name} is not a regular axis; resample the map first")
        if self._inverse is None:
            self._inverse_tables()
        levels_up = np.linspace(0.0, self._inverse[2], n_levels)
        levels_down = np.linspace(self._inverse[3], 0.0, n_levels)
        W, U = np.meshgrid(self.speed, levels_up, indexing="ij")
        _, D = np.meshgrid(self.speed, levels_down, indexing="ij")
        t_up = np.nan_to_num(self.max_torque_for_dc_current(W, U))
        t_down = np.nan_to_num(self.min_torque_for_dc_current(W, D))
        filled = {k: fill_along_torque(np.where(self.feasible, self.grid[k], np.nan)) for k in ("i_dc", "p_loss")}
        filled["p_thermal"] = fill_along_torque(self.thermal_loss_grid())
        thermal = {}
        for part in ("winding", "magnet"):
            for q in ("K", "tau"):
                table = getattr(self.thermal, f"{part}_{q}") if self.thermal is not None else np.full(self.feasible.shape, np.nan)
                thermal[f"{part}_{q}"] = fill_along_torque(np.asarray(table, float))
        return {
            "speed": self.speed.astype(float), "torque": self.torque.astype(float),
            "i_dc": np.nan_to_num(filled["i_dc"]), "p_loss": np.nan_to_num(filled["p_loss"]),
            "p_thermal": np.nan_to_num(filled["p_thermal"]),  # what the K/tau tables multiply (loss_basis)
            "torque_max": np.nan_to_num(self.torque_max(self.speed)), "torque_min": np.nan_to_num(self.torque_min(self.speed)),
            "dc_levels_up": levels_up, "torque_for_dc_up": t_up, "dc_levels_down": levels_down, "torque_for_dc_down": t_down,
            "V_dc": float(self.machine["V_dc"]), "inertia": float(self.machine.get("inertia", 0.0)),
            **thermal,
        }  # fmt: skip

    # ---- thermal
    def thermal_K_tau(self, part, speed, torque):
        """First-order thermal gain K [K/W] and time constant tau [s] of ``part``
        ('winding' or 'magnet') at (speed, torque)."""
        if self.thermal is None:
            raise MapFileError(f"{self.path}: no /thermal group (the thermal stage was not run)")
        out = []
        for q in ("K", "tau"):
            key = f"{part}_{q}"
            if key not in self._interp:
                self._interp[key] = grid_interpolator(self.speed, self.torque, getattr(self.thermal, key), fill_value=None)
            speed_, torque_ = np.broadcast_arrays(np.asarray(speed, float), np.asarray(torque, float))
            out.append(self._interp[key](np.stack([speed_, torque_], axis=-1)).reshape(speed_.shape))
        return tuple(out)


def read_map_file(path) -> MotorMaps:
    """Open a map file; raise :class:`MapFileError` if it is not one."""
    path = Path(path)
    if not path.exists():
        raise MapFileError(f"{path}: no such file")
    if not path.is_file():
        raise MapFileError(f"{path}: not a file (a map file is an HDF5 file, e.g. out/seed_48V/maps.h5)")
    try:
        return MotorMaps(path)
    except OSError as e:
        first = " ".join(str(e).split())[:200]  # h5py's messages run over several lines
        raise MapFileError(f"{path}: not an HDF5 file ({first})") from None
