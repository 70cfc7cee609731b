"""The chapter-6 study's files: ``driveability.json``, ``driveability.h5``, ``driveability.md``
and the figures; the seed's trends, checked on the numbers."""

from __future__ import annotations

from pathlib import Path

import numpy as np

from ..outputs import json_safe, write_study_files
from .study import FREQS, DriveabilityStudy

__all__ = ["findings", "study_json", "write_driveability_report"]


def _peak(h, lo=2.0, hi=30.0):
    sel = (FREQS >= lo) & (FREQS <= hi)
    i = int(np.argmax(np.abs(h[sel])))
    return float(FREQS[sel][i]), float(np.abs(h[sel][i]))


def findings(st: DriveabilityStudy) -> list[tuple[str, bool, str]]:
    g = st.gears
    out = []
    fb = [g[str(i)]["first_powertrain_Hz"] for i in range(1, 7)]
    out.append(("The first powertrain frequency (cluster B, the shuffle) rises with the engaged gear",
                all(np.diff(fb) > 0), ", ".join(f"{f:.2f}" for f in fb) + f" Hz in gears 1-6 (seed: about 4 Hz in 2nd; here {fb[1]:.2f})"))  # fmt: skip
    lf = [g[str(i)]["low_frequency_gain"] for i in range(1, 7)]
    err = max(abs(x["frf"] / x["eq_6_8"] - 1) for x in lf)
    out.append(("The low-frequency gain falls with the gear, and the FRF at 0.01 Hz equals eq 6.8",
                all(np.diff([x["frf"] for x in lf]) < 0) and err < 1e-3,
                ", ".join(f"{1e3 * x['frf']:.2f}" for x in lf) + f" (m/s^2)/(kN m) in gears 1-6; largest difference from eq 6.8 {err:.1e}"))  # fmt: skip
    me = [g[str(i)]["equivalent_mass_kg"] for i in range(1, 7)]
    out.append(("m_e falls with the gear (seed-guide erratum 15: the seed's text says it rises)", all(np.diff(me) < 0),
                ", ".join(f"{m:.0f}" for m in me) + " kg"))  # fmt: skip
    peaks = {v: _peak(h)[1] for v, h in st.speeds.items()}
    out.append(("Higher speed damps the resonances (Fig 6.9: the tyre's contact damping c_p falls with V)",
                all(np.diff(list(peaks.values())) < 0), ", ".join(f"{v} km/h: {1e3 * p:.1f}" for v, p in peaks.items()) + " (m/s^2)/(kN m) peak, 2-30 Hz, 2nd gear"))  # fmt: skip
    s = st.sensitivity
    i_half = s["factors"].index(0.5)
    i_one = s["factors"].index(1.0)
    soft = {n: (s["first_powertrain_Hz"][n][i_half], s["first_powertrain_Hz"][n][i_one]) for n in ("k_1", "k_tm")}
    out.append(("Softer DMF and engine mounts lower the first powertrain frequency (Fig 6.11)",
                all(a < b for a, b in soft.values()), "; ".join(f"{n} x0.5: {a:.2f} Hz against {b:.2f} Hz" for n, (a, b) in soft.items())))  # fmt: skip
    rt = [g[str(i)]["indexes"]["response_time_s"] for i in range(1, 7)]
    vd = [g[str(i)]["indexes"]["vdv_m_s1_75"] for i in range(1, 7)]
    out.append(("The VDV falls from 1st to 6th gear (Table 6.1)", all(np.diff(vd) < 0),
                ", ".join(f"{v:.3f}" for v in vd) + " m/s^1.75"))  # fmt: skip
    a6 = g["6"]["step"]["a_x"][-1]
    out.append(("The response time falls from 1st to 6th gear (Table 6.1)", all(np.diff(rt) < 0),
                ", ".join(f"{1e3 * r:.1f}" for r in rt) + " ms" + ("" if all(np.diff(rt) < 0) else
                f": where it rises, the 0.5 m/s^2 threshold is a larger share of the final acceleration ({a6:.2f} m/s^2 "
                "in 6th; seed-guide note: the seed's Table 6.1 car and torque are not published)")))  # fmt: skip
    p = st.p4
    f_em, _ = _peak(p["frf_emp4"], 2.0, 50.0)
    below = np.abs(p["frf_emp4"][FREQS < 10]).max() / abs(p["frf_emp4"][0])
    out.append(("With the P4 input the FRF's main resonance is near 30 Hz and it is nearly flat below 10 Hz (Figs 6.18-6.19)",
                f_em > 20 and below < 1.5,
                f"main resonance at {f_em:.1f} Hz, largest gain below 10 Hz {below:.2f} x the low-frequency gain: a rear-axle "
                "fore-aft and wind-up mode (its energy in the rear bushings, the rear tyre contact and the DMF; rotor "
                f"{p['rotor_inertia']:.4f} kg m^2 on ratio {p['model'].params['tau_em']:g}) sits near 13 Hz in this car"))  # fmt: skip
    out.append(("The FRFs at 0.01 Hz with the rear axle equal eq 6.11 (engine) and tau_em / (R m_e) (machine)",
                abs(p["low_frequency_gain_ice"] / p["eq_6_11"] - 1) < 1e-3 and abs(p["low_frequency_gain_emp4"] / p["eq_6_11_emp4"] - 1) < 1e-3,
                f"engine {p['low_frequency_gain_ice']:.5f} against {p['eq_6_11']:.5f}; machine {p['low_frequency_gain_emp4']:.5f} "
                f"against {p['eq_6_11_emp4']:.5f} (m/s^2)/(N m)"))  # fmt: skip
    rts = [x["indexes"]["response_time_s"] for x in p["split"]]
    dc = [abs(x["frf_request"][0]) for x in p["split"]]
    out.append(("Giving part of the request to the P4 machine (k > 0, eqs 6.15-6.17) shortens the response; the "
                "low-frequency gain of H_req does not depend on k", rts[-1] < rts[0] and max(dc) / min(dc) - 1 < 1e-3,
                "; ".join(f"k {x['k']:g}: {1e3 * x['indexes']['response_time_s']:.1f} ms, kick {x['indexes']['kick_m_s2']:.2f} "
                          f"m/s^2, VDV {x['indexes']['vdv_m_s1_75']:.2f}" + ("" if x["motor_within_envelope"] else
                          f" (the machine is asked {x['motor_request_Nm']:.0f} N m, above its {p['motor_torque_max_Nm']:.0f}: "
                          f"realised k {x['k_realised']:.2f})") for x in p["split"])
                + "; the machine's fast torque excites the rear-axle mode near 13 Hz: kick and VDV grow with k"))  # fmt: skip
    ad = p["active_damping"]["indexes"]
    w, o = ad["with"], ad["without"]
    out.append(("Beyond the seed: the active damping law cuts the tip-in's kick and VDV without slowing the response",
                w["kick_m_s2"] < o["kick_m_s2"] and w["vdv_m_s1_75"] < o["vdv_m_s1_75"] and w["response_time_s"] <= o["response_time_s"],
                f"kick {o['kick_m_s2']:.3f} -> {w['kick_m_s2']:.3f} m/s^2, VDV {o['vdv_m_s1_75']:.3f} -> {w['vdv_m_s1_75']:.3f} "
                f"m/s^1.75, response {1e3 * o['response_time_s']:.1f} -> {1e3 * w['response_time_s']:.1f} ms, machine peak "
                f"{p['active_damping']['motor_torque_peak_Nm']:.1f} N m"))  # fmt: skip
    return out


def study_json(st: DriveabilityStudy) -> dict:
    gears = {}
    for name, r in st.gears.items():
        gears[name] = {
            "natural_frequencies_Hz": r["natural_frequencies_Hz"], "clusters": r["clusters"],
            "first_powertrain_Hz": r["first_powertrain_Hz"],
            "modal_energy": {"springs": r["springs"], "values": r["modal_energy"]},
            "low_frequency_gain": r["low_frequency_gain"], "equivalent_mass_kg": r["equivalent_mass_kg"], "indexes": r["indexes"],
        }  # fmt: skip
    p = st.p4
    s = st.sensitivity
    return json_safe({
        **st.params, "gears": gears,
        "sensitivity": {"factors": s["factors"], "first_powertrain_Hz": s["first_powertrain_Hz"], "frequencies_Hz": s["frequencies_Hz"],
                        "step_indexes": {k: v["indexes"] for k, v in s["steps"].items()}},
        "speeds": {v: {"peak_Hz": _peak(h)[0], "peak_gain": _peak(h)[1]} for v, h in st.speeds.items()},
        "clutch_engagement": {k: st.tip["clutch"][k] for k in ("lock_time_s", "heat_J", "capacity_max_Nm", "peak_a_x_after_lock_m_s2",
                                                                 "kick_after_lock_m_s2")},
        "tip_in": {"indexes_linear": st.tip["indexes_linear"], "indexes_nonlinear": st.tip["indexes_nonlinear"],
                   "max_dmf_twist_linear_rad": float(np.max(np.abs(st.tip["twist_linear"]))),
                   "max_dmf_twist_nonlinear_rad": float(np.max(np.abs(st.tip["twist_nonlinear"])))},
        "p4": {"low_frequency_gain_ice": p["low_frequency_gain_ice"], "eq_6_11": p["eq_6_11"],
               "low_frequency_gain_emp4": p["low_frequency_gain_emp4"], "eq_6_11_emp4": p["eq_6_11_emp4"],
               "rotor_inertia_kg_m2": p["rotor_inertia"], "motor_torque_max_Nm": p["motor_torque_max_Nm"],
               "emp4_peak_Hz": _peak(p["frf_emp4"], 2.0, 50.0)[0],
               "split": [{"k": x["k"], **x["indexes"], "indexes": x["indexes"], "motor_within_envelope": x["motor_within_envelope"],
                          "motor_request_Nm": x["motor_request_Nm"], "k_realised": x["k_realised"],
                          "low_frequency_gain_request": abs(x["frf_request"][0])} for x in p["split"]],
               "active_damping": {k: p["active_damping"][k] for k in ("gain_Nm_per_m_s2", "cutoff_Hz", "reference_lag_s", "indexes",
                                                                       "motor_torque_peak_Nm", "motor_torque_rate_peak_Nm_s",
                                                                       "within_envelope", "within_rate", "largest_stable_gain")}},
        "findings": [{"claim": c, "holds": h, "evidence": e} for c, h, e in findings(st)],
    })  # fmt: skip


def _write_h5(st: DriveabilityStudy, path: Path) -> None:
    from maps.io import h5_create

    with h5_create(path) as f:
        f.attrs["description"] = "Driveability: coupled torsional-longitudinal driveline (seed chapter 6)"
        fr = f.create_dataset("frequency", data=FREQS)
        fr.attrs["units"] = "Hz"
        fr.make_scale("frequency")

        def cplx(group, name, h):
            for part, v in (("magnitude", np.abs(h)), ("phase", np.angle(h))):
                d = group.create_dataset(f"{name}_{part}", data=v)
                d.attrs["units"] = "(m/s^2)/(N m)" if part == "magnitude" else "rad"
                d.dims[0].attach_scale(fr)

        for name, r in st.gears.items():
            g = f.create_group(f"gears/{name}")
            cplx(g, "frf_damped", r["frf_damped"])
            cplx(g, "frf_undamped", r["frf_undamped"])
            g.create_dataset("natural_frequencies", data=r["natural_frequencies_Hz"]).attrs["units"] = "Hz"
            me = g.create_dataset("modal_energy", data=r["modal_energy"])
            me.attrs["units"] = "1"
            me.attrs["springs"] = r["springs"]
            for k in ("time", "a_x", "torque"):
                g.create_dataset(f"step/{k}", data=r["step"][k]).attrs["units"] = {"time": "s", "a_x": "m/s^2", "torque": "N m"}[k]
        for v, h in st.speeds.items():
            cplx(f.require_group("speeds"), f"frf_{v}kmh", h)
        t = f.create_group("tip_in")
        for k, unit in (("time", "s"), ("request", "N m"), ("engine_torque", "N m"), ("a_linear", "m/s^2"), ("a_nonlinear", "m/s^2"),
                        ("twist_linear", "rad"), ("twist_nonlinear", "rad")):  # fmt: skip
            t.create_dataset(k, data=st.tip[k]).attrs["units"] = unit
        c = f.create_group("clutch_engagement")
        for k, unit in (("time", "s"), ("capacity", "N m"), ("clutch_torque", "N m"), ("slip_speed", "rad/s"), ("a_x", "m/s^2"), ("stuck", "1")):
            c.create_dataset(k, data=st.tip["clutch"][k]).attrs["units"] = unit
        p = f.create_group("p4")
        cplx(p, "frf_ice", st.p4["frf_ice"])
        cplx(p, "frf_emp4", st.p4["frf_emp4"])
        p.create_dataset("time", data=st.p4["time"]).attrs["units"] = "s"
        for x in st.p4["split"]:
            g = p.create_group(f"split/k_{x['k']:g}")
            for k, unit in (("a_x", "m/s^2"), ("engine_torque", "N m"), ("motor_torque", "N m")):
                g.create_dataset(k, data=x[k]).attrs["units"] = unit
        ad = st.p4["active_damping"]
        g = p.create_group("active_damping")
        for k, unit in (("a_without", "m/s^2"), ("a_with", "m/s^2"), ("a_reference", "m/s^2"), ("motor_torque", "N m"), ("engine_torque", "N m")):
            g.create_dataset(k, data=ad[k]).attrs["units"] = unit


def report_markdown(st: DriveabilityStudy) -> str:
    lines = ["# Driveability: the coupled torsional-longitudinal driveline (seed chapter 6)", "",
             f"Linearised at {st.params['speed_kmh']:g} km/h; step responses of {st.params['step_torque_Nm']:g} N m of engine "
             "torque. The seed's car is confidential: a documented C-segment stand-in (vehicle/driveline/spec.py); compare "
             "trends, not values.", "", "## Findings, checked on these numbers", ""]  # fmt: skip
    for claim, holds, evidence in findings(st):
        lines.append(f"- **{'holds' if holds else 'does not hold'}**: {claim}. {evidence}.")
    c = st.tip["clutch"]
    lines += ["", "## Clutch engagement (eqs 6.2-6.3)", "",
              f"2nd gear, 20 km/h, the engine side 40 rad/s above the disc, clamp load to full ({c['capacity_max_Nm']:.0f} N m) in "
              f"0.4 s: the clutch sticks at {c['lock_time_s']:.3f} s, its facings take {c['heat_J']:.0f} J; the acceleration "
              f"peaks at {c['peak_a_x_after_lock_m_s2']:.2f} m/s^2 after the lock (kick {c['kick_after_lock_m_s2']:.2f} m/s^2).",
              "", "## Table 6.1: indexes of the step response per gear", "",
              "| index | unit | " + " | ".join(f"{g}" for g in st.gears) + " |", "|---|---|" + "---|" * len(st.gears)]  # fmt: skip
    rows = (("response time", "s", "response_time_s", "{:.4f}"), ("bump", "deg", "bump_deg", "{:.2f}"), ("kick", "m/s^2", "kick_m_s2", "{:.3f}"),
            ("stumble", "m/s^2", "stumble_m_s2", "{:.4f}"), ("VDV", "m/s^1.75", "vdv_m_s1_75", "{:.4f}"))  # fmt: skip
    for label, unit, key, fmt in rows:
        lines.append(f"| {label} | {unit} | " + " | ".join(fmt.format(r["indexes"][key]) for r in st.gears.values()) + " |")
    lines += ["", "Bump: atan of the steepest slope of the rise in (m/s^2)/s; stumble: the lowest acceleration before the "
              "response; VDV: eq 6.10 on the acceleration band-passed 1-32 Hz (2nd-order Butterworth).", "",
              "## Natural frequencies [Hz] and clusters", "", "| gear | " + " | ".join(f"mode {i}" for i in range(1, 12)) + " |",
              "|---|" + "---|" * 11]  # fmt: skip
    for g, r in st.gears.items():
        lines.append(f"| {g} | " + " | ".join(f"{f:.2f} {c}" for f, c in zip(r["natural_frequencies_Hz"], r["clusters"])) + " |")
    lines += ["", "Clusters by the spring group holding most of the mode's potential energy (eq 6.7): A chassis, B powertrain, "
              "C engine mounts, D unsprung masses.", ""]  # fmt: skip
    return "\n".join(lines) + "\n"


def write_driveability_report(st: DriveabilityStudy, out: Path, plots: bool = True) -> list[Path]:
    """``driveability.json``, ``driveability.h5``, ``driveability.md`` and the figures in ``out``."""
    from .plots import write_figures

    return write_study_files(out, "driveability", study_json(st), lambda p: _write_h5(st, p), report_markdown(st),
                             (lambda o: write_figures(st, o)) if plots else None)  # fmt: skip
