"""Run the vehicle on driving cycles: resampling, the energy balance and the summaries.

``run_cycle`` is the one-call entry: a vehicle spec (or its plant and configurations), a
cycle name, and optional chaining of the cycle (seed 4.4 runs three in a row). Results come
back as a :class:`CycleRun` with the energy terms of every configuration, the balance
residual, the driver's tracking error and fuel per 100 km.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from p4base.cycles import DriveCycle, load_cycle
from .engine import GASOLINE_DENSITY
from .model import Configs, Plant, simulate

__all__ = ["SINKS", "SOURCES", "CycleRun", "energy_balance", "resample", "resample_grade", "run_cycle"]

SOURCES = ("engine_work", "engine_sync_work", "p4_mech", "p1f_mech", "standstill_hold")
SINKS = (
    "kinetic_vehicle", "kinetic_rotating", "road_load", "grade", "brake_front", "brake_rear", "gearbox_loss",
    "rear_path_loss", "belt_loss", "clutch_loss",
)  # fmt: skip


def resample(cycle: DriveCycle, dt: float, repeat: int = 1) -> tuple[np.ndarray, np.ndarray]:
    """Time and speed [m/s] of ``repeat`` chained cycles sampled every ``dt`` (linear)."""
    if repeat < 1:
        raise ValueError(f"repeat = {repeat}: must be >= 1")
    t0 = cycle.time - cycle.time[0]
    period = t0[-1]
    t = np.concatenate([t0[:-1] + r * period for r in range(repeat)] + [[repeat * period]])
    v = np.concatenate([cycle.speed[:-1]] * repeat + [cycle.speed[-1:]])  # DriveCycle speeds are m/s
    n = round(t[-1] / dt)
    grid = np.arange(n + 1) * dt
    return grid, np.interp(grid, t, v)


def resample_grade(cycle: DriveCycle, dt: float, repeat: int = 1) -> np.ndarray | None:
    """The cycle's grade tan(alpha) on the grid of :func:`resample` (linear), None if flat."""
    if cycle.grade is None:
        return None
    g = np.broadcast_to(np.asarray(cycle.grade, float), cycle.time.shape)
    t0 = cycle.time - cycle.time[0]
    period = t0[-1]
    t = np.concatenate([t0[:-1] + r * period for r in range(repeat)] + [[repeat * period]])
    gr = np.concatenate([g[:-1]] * repeat + [g[-1:]])
    grid = np.arange(round(t[-1] / dt) + 1) * dt
    return np.interp(grid, t, gr)


def energy_balance(energy: dict) -> np.ndarray:
    """Work put in minus energy stored and dissipated [J], per configuration (zero when the
    bookkeeping closes)."""
    return sum(energy[k] for k in SOURCES) - sum(energy[k] for k in SINKS)


@dataclass
class CycleRun:
    cycle: str
    repeat: int
    distance: np.ndarray  # m, driven (int V dt of the car, per configuration)
    energy: dict
    final: dict
    trace: dict
    dt: float
    duration: float  # s, of the whole run
    distance_reference: np.ndarray | None = None  # m, of the reference trace
    speed_max_map: float = float("inf")  # rad/s, the rear machine's map ends there

    @property
    def p4_overspeed_time(self) -> np.ndarray:
        """Time [s] moving with the rear machine past its map's speed, where it gives no torque."""
        return self.energy["p4_overspeed_time"]

    @property
    def warnings(self) -> list[str]:
        """What a reader of the results must know: the rear machine spun past its map."""
        out = []
        for k, t in enumerate(np.atleast_1d(self.p4_overspeed_time)):
            if t > 0:
                out.append(f"configuration {k}: the rear machine ran past its map ({self.speed_max_map * 30 / np.pi:.0f} rpm) "
                           f"for {t:.1f} s of {self.duration:.0f} s and gave no torque there (rear ratio too high for this map)")  # fmt: skip
        return out

    @property
    def balance_residual(self) -> np.ndarray:
        """Energy-balance residual as a fraction of the traction energy."""
        return np.abs(energy_balance(self.energy)) / np.maximum(self.energy["traction"], 1.0)

    @property
    def speed_error_rms(self) -> np.ndarray:
        """RMS of the driver's speed error [km/h] over the run."""
        return np.sqrt(self.energy["driver_sq_error"] / self.duration) * 3.6

    @property
    def speed_error_max(self) -> np.ndarray:
        return self.energy["driver_max_error"] * 3.6

    @property
    def fuel_l_per_100km(self) -> np.ndarray:
        """Fuel per 100 km of the distance driven."""
        return self.energy["fuel_mass"] / GASOLINE_DENSITY / (np.maximum(self.distance, 1e-9) / 1e5)


MAX_STEPS = 2e7
"""The longest run, in steps: 23 days of driving at the default 0.1 s, 320 MB of reference
speed and grade. A hostile cycle file or step would otherwise ask for tens of GiB."""


def run_cycle(plant: Plant, configs: Configs, cycle: str | DriveCycle, dt: float = 0.1, repeat: int = 1,
              record: bool = False, sample_every: int = 1) -> CycleRun:  # fmt: skip
    """Drive every configuration over ``cycle`` (``repeat`` times chained)."""
    cyc = cycle if isinstance(cycle, DriveCycle) else load_cycle(cycle)
    steps = (cyc.time[-1] - cyc.time[0]) * repeat / dt
    if not steps <= MAX_STEPS:
        raise ValueError(f"cycle {cyc.name}: {cyc.time[-1] - cyc.time[0]:g} s x {repeat} at a {dt:g} s step is {steps:.3g} steps; "
                         f"at most {MAX_STEPS:.0e} (a longer step, fewer repeats or a shorter cycle)")  # fmt: skip
    t, v = resample(cyc, dt, repeat)
    grade = resample_grade(cyc, dt, repeat)
    res = simulate(plant, configs, v, grade=grade, dt=dt, record=record, sample_every=sample_every)
    reference = np.full(len(configs.mass), np.trapezoid(v, t))
    return CycleRun(cyc.name, repeat, res.energy["distance"], res.energy, res.final, res.trace, dt, res.duration, reference,
                    float(plant.m_speed_max))  # fmt: skip
