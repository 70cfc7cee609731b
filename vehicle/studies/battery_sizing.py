"""Battery sizing of the P4 mild hybrid: the four methods of seed section 4.4.

1. **Maximum recoverable energy** of each cycle (eqs 4.14-4.20, Fig 4.5): point-mass energy
   balance split into acceleration (+) and deceleration (-) phases, each time step by the
   sign of its kinetic-energy change; E_reg,pot = E_kin+ - E_res-, and the capacity Q =
   E_reg,pot / (3.6 V_DC) [Ah, kJ] that would store it all (none where E_reg,pot <= 0);
   beside it the braking energy at the tyres, the bound of what method 2 can recover.
2. **Capacity sweep with every e-powertrain limit** (Figs 4.6-4.8): Simple Hybrid without a
   speed limit on electric traction (electric until a limit acts), three chained cycles,
   results of the last minus the previous one: recovered and consumed energy of the cells
   (V_oc times the charge of eq 4.2, so that Delta E = 0 is Delta SoC = 0 up to the
   variation of V_oc; at the terminals the resistance losses, about 7 % of the throughput of
   a 5-string pack at 600 A, would make an energy balance a net discharge), the exploited
   capacity Q_act, fuel against the conventional car.
3. **V_max,PE x capacity x SoC0** (Figs 4.10-4.12): the same with electric traction only
   below V_max,PE, three chained cycles from SoC0 and their energies per cycle (SoC0 must
   matter, so no "last minus previous" here); a run whose SoC falls to the start of the
   traction derating (30 %) is dropped, as the seed drops runs that reach the minimum SoC
   (V_max,PE is then no longer guaranteed).
4. **Equilibrium points** p* = (Q*, SoC0*, V*) where recovered = consumed energy (Delta E =
   0), found by linear interpolation in V_max,PE between the sweep's speeds (Figs
   4.13-4.15), and the cycle x speed matrix of Delta SoC (eq 4.23).

Everything runs through :func:`vehicle.sweep.run_sweep` (local cores or a Dask cluster).
"""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from p4base.cycles import DriveCycle, load_cycle
from ..parameter_sets import CELL_4AH4_NMC
from ..run import resample
from ..spec import VehicleSpec, build_configs, build_plant
from ..sweep import concat_configs, run_sweep

__all__ = [
    "SIZING_CYCLES",
    "CapacitySweep",
    "SpeedSweep",
    "capacity_sweep",
    "delta_soc_matrix",
    "equilibrium_points",
    "nominal_voltage",
    "recoverable_energy",
    "save_sweep",
    "soc_corrected_fuel",
    "speed_sweep",
]  # fmt: skip

SIZING_CYCLES = ("nedc", "ftp75", "wltc_class3b", "artemis")  # seed 4.4, in rising severity
STRINGS = np.arange(1, 11)  # 4.4 ... 44 Ah (seed: 4.4 Ah steps)
SOC0 = (0.4, 0.5, 0.6, 0.7)  # seed 4.4.3
SPEEDS_KMH = tuple(range(20, 41))  # seed: 20-40 km/h
SOC_DROP = 0.30  # a run whose SoC reaches the start of the traction derating is dropped (see module doc)


def nominal_voltage(cell=CELL_4AH4_NMC) -> float:
    """Pack voltage at 50 % SoC, the V_DC of eq 4.20."""
    return float(np.interp(0.5, cell.soc, cell.voc) * cell.n_series)


# ------------------------------------------------------------------ method 1
def _trace(cycle, dt):
    """The resampled trace of a cycle name, a CSV path or a :class:`DriveCycle` (flat road)."""
    cyc = cycle if isinstance(cycle, DriveCycle) else load_cycle(cycle)
    grade = getattr(cyc, "grade", None)
    if grade is not None and np.any(np.asarray(grade) != 0):
        raise ValueError(f"cycle {cyc.name!r} has a road grade: method 1 (seed eqs 4.14-4.20) is computed here on a flat road")
    return resample(cyc, dt)


def recoverable_energy(spec: VehicleSpec, cycle: str | Path | DriveCycle, dt: float = 0.1) -> dict:
    """Seed eqs 4.14-4.20 on the cycle's trace (point mass of ``spec.chassis.mass`` on a flat
    road, no powertrain losses) [J, Ah].

    Each time step of the resampled trace (linear between its samples, so the acceleration is
    constant within a step) is an acceleration phase (+) if the kinetic energy rises over it
    (v_k+1^2 > v_k^2), a deceleration phase (-) if it falls, and neither (flat cruise,
    standstill) if it stays equal to rounding (a few ulps); every energy is the exact integral
    over its steps (Simpson's rule is exact for F_res(v) v, a cubic in t within a step). (A
    classification of samples by the sign of ``np.gradient(v, t)`` would book about half of
    the resistance of exactly flat cruise as decelerating: its float noise there is of order
    1e-15 m/s^2, of either sign.)

    Keys: ``kin_plus``, ``kin_minus`` (E_kin+/-), ``res_plus``, ``res_minus`` (E_res+/-),
    ``res_cruise`` (resistance work of the flat steps), ``pwt_plus`` (eq 4.16), ``reg_pot``
    (eq 4.17), the shares of eqs 4.18-4.19, ``capacity_Ah`` (eq 4.20), ``braking``
    (int max(-(M a + F_res) V, 0) dt: what brakes at the tyres must absorb, the upper bound of
    what a car driving this trace can recover), ``traction_minus`` (int max((M a + F_res) V, 0)
    dt over the deceleration steps: the traction the gentle parts of the decelerations need)
    and ``capacity_braking_Ah``.

    On a trace that starts and ends at the same speed E_reg,pot = braking - traction_minus:
    eq 4.17 nets the braking of the decelerations against the traction of their coasting
    parts. Where that traction is larger E_reg,pot < 0, and eq 4.20 gives no size: then
    ``gives_size`` is False and ``capacity_Ah`` is NaN (the report says why)."""
    ch = spec.chassis
    M = ch.mass
    t, v = _trace(cycle, dt)
    h, v0, v1 = np.diff(t), v[:-1], v[1:]

    def p_res(u):  # resistance power F_res(u) u [W], flat road (eq 4.14 without F_grade)
        return ch.road_load(u) * u

    dv2 = v1 * v1 - v0 * v0
    flat = np.abs(dv2) <= 8 * np.finfo(float).eps * np.maximum(v0 * v0, v1 * v1)
    acc, dec = (dv2 > 0) & ~flat, (dv2 < 0) & ~flat
    kin = 0.5 * M * dv2  # exact: the kinetic-energy change of the step
    res = h / 6 * (p_res(v0) + 4 * p_res(0.5 * (v0 + v1)) + p_res(v1))
    # decelerating steps: the brakes act where the resistance is below the deceleration's
    # demand D = -M a, i.e. below the speed v* where F_res(v*) = D (F_res rises with speed)
    a = np.where(dec, (v1 - v0) / h, -1.0)
    D = -M * a
    f0, f1, f2 = ch.road_load_f0, ch.road_load_f1, ch.road_load_f2
    c = np.minimum(f0 - D, 0.0)  # f2 v*^2 + f1 v* + c = 0; c = 0: F_res(0+) = f0 >= D, no braking
    if f2 > 0:
        v_star = (np.sqrt(f1 * f1 - 4 * f2 * c) - f1) / (2 * f2)
    elif f1 > 0:
        v_star = -c / f1
    else:
        v_star = np.where(c < 0, np.inf, 0.0)

    def p_net(u):  # -(M a + F_res) u, the power the brakes absorb where positive [W]
        return (D - ch.road_load(u)) * u

    def part(u_hi, u_lo):  # int of p_net while the speed falls from u_hi to u_lo (exact)
        dur = (u_hi - u_lo) / -a
        return dur / 6 * (p_net(u_hi) + 4 * p_net(0.5 * (u_hi + u_lo)) + p_net(u_lo))

    top = np.minimum(v0, np.maximum(v_star, v1))  # braking while the speed falls from top to v1
    low = np.maximum(v1, np.minimum(v_star, v0))  # traction while it falls from v0 to low
    braking = np.where(dec, part(top, v1), 0.0)
    traction_minus = np.where(dec, -part(v0, low), 0.0)
    e = {
        "kin_plus": kin[acc].sum(), "kin_minus": kin[dec].sum(),
        "res_plus": res[acc].sum(), "res_minus": res[dec].sum(), "res_cruise": res[flat].sum(),
        "braking": braking.sum(), "traction_minus": traction_minus.sum(),
    }  # fmt: skip
    e = {k: float(x) for k, x in e.items()}
    e["pwt_plus"] = e["kin_plus"] + e["res_plus"]  # eq 4.16
    e["reg_pot"] = e["kin_plus"] - e["res_minus"]  # eq 4.17
    e["kin_share"] = e["kin_plus"] / e["pwt_plus"]  # eq 4.18
    e["res_share"] = e["res_plus"] / e["pwt_plus"]
    e["reg_share"] = e["reg_pot"] / e["kin_plus"]  # eq 4.19
    V = nominal_voltage()
    e["gives_size"] = bool(e["reg_pot"] > 0)
    e["capacity_Ah"] = e["reg_pot"] / 1e3 / (3.6 * V) if e["gives_size"] else float("nan")  # eq 4.20 (energy in kJ)
    e["capacity_braking_Ah"] = e["braking"] / 1e3 / (3.6 * V)
    return e


# ------------------------------------------------------------------ runs of chained cycles
def _chained(plant, cfg, cycle, dt, scheduler, progress, label, whole=False):
    """Three chained cycles; returns (energies of the last cycle, or of the whole run with
    ``whole``; final states; distance of one cycle)."""
    cyc = load_cycle(cycle)
    t, v = resample(cyc, dt, repeat=3)
    snap = -1 if whole else round(2 * (cyc.time[-1] - cyc.time[0]) / dt)
    res = run_sweep(plant, cfg, v, dt=dt, snapshot_step=snap, scheduler=scheduler, progress=progress, label=label)
    if whole:
        return dict(res["energy"]), res["final"], float(np.trapezoid(v, t)) / 3
    last = {k: res["energy"][k] - res["snapshot"][k] for k in res["energy"] if k not in ("driver_max_error",)}
    distance = float(np.trapezoid(v, t)) / 3
    return last, res["final"], distance


def soc_corrected_fuel(plant, last: dict, distance: float) -> np.ndarray:
    """Fuel [l/100 km] of a run corrected for the energy its cells gave or took (stated
    method, in the spirit of ISO 23274 / SAE J1711's linear correction).

    The net stored energy drawn, E = battery_out - battery_in (V_oc times the charge of eq
    4.2, so it is zero exactly when the SoC returns), is charged at the marginal cost of the
    engine making it: a P4 car can only recharge through the road, so the chain is the
    engine's Willans efficiency (the slope of its fuel map), the front gearbox, and the run's
    own wheel-to-cell efficiency when regenerating (battery_in / |rear-wheel braking work|).
    A net charge (E < 0) is credited the same way."""
    net = last["battery_out"] - last["battery_in"]
    wheel_to_cell = np.clip(last["battery_in"] / np.maximum(-last["wheels_rear_neg"], 1.0), 0.3, 1.0)
    # the plant that was run: its engine's marginal fuel (kg/J, 1 / (e H_l)) and gearbox efficiency
    corrected_kg = last["fuel_mass"] + net * plant.e_marginal_fuel / (plant.g_eta * wheel_to_cell)
    return corrected_kg / plant.fuel_density / (distance / 1e5)


@dataclass
class CapacitySweep:
    """Method 2: arrays of shape (n_cycles, n_capacities).

    ``recovered`` may exceed ``max_recoverable``: eq 4.17 nets the braking of the
    decelerations against the traction their gentle parts need (E_reg,pot = braking -
    traction_minus, :func:`recoverable_energy`), while the car recovers at the tyres what the
    brakes would absorb and pays that traction from the engine or the cells. What it recovers
    is bounded by ``braking`` less the losses of the rear path, the machine and the cells."""

    cycles: tuple
    capacity_Ah: np.ndarray
    recovered: np.ndarray  # J, stored in the cells over the last cycle (eta_c V_oc |I|)
    consumed: np.ndarray  # J, drawn from the cells (V_oc I / eta_c)
    fuel: np.ndarray  # l/100 km, last cycle, as run
    fuel_corrected: np.ndarray  # l/100 km, corrected for the last cycle's battery energy
    fuel_conventional: np.ndarray  # l/100 km, (n_cycles,)
    delta_soc: np.ndarray  # SoC end of cycle 3 - end of cycle 2
    max_recoverable: np.ndarray  # J, method 1's E_reg,pot (eq 4.17, n_cycles,): not a bound, see below
    braking: np.ndarray  # J, method 1's braking energy at the tyres (n_cycles,): the bound of ``recovered``
    winding_end_C: np.ndarray | None = None  # degC, the winding at the end of the chained cycles (the derating's input)

    @property
    def q_act_Ah(self) -> np.ndarray:
        """Recovered energy as an exploited capacity (Fig 4.7)."""
        return self.recovered / 1e3 / (3.6 * nominal_voltage())

    @property
    def reduction(self) -> np.ndarray:
        """Fuel reduction against the conventional car [%] (Fig 4.8), SoC-corrected."""
        return 100 * (1 - self.fuel_corrected / self.fuel_conventional[:, None])

    def saturation_capacity(self, fraction: float = 0.95) -> np.ndarray:
        """Smallest capacity recovering ``fraction`` of the largest recovered energy."""
        out = []
        for r in self.recovered:
            out.append(self.capacity_Ah[np.argmax(r >= fraction * r.max())])
        return np.array(out)


def _hybrid(spec, n, **kw):
    base = {"strategy": "simple_hybrid", "start_stop": 1.0, "clutch_open_braking": 1.0}
    base.update(kw)
    return build_configs(spec, n, **base)


def capacity_sweep(spec: VehicleSpec, plant=None, cycles=SIZING_CYCLES, strings=STRINGS, soc0: float = 0.5,
                   dt: float = 0.1, scheduler=None, progress: bool = True) -> CapacitySweep:  # fmt: skip
    """Method 2 (seed 4.4.2): electric traction until a limit acts (no speed limit)."""
    plant = plant or build_plant(spec)
    strings = np.asarray(strings, float)
    n = len(strings)
    cfg = concat_configs(_hybrid(spec, n, n_parallel=strings, soc0=soc0, max_electric_speed=1e3),
                         build_configs(spec, 1, strategy="conventional", start_stop=0.0))  # fmt: skip
    out = {k: [] for k in ("recovered", "consumed", "fuel", "fuel_corrected", "fuel_conventional", "delta_soc", "max_rec", "braking",
                           "winding")}  # fmt: skip
    for name in cycles:
        last, final, dist = _chained(plant, cfg, name, dt, scheduler, progress, f"capacity sweep {name}")
        fuel = last["fuel_mass"] / plant.fuel_density / (dist / 1e5)
        out["recovered"].append(last["battery_in"][:n])
        out["consumed"].append(last["battery_out"][:n])
        out["fuel"].append(fuel[:n])
        out["fuel_corrected"].append(soc_corrected_fuel(plant, {k: v[:n] for k, v in last.items()}, dist))
        out["fuel_conventional"].append(fuel[n])
        out["delta_soc"].append(final["soc"][:n] - final["soc_at_snapshot"][:n])
        out["winding"].append(cfg.coolant_temperature[:n] + final["winding_rise"][:n])
        m1 = recoverable_energy(spec, name, dt)
        out["max_rec"].append(m1["reg_pot"])
        out["braking"].append(m1["braking"])
    return CapacitySweep(tuple(cycles), strings * CELL_4AH4_NMC.capacity_Ah, *(np.array(out[k]) for k in (
        "recovered", "consumed", "fuel", "fuel_corrected", "fuel_conventional", "delta_soc", "max_rec", "braking", "winding")))  # fmt: skip


@dataclass
class SpeedSweep:
    """Method 3: arrays of shape (n_cycles, n_capacities, n_soc0, n_speeds)."""

    cycles: tuple
    capacity_Ah: np.ndarray
    soc0: np.ndarray
    speeds_kmh: np.ndarray
    recovered: np.ndarray
    consumed: np.ndarray
    delta_soc: np.ndarray
    soc_min: np.ndarray
    fuel_corrected: np.ndarray
    inputs: dict = field(default_factory=dict)

    @property
    def valid(self) -> np.ndarray:
        """Runs kept: the SoC never reached the start of the traction derating."""
        return self.soc_min > SOC_DROP

    @property
    def delta_energy(self) -> np.ndarray:
        """Recovered minus consumed energy [J] of the last cycle (NaN for dropped runs)."""
        return np.where(self.valid, self.recovered - self.consumed, np.nan)


def speed_sweep(spec: VehicleSpec, plant=None, cycles=SIZING_CYCLES, strings=STRINGS, soc0=SOC0, speeds_kmh=SPEEDS_KMH,
                dt: float = 0.1, scheduler=None, progress: bool = True) -> SpeedSweep:  # fmt: skip
    """Method 3 (seed 4.4.3): every (capacity, SoC0, V_max,PE) on every cycle.

    Three chained cycles from SoC0 (the sweep the issue defines); unlike method 2 the
    energies are those of the whole run from SoC0, per cycle (the seed's Delta E "over an
    NEDC cycle" from a stated SoC0, Figs 4.12 and 4.14: SoC0 must matter, and a battery that
    fills up shows the plateau of Fig 4.12). Delta SoC is end minus SoC0, per cycle."""
    plant = plant or build_plant(spec)
    S, Z, V = np.meshgrid(np.asarray(strings, float), np.asarray(soc0, float), np.asarray(speeds_kmh, float) / 3.6, indexing="ij")
    cfg = _hybrid(spec, S.size, n_parallel=S.ravel(), soc0=Z.ravel(), max_electric_speed=V.ravel())
    shape = (len(cycles), *S.shape)
    arrays = {k: np.empty(shape) for k in ("recovered", "consumed", "delta_soc", "soc_min", "fuel_corrected")}
    for c, name in enumerate(cycles):
        whole, final, dist = _chained(plant, cfg, name, dt, scheduler, progress, f"V_max,PE sweep {name}", whole=True)
        per = {k: v / 3 for k, v in whole.items()}
        arrays["recovered"][c] = per["battery_in"].reshape(S.shape)
        arrays["consumed"][c] = per["battery_out"].reshape(S.shape)
        arrays["delta_soc"][c] = ((final["soc"] - Z.ravel()) / 3).reshape(S.shape)
        arrays["soc_min"][c] = final["soc_min"].reshape(S.shape)
        arrays["fuel_corrected"][c] = soc_corrected_fuel(plant, per, dist).reshape(S.shape)
    return SpeedSweep(tuple(cycles), np.asarray(strings, float) * CELL_4AH4_NMC.capacity_Ah, np.asarray(soc0, float),
                      np.asarray(speeds_kmh, float), **arrays, inputs={"dt": dt})  # fmt: skip


def equilibrium_points(sweep: SpeedSweep) -> np.ndarray:
    """V* [km/h] with Delta E = 0 for every (cycle, capacity, SoC0): the first sign change of
    Delta E from positive to negative along V_max,PE among kept runs, linearly interpolated;
    NaN where there is none (Figs 4.13-4.15)."""
    dE = sweep.delta_energy
    V = sweep.speeds_kmh
    out = np.full(dE.shape[:-1], np.nan)
    for idx in np.ndindex(out.shape):
        d = dE[idx]
        for k in range(len(V) - 1):
            a, b = d[k], d[k + 1]
            if np.isfinite(a) and np.isfinite(b) and a >= 0 > b:
                out[idx] = V[k] + (V[k + 1] - V[k]) * a / (a - b)
                break
    return out


def unbracketed_crossings(sweep: SpeedSweep) -> list[tuple]:
    """Where Delta E changes sign along V_max,PE between two neighbouring speeds but one of
    the two runs was dropped (its SoC reached the derating), so no equilibrium is reported:
    (cycle index, capacity index, SoC0 index, V below, V above, Delta E below, Delta E above
    [J], the dropped run's lowest SoC). These are the '-' cells that a step of Delta E explains:
    a constant-speed plateau of the cycle turning electric at once."""
    raw = sweep.recovered - sweep.consumed
    v_star = equilibrium_points(sweep)
    out = []
    for idx in np.ndindex(v_star.shape):
        if np.isfinite(v_star[idx]):
            continue
        d, ok, low = raw[idx], sweep.valid[idx], sweep.soc_min[idx]
        for k in range(len(sweep.speeds_kmh) - 1):
            if d[k] >= 0 > d[k + 1] and not (ok[k] and ok[k + 1]):
                dropped = k + 1 if not ok[k + 1] else k
                out.append((*idx, sweep.speeds_kmh[k], sweep.speeds_kmh[k + 1], d[k], d[k + 1], low[dropped]))
                break
    return out


def delta_soc_matrix(spec: VehicleSpec, plant, cycles, strings: float, soc0: float, speeds_kmh, dt: float = 0.1) -> np.ndarray:
    """Eq 4.23: Delta SoC [-] per cycle (three chained from SoC0, as in :func:`speed_sweep`),
    for every cycle (rows) run with every cycle's equilibrium speed (columns), at one
    capacity and SoC0."""
    plant = plant or build_plant(spec)
    speeds = np.asarray(speeds_kmh, float)
    cfg = _hybrid(spec, len(speeds), n_parallel=float(strings), soc0=soc0, max_electric_speed=np.nan_to_num(speeds) / 3.6)
    rows = []
    for name in cycles:
        _, final, _ = _chained(plant, cfg, name, dt, None, False, name, whole=True)
        rows.append((final["soc"] - soc0) / 3)  # per cycle, from SoC0, as the sweep that gave V*
    return np.array(rows)


def save_sweep(path, sweep: SpeedSweep, capacity: CapacitySweep | None = None, spec_text: str = "") -> Path:
    """Results with their inputs in one HDF5 file (written to a temporary name, renamed)."""

    from maps.io import h5_create
    from p4base.atomic import atomic_path

    path = Path(path)
    with atomic_path(path) as tmp, h5_create(tmp) as f:
        f.attrs["spec_yaml"] = spec_text
        f.attrs["method"] = "seed 4.4.3-4.4.4: V_max,PE x capacity x SoC0, three chained cycles, last minus previous"
        g = f.create_group("speed_sweep")
        g["cycle"] = np.array(sweep.cycles, dtype="S")
        for name, data, units in (("capacity", sweep.capacity_Ah, "Ah"), ("soc0", sweep.soc0, "1"), ("speed", sweep.speeds_kmh, "km/h")):
            g[name] = data
            g[name].attrs["units"] = units
            g[name].make_scale(name)
        for name in ("recovered", "consumed", "delta_soc", "soc_min", "fuel_corrected"):
            g[name] = getattr(sweep, name)
            g[name].attrs["units"] = {"recovered": "J", "consumed": "J", "fuel_corrected": "l/100km"}.get(name, "1")
            for i, dim in enumerate(("capacity", "soc0", "speed")):
                g[name].dims[i + 1].attach_scale(g[dim])
        g["valid"] = sweep.valid
        g["equilibrium_speed"] = equilibrium_points(sweep)
        g["equilibrium_speed"].attrs["units"] = "km/h"
        if capacity is not None:
            h = f.create_group("capacity_sweep")
            h["capacity"] = capacity.capacity_Ah
            for name in ("recovered", "consumed", "fuel", "fuel_corrected", "fuel_conventional", "delta_soc", "max_recoverable", "braking"):
                h[name] = getattr(capacity, name)
            for name in ("recovered", "consumed", "max_recoverable", "braking"):
                h[name].attrs["units"] = "J"
            h["max_recoverable"].attrs["method"] = "method 1, E_reg,pot of eq 4.17 (not a bound of recovered)"
            h["braking"].attrs["method"] = "method 1, int max(-(M a + F_res) V, 0) dt at the tyres (the bound of recovered)"
    return path
