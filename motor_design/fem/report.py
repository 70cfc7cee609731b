"""fem.json, the report's finite-element section and its figures (issue 17)."""

from __future__ import annotations

import io

import numpy as np

__all__ = ["fem_data", "fem_markdown", "fem_figures"]


def _plain(x):
    if isinstance(x, dict):
        return {str(k): _plain(v) for k, v in x.items()}
    if isinstance(x, (list, tuple)):
        return [_plain(v) for v in x]
    if isinstance(x, np.ndarray):
        return x.tolist()
    if isinstance(x, np.generic):
        return x.item()
    return x


def fem_data(stage) -> dict:
    """fem.json: each compared quantity as {fem, analytic, rel_diff} (SI), then the curves."""
    r = stage.result
    mesh = r.mesh
    out = {
        "units": "SI (Wb, H, N m, A peak, rad)",
        "frame": "amplitude-invariant dq, d axis on the magnets' north pole",
        "magnetisation": r.problem.magnetisation if r.problem is not None else "radial",
        "mesh": {"elements": int(mesh.triangles.shape[1]), "nodes": int(mesh.points.shape[1]),
                 "sector_deg": float(np.degrees(mesh.angle)), "boundary": "periodic" if mesh.sign > 0 else "anti-periodic",
                 "interface_segments": int(mesh.n_band), "position_step_deg": float(np.degrees(mesh.band_step))},
        "compared": stage.compared,
        "timings_s": r.timings,
        "no_load": {"theta_e": r.no_load["theta_e"], "psi_abc": r.no_load["psi_abc"], "torque": r.no_load["torque"],
                    "theta_a": r.theta_a, "emf_harmonics_relative": r.emf_harmonics},
        "cogging": r.cogging,
        "torque_angle": {f"{k:g}": v for k, v in r.torque_angle.items()},
        "ripple": r.ripple,
        "flux_maps": r.maps,
        "inductance": r.inductance,
    }  # fmt: skip
    if stage.seed is not None:
        out["seed_table_3_14"] = stage.seed
    if stage.maps_compared is not None:
        out["operating_maps"] = {"file": "maps_fem.h5", "model": "flux_map", "source": stage.machine.source,
                                 "compared": stage.maps_compared}  # fmt: skip
    return _plain(out)


def fem_markdown(stage) -> str:
    r = stage.result
    c = stage.compared
    m = r.mesh
    L = ["## Finite-element check (2D, nonlinear)", "",
         f"The smallest symmetric sector ({np.degrees(m.angle):.0f} deg, {'periodic' if m.sign > 0 else 'anti-periodic'}), "
         f"{m.triangles.shape[1]} first-order triangles, the rotor turned on a sliding interface in steps of "
         f"{np.degrees(m.band_step):.3f} deg; M400-50A by its B-H curve, the magnets by their recoil line. "
         f"One nonlinear solve: {r.timings.get('solve_s', float('nan')):.2f} s; the flux maps "
         f"({r.maps['psi_d'].shape[0]} x {r.maps['psi_d'].shape[1]} currents): {r.timings.get('maps_s', float('nan')):.0f} s.", "",
         "Inductances beside the analytic L_d = L_q less its end winding (which a 2D field has not); torques at the "
         "best current angle, each the mean over rotor positions across the ripple's period.", "",
         "| quantity | field solution | analytic | difference |", "|---|---|---|---|"]  # fmt: skip
    names = {"psi_m": ("psi_m [mWb]", 1e3), "L_d_incremental": ("L_d incremental, no load [uH]", 1e6),
             "L_q_incremental": ("L_q incremental, no load [uH]", 1e6),
             "L_d_apparent_peak_current": ("L_d apparent at i_d = -i_max [uH]", 1e6),
             "L_q_apparent_peak_current": ("L_q apparent at i_q = i_max [uH]", 1e6),
             "psi_m_linear_iron": ("psi_m, linear iron [mWb]", 1e3),
             "L_d_linear_iron": ("L_d, linear iron [uH]", 1e6),
             "torque_peak_current": ("torque at i_max, best angle (mean) [N m]", 1.0),
             "torque_continuous_current": ("torque at i_cont, best angle [N m]", 1.0),
             "torque_maxwell_vs_arkkio": ("Maxwell stress against Arkkio at i_max [N m]", 1.0),
             "torque_dq_vs_arkkio_peak_q": ("1.5 p (psi_d i_q - psi_q i_d) against Arkkio at i_q = i_max [N m]", 1.0)}  # fmt: skip
    for k, (label, s) in names.items():
        v = c[k]
        L.append(f"| {label} | {s * v['fem']:.4g} | {s * v['analytic']:.4g} | {100 * v['rel_diff']:+.1f} % |")
    h = r.emf_harmonics
    worst = sorted(h.items(), key=lambda kv: -kv[1])[:3]
    L += ["", "- Back-EMF harmonics (of the fundamental): " + ", ".join(f"{k}th {100 * v:.1f} %" for k, v in worst) + ".",
          f"- Cogging torque {r.cogging['peak_to_peak']:.2f} N m peak to peak; torque ripple at i_max "
          f"{r.ripple['peak_to_peak']:.2f} N m ({100 * r.ripple['peak_to_peak'] / max(abs(r.ripple['mean']), 1e-12):.1f} % of the mean) "
          f"at a current angle of {np.degrees(r.ripple['beta']):.0f} deg.",
          "- Why they differ: the analytic psi_m is the linear magnetic circuit's (eq 3.35, the iron infinitely "
          "permeable) and its L_d the winding-function air-gap term and a slot-leakage permeance (and the end winding, "
          "left out here). With linear iron (mu_r 1e4) the field solution gives "
          f"L_d {100 * c['L_d_linear_iron']['rel_diff']:+.1f} % and psi_m {100 * c['psi_m_linear_iron']['rel_diff']:+.1f} % "
          "from them (psi_m: the slot openings and the magnets' edge leakage): the rest of the gap is the steel's "
          "saturation, the teeth and back iron the magnetic circuit sizes to B_max (and above it once the magnet is "
          "lengthened by eq 3.88), where the incremental permeability is low."]  # fmt: skip
    if stage.seed is not None:
        s = stage.seed
        g = s["geometry"]
        L += ["", f"### The seed's Table 3.14 machine (D_ro {g['D_ro_mm']:.0f} mm, D_so {g['D_so_mm']:.0f} mm, "
              f"L {g['L_mm']:.0f} mm, N = 2, magnet {g['l_m_mm']:.2f} mm by eq 3.88)", "",
              "| quantity | field solution | analytic | seed Table 3.10 (COMSOL) |", "|---|---|---|---|",
              f"| psi_m [mWb] | {1e3 * s['psi_m']['fem']:.2f} | {1e3 * s['psi_m']['analytic']:.2f} | {1e3 * s['psi_m']['seed_table_3_10']:.2f} |",
              f"| L_d [uH], amplitude-invariant | {1e6 * s['L_d']['fem']:.1f} | {1e6 * s['L_d']['analytic']:.1f} | "
              f"{1e6 * s['L_d']['seed_table_3_10']:.1f} (17 in the seed's power-invariant frame, x 3/2) |", "",
              f"The field solution's psi_m is {100 * s['psi_m']['rel_diff']:+.1f} % from the magnetic circuit and "
              f"{100 * s['psi_m']['rel_diff_seed']:+.1f} % from the seed's; its L_d (incremental about no load, between "
              f"-i_max/2 and +i_max/2) {100 * s['L_d']['rel_diff']:+.1f} % from the analytic (less its end winding) and "
              f"{100 * s['L_d']['rel_diff_seed']:+.1f} % from the seed's. Against the analytic the gap is the steel's "
              "saturation, as above. Against the seed: its COMSOL model's magnet length, slot and shoe shape and steel "
              "curve are not given (this machine takes the spec's shoe, slot opening and M400-50A, and eq 3.88's magnet), "
              "and its L_d depends on the frame: read as power-invariant (seed-guide erratum 7) it is 25.5 uH in "
              "this frame, read as it stands 17 uH, and the field solution lies between the two."]  # fmt: skip
    if stage.maps_compared is not None:
        mc = stage.maps_compared
        rpm = 30 / np.pi
        rows = [("peak torque [N m]", "peak_torque", 1.0), ("peak generating torque [N m]", "peak_generating_torque", 1.0),
                ("peak power [kW]", "peak_power", 1e-3), ("base speed at i_max [rpm]", "base_speed", rpm),
                ("torque at the top speed [N m]", "torque_at_max_speed", 1.0),
                ("torque at the continuous current [N m]", "continuous_current_torque", 1.0),
                ("best efficiency", "max_efficiency", 1.0), ("feasible share of the grid", "feasible_fraction", 1.0)]  # fmt: skip
        L += ["", "### Operating maps from the field solution (`maps_fem.h5`)", "",
              "The field-weakening solver run on the flux-linkage maps (bicubic tables, the end winding added), on the "
              "same grid and with the same losses as `maps.h5`: the saturated machine beside the linear dq model.", "",
              "| quantity | flux-map machine | linear dq model | difference |", "|---|---|---|---|"]  # fmt: skip
        for label, k, sc in rows:
            v = mc[k]
            L.append(f"| {label} | {sc * v['fem']:.4g} | {sc * v['analytic']:.4g} | {100 * v['rel_diff']:+.1f} % |")
        L += ["", f"Efficiency where both are feasible: the field solution's is {100 * mc['efficiency_difference_mean']:+.2f} "
              f"points from the linear model's on average ({100 * mc['efficiency_difference_min']:+.1f} to "
              f"{100 * mc['efficiency_difference_max']:+.1f}). `maps.h5` stays the design's map file (its thermal maps are "
              "built on it); `maps_fem.h5` has no thermal group."]  # fmt: skip
    return "\n".join(L) + "\n"


def fem_figures(stage) -> dict:
    """PNG figures: the field with flux lines at the peak current, the no-load waveforms and
    cogging, the torque curves and ripple, the flux-linkage maps."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    from .study import _Machine

    r = stage.result
    out = {}

    def png(fig, name):
        buf = io.BytesIO()
        fig.savefig(buf, format="png", dpi=120, bbox_inches="tight")
        plt.close(fig)
        out[name] = buf.getvalue()

    fig, ax = plt.subplots(1, 3, figsize=(15, 4))
    th = np.degrees(r.no_load["theta_e"])
    for k, n in enumerate("abc"):
        ax[0].plot(th, 1e3 * r.no_load["psi_abc"][:, k], "o-", ms=3, label=f"phase {n}")
    ax[0].set(xlabel="rotor position [deg el]", ylabel="flux linkage [mWb]", title="no load")
    ax[0].legend()
    h = r.emf_harmonics
    ax[1].bar([1] + list(h), [100.0] + [100 * v for v in h.values()])
    ax[1].set(xlabel="harmonic", ylabel="back-EMF [% of fundamental]", title="back-EMF harmonics", yscale="log")
    ax[2].plot(np.degrees(r.cogging["theta_mech"]), r.cogging["torque"], "o-", ms=3)
    ax[2].set(xlabel="rotor position [deg mech]", ylabel="torque [N m]", title="cogging over one period")
    png(fig, "fem_no_load.png")

    fig, ax = plt.subplots(1, 2, figsize=(11, 4))
    for cur, d in r.torque_angle.items():
        ax[0].plot(np.degrees(d["beta"]), d["torque"], "o-", ms=3, label=f"{cur:.0f} A")
    ax[0].set(xlabel="current angle from the q axis [deg el]", ylabel="torque [N m]", title="torque against current angle")
    ax[0].legend()
    rp = r.ripple
    ax[1].plot(np.degrees(rp["theta_e"]), rp["arkkio"], "o-", ms=3, label="Arkkio")
    ax[1].plot(np.degrees(rp["theta_e"]), rp["maxwell"], "s--", ms=3, label="Maxwell stress")
    ax[1].set(xlabel="rotor position [deg el]", ylabel="torque [N m]", title=f"ripple at {rp['current']:.0f} A")
    ax[1].legend()
    png(fig, "fem_torque.png")

    mp = r.maps
    D, Q = np.meshgrid(mp["i_d"], mp["i_q"], indexing="ij")
    fig, ax = plt.subplots(1, 3, figsize=(15, 4))
    for a, key, title in ((ax[0], "psi_d", "psi_d [mWb]"), (ax[1], "psi_q", "psi_q [mWb]"), (ax[2], "torque_arkkio", "torque [N m]")):
        scale = 1e3 if key.startswith("psi") else 1.0
        cs = a.contourf(D, Q, scale * mp[key], 20)
        fig.colorbar(cs, ax=a)
        a.set(xlabel="i_d [A]", ylabel="i_q [A]", title=title)
    png(fig, "fem_flux_maps.png")

    # the field at the peak current's best angle, position 0, with flux lines (contours of A)
    mesh = r.mesh
    m = _Machine(mesh, r.problem, r.layout, r.turns, r.paths, r.theta_a)
    b = rp["beta"]
    sol, _, _ = m.solve(0, -rp["current"] * np.sin(b), rp["current"] * np.cos(b))
    fig, ax = plt.subplots(figsize=(9, 5))
    bmag = np.hypot(*sol.B)
    tp = ax.tripcolor(sol.points[0], sol.points[1], mesh.triangles.T, facecolors=bmag, cmap="viridis", vmax=2.2)
    fig.colorbar(tp, ax=ax, label="|B| [T]")
    ax.tricontour(sol.points[0], sol.points[1], mesh.triangles.T, sol.A, 24, colors="w", linewidths=0.5)
    ax.set_aspect("equal")
    ax.set(title=f"|B| and flux lines at {rp['current']:.0f} A, {np.degrees(b):.0f} deg", xlabel="x [m]", ylabel="y [m]")
    png(fig, "fem_field.png")
    if stage.maps is not None and stage.analytic_maps is not None:
        png(_envelope_figure(stage.maps, stage.analytic_maps, plt), "fem_envelope.png")
    return out


def _envelope_figure(fem, analytic, plt):
    """The peak and continuous envelopes of both models, and the efficiency difference map."""
    rpm = 30 / np.pi
    fig, ax = plt.subplots(1, 2, figsize=(13, 4.5))
    for mp, style, label in ((analytic, "--", "linear dq model"), (fem, "-", "flux-map machine (FEM)")):
        for J, colour in ((mp.current_density_peak, "C3"), (mp.current_density_continuous, "C0")):
            k = mp.envelope_row(J)
            ax[0].plot(mp.envelope_speed * rpm, mp.envelope["torque_max"][k], style, color=colour, label=f"{label}, {J:g} A/mm^2")
            ax[0].plot(mp.envelope_speed * rpm, mp.envelope["torque_min"][k], style, color=colour)
    ax[0].axhline(0, color="k", lw=0.5)
    ax[0].set(xlabel="speed [rpm]", ylabel="shaft torque [N m]", title="torque envelopes")
    ax[0].legend(fontsize=7)
    d = 100 * (fem.grid["efficiency"] - analytic.grid["efficiency"])
    W, T = np.meshgrid(fem.speed * rpm, fem.torque, indexing="ij")
    lim = float(np.nanpercentile(np.abs(d), 98)) if np.isfinite(d).any() else 1.0  # the low-power corners would swamp the scale
    d = np.clip(d, -lim, lim)
    cs = ax[1].contourf(W, T, d, 21, cmap="RdBu", vmin=-lim, vmax=lim)
    fig.colorbar(cs, ax=ax[1], label="efficiency, FEM less linear [points]")
    ax[1].set(xlabel="speed [rpm]", ylabel="shaft torque [N m]", title="efficiency difference")
    return fig
