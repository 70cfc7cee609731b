"""Standard driving cycles, vendored with their provenance (see ``data/PROVENANCE.md``).

Every trace is a 1 Hz speed profile. Composite cycles are built from their parts:

* ``ftp75``: UDDS followed by the first 505 s of UDDS again (the 600 s hot soak between
  them is not driven), 1874 s and 17.77 km as in seed Table 3.1.
* ``artemis``: Artemis urban followed by Artemis rural, the seed's "Artemis" row of
  Table 3.1 (no motorway part). Joined at standstill: 2074 s, where the seed lists 2076
  (it appears to count samples, 994 + 1082); distance and speeds are the same.

This module is a leaf: it imports nothing from the rest of the project, so both the motor
side (requirements, seed 3.2) and the vehicle side can use it.
"""

from __future__ import annotations

import csv
from dataclasses import dataclass, field
from importlib import resources
from pathlib import Path

import numpy as np

__all__ = ["CycleStatistics", "DriveCycle", "available_cycles", "cycle_statistics", "load_cycle"]

_FILES = {
    "nedc": "nedc.csv",
    "wltc_class3b": "wltc_class3b.csv",
    "wltc_seed_variant": "wltc_seed_variant.csv",
    "udds": "udds.csv",
    "hwfet": "hwfet.csv",
    "us06": "us06.csv",
    "artemis_urban": "artemis_urban.csv",
    "artemis_rural": "artemis_rural.csv",
    "artemis_motorway130": "artemis_motorway130.csv",
    "artemis_motorway150": "artemis_motorway150.csv",
}
_COMPOSITES = {
    # name: list of (part, first sample, last sample inclusive or None)
    "ftp75": [("udds", 0, None), ("udds", 0, 505)],
    "artemis": [("artemis_urban", 0, None), ("artemis_rural", 0, None)],
}


@dataclass(frozen=True)
class DriveCycle:
    """A speed trace.

    Attributes
    ----------
    name : str
    time : ndarray   Time [s], strictly increasing.
    speed : ndarray  Vehicle speed [m/s], non-negative.
    source : str     Where the trace comes from.
    grade : ndarray or None  Road grade tan(alpha) [-] at each sample, positive uphill (None: flat).
    """

    name: str
    time: np.ndarray
    speed: np.ndarray
    source: str = ""
    grade: np.ndarray | None = field(default=None)

    @property
    def duration(self) -> float:
        """Duration [s]."""
        return float(self.time[-1] - self.time[0])

    @property
    def distance(self) -> float:
        """Distance [m] by the trapezoidal rule."""
        return float(np.trapezoid(self.speed, self.time))


@dataclass(frozen=True)
class CycleStatistics:
    """The statistics of seed Table 3.1 (SI units)."""

    duration: float  # s
    distance: float  # m
    mean_speed: float  # m/s, distance / duration
    max_speed: float  # m/s
    min_acceleration: float  # m/s^2, first difference
    max_acceleration: float  # m/s^2, first difference


def available_cycles() -> list[str]:
    """Names accepted by :func:`load_cycle`."""
    return sorted([*_FILES, *_COMPOSITES])


MAX_DURATION = 86400.0
"""The longest cycle a CSV may give [s]: a day of driving (the standard cycles last 20-40 min)."""
MAX_SPEED_KMH = 500.0
"""The fastest speed a cycle may ask for [km/h]; no road car reaches it."""
MAX_CSV_BYTES = 50_000_000
"""The largest cycle file: a day at 10 Hz is about 20 MB."""


def _read_csv(text: str, where: str) -> tuple[np.ndarray, np.ndarray, str, np.ndarray | None]:
    comments = []
    rows = []
    header_seen = False
    for lineno, line in enumerate(text.splitlines(), start=1):
        s = line.strip()
        if not s:
            continue
        if s.startswith("#"):
            comments.append(s.lstrip("# ").strip())
            continue
        if not header_seen:
            cols = [c.strip() for c in next(csv.reader([s]))]
            if cols not in (["time_s", "speed_kmh"], ["time_s", "speed_kmh", "grade_percent"]):
                raise ValueError(
                    f"{where}: line {lineno}: header is {cols}, expected ['time_s', 'speed_kmh'] "
                    "or ['time_s', 'speed_kmh', 'grade_percent']"
                )
            n_cols = len(cols)
            header_seen = True
            continue
        parts = next(csv.reader([s]))
        if len(parts) != n_cols:
            raise ValueError(f"{where}: line {lineno}: expected {n_cols} columns, got {len(parts)}")
        try:
            rows.append(tuple(float(x) for x in parts))
        except ValueError:
            raise ValueError(f"{where}: line {lineno}: not a number: {s!r}") from None
    if len(rows) < 2:
        raise ValueError(f"{where}: fewer than two samples")
    data = np.array(rows)
    t, v = data[:, 0], data[:, 1] / 3.6
    grade = data[:, 2] / 100 if data.shape[1] == 3 else None
    if grade is not None and (not np.all(np.isfinite(grade)) or np.any(np.abs(grade) > 0.5)):
        i = int(np.argmax(~np.isfinite(grade) | (np.abs(grade) > 0.5)))
        raise ValueError(f"{where}: grade_percent must be finite and within +-50; row {i + 1} has {data[i, 2]}")
    if not np.all(np.isfinite(t)) or t[-1] - t[0] > MAX_DURATION:
        i = int(np.argmax(~np.isfinite(t))) if not np.all(np.isfinite(t)) else len(t) - 1
        raise ValueError(f"{where}: time_s must be finite and span at most {MAX_DURATION:g} s (a day); row {i + 1} has {t[i]}")
    if np.any(np.diff(t) <= 0):
        i = int(np.argmax(np.diff(t) <= 0)) + 1
        raise ValueError(f"{where}: time_s must increase strictly; row {i + 1} has {t[i]}")
    if np.any(v < 0) or not np.all(np.isfinite(v)) or np.any(v > MAX_SPEED_KMH / 3.6):
        i = int(np.argmax((v < 0) | ~np.isfinite(v) | (v > MAX_SPEED_KMH / 3.6)))
        raise ValueError(f"{where}: speed_kmh must be finite, 0 to {MAX_SPEED_KMH:g}; row {i + 1} has {data[i, 1]}")
    return t, v, comments[0] if comments else "", grade


def _load_file(name: str) -> DriveCycle:
    text = resources.files(__package__).joinpath("data", _FILES[name]).read_text()
    t, v, source, grade = _read_csv(text, _FILES[name])
    return DriveCycle(name, t, v, source, grade)


def load_cycle(name_or_path: str | Path) -> DriveCycle:
    """Load a vendored cycle by name, or a user cycle from a CSV file.

    A user CSV has the header ``time_s,speed_kmh`` (or ``time_s,speed_kmh,grade_percent``:
    the road grade, 100 tan(alpha), positive uphill) and optional ``#`` comment lines (the
    first one is kept as the source).
    """
    key = str(name_or_path)
    if key in _FILES:
        return _load_file(key)
    if key in _COMPOSITES:
        times, speeds, sources = [], [], []
        t_end = None
        for part, first, last in _COMPOSITES[key]:
            c = _load_file(part)
            sl = slice(first, None if last is None else last + 1)
            t, v = c.time[sl] - c.time[first], c.speed[sl]
            if t_end is not None:
                # parts are joined at standstill: the next part's first sample (at rest)
                # is the previous part's last one
                if v[0] != 0.0 or speeds[-1][-1] != 0.0:
                    raise ValueError(f"{key}: parts must meet at standstill")
                t, v = t[1:] + t_end, v[1:]
            times.append(t)
            speeds.append(v)
            sources.append(c.source)
            t_end = t[-1]
        src = "composite of: " + " | ".join(dict.fromkeys(sources))
        return DriveCycle(key, np.concatenate(times), np.concatenate(speeds), src)
    path = Path(key)
    if path.suffix.lower() == ".csv" and path.exists():
        from p4base.specio import SpecError, read_limited

        try:
            raw = read_limited(path, MAX_CSV_BYTES, "a cycle file")
            text = raw.decode("utf-8-sig")
        except SpecError as e:
            raise ValueError(str(e)) from None
        except UnicodeDecodeError as e:
            raise ValueError(f"{path}: a cycle file is not UTF-8 text (byte {e.start})") from None
        t, v, source, grade = _read_csv(text, str(path))
        return DriveCycle(path.stem, t, v, source or str(path), grade)
    raise ValueError(
        f"cycle {key!r} is neither a known cycle ({', '.join(available_cycles())}) "
        "nor an existing .csv file"
    )


def cycle_statistics(cycle: DriveCycle) -> CycleStatistics:
    """Statistics of seed Table 3.1: distance by the trapezoidal rule, acceleration by first
    difference of the 1 Hz trace."""
    a = np.diff(cycle.speed) / np.diff(cycle.time)
    return CycleStatistics(
        duration=cycle.duration,
        distance=cycle.distance,
        mean_speed=cycle.distance / cycle.duration,
        max_speed=float(cycle.speed.max()),
        min_acceleration=float(a.min()),
        max_acceleration=float(a.max()),
    )
