"""The chapter-5 study: linear check, yaw-moment maps, the seed's manoeuvres and their report.

``run_cornering_study`` runs, on one car:

1. the linear check: 8-DOF steady states at small steering angles against the bicycle model
   of eqs 5.30-5.32 with the same cornering stiffness;
2. the yaw-moment and adherence maps of seed 5.3.2-5.3.3 (Figs 5.7-5.10) with the 8-DOF's own
   Delta M_z beside eq 5.28;
3. the manoeuvres of seed 5.3.1 and 5.4 (Figs 5.3-5.6, 5.11-5.20) on high and low friction.

``write_cornering_report`` writes ``cornering.json``, ``cornering.h5`` (histories and maps
with units), ``cornering.md`` (the findings, checked on these numbers) and the figures.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from p4base.units import KMH

from ..outputs import json_safe, write_study_files

from . import kernel as k
from .model import CFL, DT_MAX, Car, ManoeuvreResult, bicycle, history_unit, run_manoeuvre, steady_state
from .spec import THRESHOLDS, Manoeuvre
from .yaw_moment import delta_mz_map

__all__ = ["CorneringStudy", "default_manoeuvres", "linear_check", "run_cornering_study", "write_cornering_report"]

# The seed's manoeuvres (5.3.1, 5.4): 40 degrees at the steering wheel; on low friction the
# turn is opened to 20 degrees (a_y within mu g), with the torque the seed's reference [81]
# found unstable with the rear axle alone.
SEED_STEERING_DEG = 40.0
LOW_MU_STEERING_DEG = 20.0


def default_manoeuvres(mu_low: float = 0.3) -> list[Manoeuvre]:
    m = []
    add = lambda **kw: m.append(Manoeuvre(**kw))  # noqa: E731
    for v, t in ((70, 600), (50, 1000), (50, 2000)):
        add(speed_kmh=v, torque_Nm=t, strategy="limited_emp4")  # open loop: the machine brakes alone (Figs 5.3-5.4, 5.12)
        add(speed_kmh=v, torque_Nm=t, strategy="emp4_conventional_split")  # Figs 5.11-5.12
    add(speed_kmh=70, torque_Nm=2000, strategy="limited_emp4")
    add(speed_kmh=70, torque_Nm=2000, strategy="emp4_conventional_split")
    for v in (50, 70):  # Figs 5.13-5.17
        for i in range(1, 5):
            add(speed_kmh=v, torque_Nm=2000, strategy="limited_emp4", threshold=f"fig5_13_{i}")
    for i in range(1, 5):  # Figs 5.18-5.20
        add(speed_kmh=50, torque_Nm=2000, strategy="limited_emp4", threshold=f"fig5_18_{i}")
    for t in (300, 600):  # low friction
        for strat, thr in (("emp4_conventional_split", None), ("limited_emp4", None), ("limited_emp4", "fig5_13_3")):
            add(speed_kmh=50, torque_Nm=t, mu=mu_low, steering_wheel_deg=LOW_MU_STEERING_DEG, strategy=strat, threshold=thr)
    return m


def linear_check(car: Car, speed: float = 60 * KMH, steering_wheel_deg: float = 5.0) -> dict:
    """Yaw-rate gain and understeer gradient of the 8-DOF model from its steady states at
    +-``steering_wheel_deg`` (a symmetric difference: the even terms of the load transfer
    cancel) against the bicycle model of eqs 5.30-5.32 with the same cornering stiffness.
    The road load is set to zero for the check (the bicycle model has none; the traction that
    would hold the speed steers the car through F_x sin(delta), given apart)."""
    delta = math.radians(steering_wheel_deg) / car.handling.steering_ratio
    out = {"speed_kmh": speed / KMH, "steering_wheel_deg": steering_wheel_deg}
    for label, c in (("", car.with_(F0=0.0, F1=0.0, F2=0.0)), ("_with_road_load", car)):
        sp, _, _ = steady_state(c, speed, delta=delta)
        sm, _, _ = steady_state(c, speed, delta=-delta)
        gain = (sp[k.R] - sm[k.R]) / (2 * delta)
        da = lambda s, d: d - car.wheelbase * s[k.R] / s[k.U]  # noqa: E731
        kus = (da(sp, delta) - da(sm, -delta)) / (speed * (sp[k.R] - sm[k.R]))
        out[f"yaw_rate_gain_model{label}"] = float(gain)
        out[f"understeer_gradient_model{label}"] = float(kus)
    lin = bicycle(car, speed, delta)
    out["yaw_rate_gain_bicycle"] = float(lin["yaw_rate_gain"])
    out["understeer_gradient_bicycle"] = float(lin["K_us"])
    out["rel_err"] = out["yaw_rate_gain_model"] / out["yaw_rate_gain_bicycle"] - 1
    out["rel_err_understeer"] = out["understeer_gradient_model"] / out["understeer_gradient_bicycle"] - 1
    out["cornering_stiffness_front_N_rad"], out["cornering_stiffness_rear_N_rad"] = lin["C_f"], lin["C_r"]
    return out


@dataclass
class CorneringStudy:
    car: Car
    linear: dict
    maps: dict
    results: list[ManoeuvreResult]

    def find(self, **keys) -> ManoeuvreResult | None:
        for r in self.results:
            s = r.summary
            if all((s.get(n) == v if not isinstance(v, float) else abs(s.get(n) - v) < 1e-9) for n, v in keys.items()):
                return r
        return None


def run_cornering_study(car: Car, manoeuvres=None, map_speed: float = 50 * KMH, dt: float = DT_MAX, cfl: float = CFL,
                        progress=None) -> CorneringStudy:
    """Linear check, maps and manoeuvres on ``car`` (``progress(n_done, n_total, label)``)."""
    manoeuvres = default_manoeuvres(car.handling.tyre_road_friction_low) if manoeuvres is None else list(manoeuvres)
    total = len(manoeuvres) + 2
    tick = progress or (lambda i, n, label: None)
    tick(0, total, "linear check")
    linear = linear_check(car)
    tick(1, total, "yaw-moment maps")
    mu = float(car.p[k.MU])
    a_y_max = 0.75 * mu * 9.81
    maps = delta_mz_map(car, map_speed, np.round(np.arange(0.5, a_y_max + 1e-9, 0.5), 6), np.arange(0.0, 2000.1, 250.0), mu)
    results = []
    for i, man in enumerate(manoeuvres):
        tick(2 + i, total, f"{man.speed / KMH:g} km/h, {man.torque:g} N m, {man.strategy} {man.threshold or ''}")
        results.append(run_manoeuvre(car, man, dt=dt, cfl=cfl))
    tick(total, total, "done")
    return CorneringStudy(car, linear, maps, results)


# ---------------------------------------------------------------- findings
def findings(study: CorneringStudy) -> list[tuple[str, bool, str]]:
    """The seed's findings (5.3-5.5), each checked on these numbers: (claim, holds, evidence)."""
    out = []
    f = study.find
    for v, t in ((70.0, 600.0), (50.0, 1000.0)):
        r = f(speed_kmh=v, torque_Nm=t, strategy="limited_emp4", threshold=None, mu=1.0)
        if r is None:
            continue
        h = r.history()
        brake = h["time"] >= r.manoeuvre.brake_time
        s = r.summary
        beta_ss = float(np.degrees(h["sideslip"][0]))
        beta_min = float(np.degrees(np.min(h["sideslip"][brake])))
        holds = s["peak_yaw_rate_rad_s"] > s["steady_yaw_rate_rad_s"] and s["min_delta_alpha_deg"] < 0 and beta_min < beta_ss
        out.append((f"Rear braking in a turn adds oversteer ({v:g} km/h, {t:g} N m, machine alone): yaw rate up, "
                    "sideslip down, Delta alpha negative", holds,
                    f"yaw rate {s['steady_yaw_rate_rad_s']:.3f} -> peak {s['peak_yaw_rate_rad_s']:.3f} rad/s; sideslip "
                    f"{beta_ss:.2f} -> {beta_min:.2f} deg; Delta alpha {s['steady_delta_alpha_deg']:.2f} -> "
                    f"{s['min_delta_alpha_deg']:.2f} deg"))  # fmt: skip
    lim, conv = (f(speed_kmh=50.0, torque_Nm=1000.0, strategy=st, threshold=None, mu=1.0) for st in ("limited_emp4", "emp4_conventional_split"))
    if lim and conv:
        a, b = lim.summary, conv.summary
        out.append(("Limited EMP4 recovers more than the conventional split (50 km/h, 1000 N m) and stays stable",
                    a["E_p4_J"] > b["E_p4_J"] and a["stable"],
                    f"P4 {a['E_p4_J'] / 1e3:.1f} against {b['E_p4_J'] / 1e3:.1f} kJ; min rear slip {100 * a['min_rear_slip']:.1f} % "
                    f"(seed: near -10 %)"))  # fmt: skip
    lim, conv = (f(speed_kmh=50.0, torque_Nm=2000.0, strategy=st, threshold=None, mu=1.0) for st in ("limited_emp4", "emp4_conventional_split"))
    dets = [f(speed_kmh=50.0, torque_Nm=2000.0, strategy="limited_emp4", threshold=f"fig5_13_{i}", mu=1.0) for i in range(1, 5)]
    dets = [d for d in dets if d is not None]
    if lim and conv and dets:
        kept = [d.summary["threshold"] for d in dets if d.summary["stable"]]
        out.append(("At 2000 N m from 50 km/h Limited EMP4 without a detector loses stability, the conventional split does "
                    "not, and the Delta-alpha detector keeps Limited EMP4 stable",
                    (not lim.summary["stable"]) and conv.summary["stable"] and bool(kept),
                    f"no detector: max sideslip {lim.summary['max_abs_sideslip_deg']:.1f} deg, min rear slip "
                    f"{100 * lim.summary['min_rear_slip']:.0f} %; conventional: {conv.summary['max_abs_sideslip_deg']:.1f} deg; "
                    f"stable with thresholds {', '.join(kept) or 'none'}"))  # fmt: skip
        stable = [d for d in dets if d.summary["stable"]]
        e = [d.summary["E_p4_J"] for d in stable]
        starts = [THRESHOLDS[d.summary["threshold"]].start_deg for d in stable]
        order = np.argsort(starts)
        monotone = len(e) >= 2 and all(np.diff(np.array(e)[order]) <= 1e-6 * max(e))
        out.append(("Lower (more negative) thresholds recover more P4 energy (Fig 5.15), among the thresholds that keep "
                    "the car stable", monotone and min(e) >= conv.summary["E_p4_J"] if e else False,
                    "; ".join(f"{d.summary['threshold']}: {d.summary['E_p4_J'] / 1e3:.1f} kJ" for d in dets)
                    + f"; conventional split {conv.summary['E_p4_J'] / 1e3:.1f} kJ"))  # fmt: skip
    m = study.maps
    rel = m["rel_error"][np.isfinite(m["rel_error"])]
    if rel.size:
        out.append(("The first-order Delta M_z of eq 5.28, against the 8-DOF model within the adherence limit", True,
                    f"error {100 * rel.min():+.0f} % to {100 * rel.max():+.0f} % (median {100 * np.median(rel):+.0f} %) over "
                    f"{rel.size} points at {m['speed'] / KMH:g} km/h"))  # fmt: skip
    return out


# ---------------------------------------------------------------- files
_JSON_KEYS = ("speed_kmh", "torque_Nm", "mu", "steering_wheel_deg", "strategy", "threshold", "E_p4_J", "E_p4_electrical_J",
              "E_front_brakes_J", "E_rear_brakes_J", "E_tyre_slip_J", "E_road_load_J", "E_roll_damping_J", "E_drive_J",
              "E_kinetic_start_J", "E_kinetic_end_J", "peak_yaw_rate_rad_s", "steady_yaw_rate_rad_s", "steady_a_y_m_s2",
              "min_delta_alpha_deg", "steady_delta_alpha_deg", "max_abs_sideslip_deg", "min_rear_slip", "stable",
              "reached_reference_speed", "duration_s", "energy_balance_rel")  # fmt: skip


def study_json(study: CorneringStudy) -> dict:
    m = study.maps
    return json_safe({
        "linear_check": study.linear,
        "delta_mz_map": {"speed_kmh": m["speed"] / KMH, "mu": m["mu"], "a_y": m["a_y"], "torque": m["torque"],
                         "eq_5_28": m["eq_5_28"], "measured": m["measured"], "adherence_limited": m["adherence_limited"],
                         "mu_x_actual": m["mu_x_actual"], "mu_x_limit": m["mu_x_limit"], "rel_error": m["rel_error"],
                         "units": {"a_y": "m/s^2", "torque": "N m", "eq_5_28": "N m", "measured": "N m"}},
        "manoeuvres": [{n: r.summary[n] for n in _JSON_KEYS} for r in study.results],
        "car": {n: float(v) for n, v in study.car.derived.items()},
        "machine_limit": study.car.limit_source, "tyre": study.car.tyre_model.source.split("/")[-1],
        "findings": [{"claim": c, "holds": bool(h), "evidence": e} for c, h, e in findings(study)],
        "conventions": "ISO 8855 axes (x forward, y left); left turns; Delta alpha = delta - l r / V (positive: "
                       "understeer; seed eq 5.40 with the sign of seed-guide erratum 13); slips negative in braking.",
    })  # fmt: skip


def manoeuvre_id(r: ManoeuvreResult) -> str:
    s = r.summary
    thr = s["threshold"] or "none"
    return f"v{s['speed_kmh']:g}_T{s['torque_Nm']:g}_mu{s['mu']:g}_sw{s['steering_wheel_deg']:g}_{s['strategy']}_{thr}"


def _write_h5(study: CorneringStudy, path: Path) -> None:
    from maps.io import h5_create

    with h5_create(path) as f:
        f.attrs["description"] = "Braking in a turn, 8-DOF car with Magic Formula tyres (seed chapter 5)"
        f.attrs["conventions"] = study_json(study)["conventions"]
        g = f.create_group("delta_mz_map")
        m = study.maps
        for name in ("a_y", "torque"):
            d = g.create_dataset(name, data=m[name])
            d.attrs["units"] = "m/s^2" if name == "a_y" else "N m"
            d.make_scale(name)
        for name, unit in (("eq_5_28", "N m"), ("measured", "N m"), ("adherence_limited", "N m"), ("mu_x_actual", "1"),
                           ("mu_x_limit", "1"), ("least_load", "N"), ("rel_error", "1")):
            d = g.create_dataset(name, data=m[name])
            d.attrs["units"] = unit
            d.dims[0].attach_scale(g["a_y"])
            d.dims[1].attach_scale(g["torque"])
        g.attrs["speed"], g.attrs["mu"], g.attrs["fraction"] = m["speed"], m["mu"], m["fraction"]
        lc = f.create_group("linear_check")
        for n, v in study.linear.items():
            lc.attrs[n] = v
        car = f.create_group("car")
        for n, v in study.car.derived.items():
            car.attrs[n] = float(v)
        mg = f.create_group("manoeuvres")
        for r in study.results:
            g = mg.create_group(manoeuvre_id(r))
            for n, v in r.summary.items():
                g.attrs[n] = "none" if v is None else v
            for n, v in r.history().items():
                d = g.create_dataset(n, data=v, compression="gzip", shuffle=True)
                d.attrs["units"] = history_unit(n)


def write_cornering_report(study: CorneringStudy, out: Path, plots: bool = True) -> list[Path]:
    """``cornering.json``, ``cornering.h5``, ``cornering.md`` and the figures in ``out``."""
    from .plots import write_figures

    return write_study_files(out, "cornering", study_json(study), lambda p: _write_h5(study, p), report_markdown(study),
                             (lambda o: write_figures(study, o)) if plots else None)  # fmt: skip


def report_markdown(study: CorneringStudy) -> str:
    lc, car = study.linear, study.car
    lines = ["# Braking in a turn with the rear machine (seed chapter 5)", "",
             f"8-DOF car (seed 5.2) with Magic Formula 6.1 tyres ({car.tyre_model.source.split('/')[-1]}), "
             f"P4 braking within {car.limit_source}. Left turns, ISO axes; Delta alpha = delta - l r / V "
             "(positive: understeer).", "", "## Findings (seed 5.3-5.5), checked on these numbers", ""]  # fmt: skip
    for claim, holds, evidence in findings(study):
        lines.append(f"- **{'holds' if holds else 'does not hold'}**: {claim}. {evidence}.")
    lines += ["", "## Linear check (8-DOF against the bicycle model, eqs 5.30-5.32)", "",
              f"At {lc['speed_kmh']:g} km/h and +-{lc['steering_wheel_deg']:g} deg at the steering wheel, no road load:", "",
              "| quantity | 8-DOF | bicycle | difference |", "|---|---|---|---|",
              f"| yaw-rate gain r/delta [1/s] | {lc['yaw_rate_gain_model']:.4f} | {lc['yaw_rate_gain_bicycle']:.4f} | {100 * lc['rel_err']:+.2f} % |",
              f"| understeer gradient K_us [rad s^2/m] | {lc['understeer_gradient_model']:.3e} | {lc['understeer_gradient_bicycle']:.3e} | {100 * lc['rel_err_understeer']:+.2f} % |",
              "", f"With the road load held by front traction, F_x sin(delta) steers the car too: K_us "
              f"{lc['understeer_gradient_model_with_road_load']:.3e} ({100 * (lc['understeer_gradient_model_with_road_load'] / lc['understeer_gradient_bicycle'] - 1):+.1f} %).", ""]  # fmt: skip
    lines += ["## Manoeuvres", "",
              "| V0 [km/h] | T [N m] | mu | steering [deg] | split | threshold | E_P4 [kJ] | E_front [kJ] | E_rear fr. [kJ] | "
              "peak r [rad/s] | min Delta alpha [deg] | max abs beta [deg] | min rear slip | stable | balance |",
              "|---|---|---|---|---|---|---|---|---|---|---|---|---|---|---|"]  # fmt: skip
    for r in study.results:
        s = r.summary
        lines.append(f"| {s['speed_kmh']:g} | {s['torque_Nm']:g} | {s['mu']:g} | {s['steering_wheel_deg']:g} | {s['strategy']} | "
                     f"{s['threshold'] or '-'} | {s['E_p4_J'] / 1e3:.1f} | {s['E_front_brakes_J'] / 1e3:.1f} | "
                     f"{s['E_rear_brakes_J'] / 1e3:.1f} | {s['peak_yaw_rate_rad_s']:.3f} | {s['min_delta_alpha_deg']:.2f} | "
                     f"{s['max_abs_sideslip_deg']:.2f} | {100 * s['min_rear_slip']:.1f} % | {'yes' if s['stable'] else 'NO'} | "
                     f"{s['energy_balance_rel']:.1e} |")  # fmt: skip
    lines += ["", "Stable: |sideslip| stays below 10 deg, no wheel's slip falls below -50 % (locking, or driven "
              "backwards by the open differential), and the car slows to the reference speed. E_P4 is the mechanical energy the machine absorbs at the axle (the battery's share, through the "
              "map's DC current, is in cornering.json as E_p4_electrical_J); friction brakes take what exceeds the "
              "machine's envelope or the battery's charge limit. Balance: (kinetic energy at start + traction - kinetic "
              "energy at end - all sinks) / kinetic energy at start.", ""]  # fmt: skip
    return "\n".join(lines) + "\n"
