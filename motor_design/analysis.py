"""Report data: what the report and its figures show beyond the stage results.

The orchestrator (:func:`motor_design.pipeline.run_design`) calls these once on the results
of the stages that ran and keeps what they return in the :class:`DesignResult`: the cycle
statistics of seed Table 3.1, the hill-start curves, the cross-section, the circle diagram,
the envelope figures and base speeds (with and without R_s), and the thermal reference points
with their transients. :mod:`motor_design.report` only formats these; it solves nothing.
"""

from __future__ import annotations

from dataclasses import dataclass, replace

import numpy as np

from maps.io import grid_interpolator
from maps.schema import OperatingMaps
from p4base.cycles import CycleStatistics, cycle_statistics, load_cycle
from thermal.network import NODES
from thermal.solve import Losses
from thermal.stage import PointResponse, ThermalResult, point_response

from . import seed_reference as seed
from . import flux_map
from .field_weakening import DQMachine, base_speed, envelope, mtpa_current, voltage_ellipse
from .flux_map import FluxMapMachine
from .geometry import CrossSection
from .requirements import hill_start_torque
from .sizing import Geometry

__all__ = [
    "BaseSpeeds", "CircleDiagram", "FitRange", "MapsReport", "NoContinuousRating", "ReferencePoint", "ReportData",
    "RequirementsReport", "ThermalReference", "ThermalSummary", "fundamental_ratio", "maps_report",
    "requirements_report", "thermal_reference", "thermal_summary",
]  # fmt: skip

KMH = 3.6
# the cycles of seed Table 3.1, shown after the spec's own
TABLE_3_1_CYCLES = ("nedc", "wltc_seed_variant", "ftp75", "artemis")
# hill-start accelerations [km/h/s] drawn beside the spec's (seed Fig 3.5)
HILL_START_ACCELERATIONS_KMH_S = (0.0, 0.5, 1.0, 2.0, 3.0)


# --------------------------------------------------------------------------- requirements


@dataclass(frozen=True, eq=False)
class RequirementsReport:
    cycles: tuple[tuple[str, CycleStatistics], ...]  # the spec's cycle, then those of Table 3.1
    hill_start_ratios: np.ndarray  # rear ratios of the hill-start curves
    hill_start_curves: tuple[tuple[float, np.ndarray], ...]  # (acceleration [m/s^2], torque [N m])


def requirements_report(spec) -> RequirementsReport:
    """Cycle statistics (seed Table 3.1) and hill-start torque against the ratio (Fig 3.5)."""
    d = spec.duty
    names = dict.fromkeys([d.cycle, *TABLE_3_1_CYCLES])
    cycles = tuple((name, cycle_statistics(load_cycle(name))) for name in names)
    ratios = np.linspace(min(d.rear_ratio_candidates) - 2, max(d.rear_ratio_candidates) + 2, 60)
    accs = sorted({*HILL_START_ACCELERATIONS_KMH_S, d.hill_start_acceleration * KMH})
    curves = tuple((a / KMH, hill_start_torque(spec.vehicle, ratios, d.hill_start_grade, a / KMH)) for a in accs)
    return RequirementsReport(cycles, ratios, curves)


def fundamental_ratio(g: Geometry) -> float:
    """(4/pi) sin(alpha_m pi/2) R_si / R_ro: the dq model's air-gap fundamental at R_si
    against the flat-top B_g at R_ro that the sizing equation (eq 3.52) takes."""
    return float(4 / np.pi * np.sin(g.alpha_m * np.pi / 2) * g.R_si / g.R_ro)


# --------------------------------------------------------------------------- maps


@dataclass(frozen=True, eq=False)
class BaseSpeeds:
    """Speeds [rad/s] where the MTPA point of the current reaches the voltage limit."""

    peak: float
    continuous: float
    peak_without_resistance: float  # R_s = 0, as the seed's circle diagram (eq 3.73)
    continuous_without_resistance: float


@dataclass(frozen=True, eq=False)
class CircleDiagram:
    """The curves of seed Fig 3.22 in the (i_d, i_q) plane [A peak], R_s included."""

    current_peak: float
    current_continuous: float
    extent: float  # half-width of the drawn current plane
    ellipses: tuple[tuple[float, np.ndarray, np.ndarray], ...]  # (speed [rad/s], i_d, i_q)
    torque_i_d: np.ndarray  # i_d of the constant-torque curves
    torque_curves: tuple[tuple[float, np.ndarray], ...]  # (torque [N m], i_q >= 0; NaN off the curve)
    mtpa_i_d: np.ndarray
    mtpa_i_q: np.ndarray
    trajectory_i_d: np.ndarray  # the peak envelope's operating points from 0 to speed_max
    trajectory_i_q: np.ndarray
    trajectory_mode: np.ndarray  # 1 MTPA, 2 current+voltage, 3 MTPV
    centre_i_d: float  # -psi_m / L_d


@dataclass(frozen=True, eq=False)
class MapsReport:
    current_peak: float  # A peak
    current_continuous: float  # A peak
    characteristic_current: float  # psi_m / L_d [A peak]
    peak_torque: float  # N m, the peak envelope's maximum
    continuous_torque: float
    peak_power: float  # W
    continuous_power: float
    torque_at_max_speed: float
    generating_torque_at_max_speed: float
    speed_max: float  # rad/s, the envelope's last speed
    feasible_fraction: float
    envelope_modes: tuple[tuple[int, int], ...]  # (mode, points of the peak envelope in it)
    base_speeds: BaseSpeeds
    circle: CircleDiagram


def _circle_diagram(m: DQMachine, mp: OperatingMaps, i_cont: float, w_b: float) -> CircleDiagram:
    speeds = [w for w in (w_b, 1.5 * w_b, 2.5 * w_b, 4 * w_b, m.speed_max) if w <= m.speed_max * (1 + 1e-9)]
    ellipses = tuple((w, *voltage_ellipse(m, w)) for w in speeds)
    lim = 1.35 * m.i_max
    i_d = np.linspace(-lim, lim, 400)
    curves = []
    for T in np.linspace(0.25, 1.0, 4) * np.nanmax(mp.envelope["torque_max"]):
        den = 1.5 * m.pole_pairs * (m.psi_m + (m.L_d - m.L_q) * i_d)
        curves.append((float(T), np.where(den > 0, T / np.where(den > 0, den, 1), np.nan)))
    md, mq = mtpa_current(m, np.linspace(0, m.i_max, 50))
    env = envelope(m, np.linspace(0, m.speed_max, 300))
    return CircleDiagram(
        current_peak=m.i_max, current_continuous=i_cont, extent=lim, ellipses=ellipses, torque_i_d=i_d,
        torque_curves=tuple(curves), mtpa_i_d=md, mtpa_i_q=mq, trajectory_i_d=env.i_d, trajectory_i_q=env.i_q,
        trajectory_mode=env.mode, centre_i_d=-m.psi_m / m.L_d,
    )  # fmt: skip


def _flux_map_circle_diagram(m: FluxMapMachine, mp: OperatingMaps, i_cont: float, w_b: float) -> CircleDiagram:
    """The circle diagram of a flux-map machine: its voltage limits, torque curves and MTPA locus
    within the tables, the envelope's trajectory."""
    speeds = [w for w in (w_b, 1.5 * w_b, 2.5 * w_b, 4 * w_b, m.speed_max) if 0 < w <= m.speed_max * (1 + 1e-9)]
    ellipses = tuple((w, *flux_map.voltage_curve(m, w)) for w in speeds)
    lim = 1.35 * m.i_max
    i_d = np.linspace(-lim, lim, 400)
    top = np.nanmax(mp.envelope["torque_max"])
    curves = tuple((float(T), flux_map.torque_curve(m, T, i_d)) for T in np.linspace(0.25, 1.0, 4) * top)
    md, mq = flux_map.mtpa_locus(m, np.linspace(0, m.i_max, 50))
    env = flux_map.envelope(m, np.linspace(0, m.speed_max, 300))
    return CircleDiagram(
        current_peak=m.i_max, current_continuous=i_cont, extent=lim, ellipses=ellipses, torque_i_d=i_d,
        torque_curves=curves, mtpa_i_d=md, mtpa_i_q=mq, trajectory_i_d=env.i_d, trajectory_i_q=env.i_q,
        trajectory_mode=env.mode, centre_i_d=-m.psi_m / m.L_d,
    )  # fmt: skip


def maps_report(m: DQMachine | FluxMapMachine, mp: OperatingMaps) -> MapsReport:
    """The envelope's figures, the base speeds and the circle diagram of machine ``m`` (a
    linear dq machine, or a flux-map machine: its L_d the incremental one at zero current)."""
    env = mp.envelope
    kp, kc = mp.envelope_row(mp.current_density_peak), mp.envelope_row(mp.current_density_continuous)
    i_cont = m.i_max * mp.current_density_continuous / mp.current_density_peak
    m0 = replace(m, R_s=0.0)
    bs, circle = (flux_map.base_speed, _flux_map_circle_diagram) if isinstance(m, FluxMapMachine) else (base_speed, _circle_diagram)
    w_b = bs(m)
    speeds = BaseSpeeds(w_b, bs(m, i_cont), bs(m0), bs(m0, i_cont))
    return MapsReport(
        current_peak=m.i_max, current_continuous=i_cont, characteristic_current=m.psi_m / m.L_d,
        peak_torque=float(np.nanmax(env["torque_max"][kp])), continuous_torque=float(np.nanmax(env["torque_max"][kc])),
        peak_power=float(np.nanmax(env["power_max"][kp])), continuous_power=float(np.nanmax(env["power_max"][kc])),
        torque_at_max_speed=float(np.nan_to_num(env["torque_max"][kp][-1])),  # 0: no operating point there
        generating_torque_at_max_speed=float(np.nan_to_num(env["torque_min"][kp][-1])),
        speed_max=float(mp.envelope_speed[-1]), feasible_fraction=float(mp.feasible.mean()),
        envelope_modes=tuple((k, int(np.count_nonzero(env["mode"][kp] == k))) for k in (1, 2, 3)),
        base_speeds=speeds, circle=circle(m, mp, i_cont, w_b),
    )  # fmt: skip


# --------------------------------------------------------------------------- thermal


@dataclass(frozen=True, eq=False)
class ReferencePoint:
    """An operating point the report discusses, with the map's losses there."""

    key: str  # "seed_point" or "stressed"
    label: str
    p_copper: float  # W, at the maps' copper temperature
    p_iron: float
    p_magnet: float
    response: PointResponse


@dataclass(frozen=True, eq=False)
class ThermalReference:
    seed_point: ReferencePoint | None  # the seed's critical continuous point (its machine family only)
    stressed: ReferencePoint | None  # this machine's continuous torque at its continuous base speed

    @property
    def points(self) -> tuple[ReferencePoint, ...]:
        return tuple(p for p in (self.seed_point, self.stressed) if p is not None)


@dataclass(frozen=True, eq=False)
class FitRange:
    """Range of the first-order fits over the study points (NaN-free)."""

    K_min: float
    K_max: float
    tau_min: float
    tau_max: float
    fit_error_max: float  # of the steady rise


@dataclass(frozen=True, eq=False)
class NoContinuousRating:
    """The first speed without a continuous rating and the loss at zero torque there."""

    speed: float
    p_copper: float
    p_iron: float
    p_magnet: float
    loss: float
    i_d: float  # A, the field-weakening current


@dataclass(frozen=True, eq=False)
class ThermalSummary:
    nodes: tuple[str, ...]
    study_points: int
    winding: FitRange
    magnet: FitRange
    runaway_points: int  # study points without a steady state with the copper feedback
    no_continuous_rating: NoContinuousRating | None
    back_emf_at_max_speed: float  # V peak, p w_max psi_m


def _is_seed_family(spec, g: Geometry) -> bool:
    t14 = seed.TABLE_3_14
    return (g.poles, g.slots, spec.supply.dc_voltage) == (2 * t14["pole_pairs"], t14["slots"], t14["dc_voltage"])


def thermal_reference(spec, g: Geometry, mp: OperatingMaps, th: ThermalResult, iron_teeth_fraction: float,
                      copper_reference_C: float, maps: MapsReport) -> ThermalReference:  # fmt: skip
    """The seed's critical continuous point (Table 3.14; for the seed's 4-pole, 6-slot, 48 V
    family only) and this machine's most stressed continuous point (continuous torque at its
    continuous base speed), each where the peak envelope reaches it. ``mp`` are the maps with
    the magnet loss."""
    kc, kp = mp.envelope_row(mp.current_density_continuous), mp.envelope_row(mp.current_density_peak)
    w_c = maps.base_speeds.continuous
    t_c = float(np.interp(w_c * 0.999, mp.envelope_speed, np.nan_to_num(mp.envelope["torque_max"][kc])))
    points = [("stressed", "most stressed continuous point of this machine (continuous torque at its continuous base speed)", w_c, t_c)]
    if _is_seed_family(spec, g):
        points.insert(0, ("seed_point", "seed's critical continuous point (Table 3.14)", *seed.CRITICAL_CONTINUOUS_POINT))
    t_peak = np.nan_to_num(mp.envelope["torque_max"][kp])
    out = {}
    for key, label, speed, torque in points:
        if torque > float(np.interp(speed, mp.envelope_speed, t_peak)):
            continue
        pts = np.array([[speed, torque]])
        L = {k: float(grid_interpolator(mp.speed, mp.torque, mp.grid[k], mp.feasible)(pts)[0]) for k in ("p_copper", "p_iron", "p_magnet")}
        los = Losses(np.array([L["p_copper"]]), np.array([L["p_iron"]]), np.array([L["p_magnet"]]), iron_teeth_fraction, copper_reference_C)
        out[key] = ReferencePoint(key, label, L["p_copper"], L["p_iron"], L["p_magnet"], point_response(th.network, speed, torque, los))
    return ThermalReference(out.get("seed_point"), out.get("stressed"))


def _fit_range(st, part: str) -> FitRange:
    K, tau = st.K[part], st.tau[part]
    return FitRange(float(np.nanmin(K)), float(np.nanmax(K)), float(np.nanmin(tau)), float(np.nanmax(tau)),
                    float(np.nanmax(st.fit_error[part])))  # fmt: skip


def thermal_summary(m: DQMachine, mp: OperatingMaps, th: ThermalResult) -> ThermalSummary:
    """The fits' ranges, the loss where the continuous rating ends, the back-EMF at the
    maximum speed. ``mp`` are the maps with the magnet loss."""
    st = th.study
    runaway = getattr(st, "runaway", None)
    none = None
    zero = np.flatnonzero((th.continuous_torque_max <= 0) & (mp.speed > 0))
    if zero.size:
        k, j = zero[0], int(np.argmin(np.abs(mp.torque)))
        g = mp.grid
        parts = {n: float(np.nan_to_num(g[n][k, j])) for n in ("p_copper", "p_iron", "p_magnet") if n in g}
        none = NoContinuousRating(float(mp.speed[k]), parts.get("p_copper", 0.0), parts.get("p_iron", 0.0),
                                  parts.get("p_magnet", 0.0), sum(parts.values()), float(g["i_d"][k, j]))  # fmt: skip
    return ThermalSummary(
        nodes=tuple(NODES), study_points=int(st.K["winding"].size), winding=_fit_range(st, "winding"),
        magnet=_fit_range(st, "magnet"), runaway_points=0 if runaway is None else int(runaway.sum()),
        no_continuous_rating=none, back_emf_at_max_speed=float(m.pole_pairs * mp.speed[-1] * m.psi_m),
    )  # fmt: skip


# --------------------------------------------------------------------------- all of it


@dataclass(frozen=True, eq=False)
class ReportData:
    """Report data of the stages that ran (None for the others)."""

    requirements: RequirementsReport | None = None
    cross_section: CrossSection | None = None  # of the final geometry
    fundamental_ratio: float | None = None
    maps: MapsReport | None = None
    thermal: ThermalSummary | None = None


# --------------------------------------------------------------------------- the findings a reviewer must see first
@dataclass(frozen=True)
class HeadlineFindings:
    """The worst news of a design, for the top of the report and design.json: the
    continuous rating against what the car asks at its top speed, the demagnetization cases
    that fail, and the back-EMF at the maximum speed against the bus."""

    warnings: tuple[str, ...]
    data: dict


def headline_findings(requirements, m: DQMachine, mp: OperatingMaps, th: ThermalResult | None, demag=(), labels=(),
                      v_dc: float | None = None) -> HeadlineFindings:  # fmt: skip
    warnings, data = [], {}
    rpm = 60 / (2 * np.pi)
    if th is not None and requirements is not None:
        speed = np.asarray(mp.speed, float)
        cont = np.nan_to_num(np.asarray(th.continuous_torque_max, float), nan=0.0)
        w_top, t_top = float(requirements.max_speed), float(requirements.torque_at_top_speed)
        at_top = float(np.interp(w_top, speed, cont))
        rated = speed[cont > 0]
        w_last = float(rated.max()) if rated.size else 0.0
        data["continuous_rating"] = {"speed": speed, "continuous_torque_max": cont, "required_speed": w_top,
                                     "required_torque": t_top, "continuous_torque_at_required_speed": at_top,
                                     "highest_rated_speed": w_last, "peak_hold_time": np.asarray(th.peak_hold_time, float)}  # fmt: skip
        if at_top < t_top:
            warnings.append(f"no continuous rating for the {t_top:.1f} N m the car asks at its top speed ({w_top * rpm:.0f} rpm): "
                            f"the thermal limits allow {at_top:.1f} N m there, and no continuous torque above {w_last * rpm:.0f} rpm")  # fmt: skip
    checks = []
    for d, label in zip(demag, labels):
        checks.append({"case": label, "temperature_C": d.temperature_C, "i_d": d.i_d, "H_over_H_knee": d.margin, "safe": bool(d.safe)})
        if not d.safe:
            warnings.append(f"irreversible demagnetization on a {label} at {d.temperature_C:.0f} C: the magnet is driven to "
                            f"{d.margin:.2f} times its knee field (d-axis current {d.i_d:.0f} A)")  # fmt: skip
    data["demagnetization"] = checks
    kp = mp.envelope_row(mp.current_density_peak)
    reach = np.flatnonzero(np.isfinite(mp.envelope["torque_max"][kp]) & (mp.envelope["mode"][kp] > 0))
    w_reach = float(mp.envelope_speed[reach[-1]]) if reach.size else 0.0
    data["speed_reach"] = {"speed_max": float(mp.envelope_speed[-1]), "last_speed_with_a_current": w_reach}
    if w_reach < mp.envelope_speed[-1] * (1 - 1e-9):
        warnings.append(f"the machine has no operating point above {w_reach * rpm:.0f} rpm (of its {mp.envelope_speed[-1] * rpm:.0f} rpm "
                        "maximum): the peak current no longer holds the voltage limit there, so it can neither drive nor "
                        "brake in control; its speed must be limited or its field-weakening capability raised")  # fmt: skip
    e_phase = m.pole_pairs * m.speed_max * m.psi_m  # peak phase back-EMF at the maximum speed
    e_line = np.sqrt(3.0) * e_phase
    data["back_emf"] = {"speed_max": m.speed_max, "phase_peak": e_phase, "line_peak": e_line, "V_dc": v_dc}
    if v_dc is not None and e_line > v_dc:
        warnings.append(f"the back-EMF at the maximum speed ({m.speed_max * rpm:.0f} rpm) reaches {e_phase:.0f} V per phase, {e_line:.0f} V line to line (peak), on "
                        f"a {v_dc:.0f} V bus: if the inverter stops switching its diodes rectify it (uncontrolled generation: a "
                        "braking torque and a bus overvoltage); the inverter must short the phases, or the speed be limited")  # fmt: skip
    return HeadlineFindings(tuple(warnings), data)
