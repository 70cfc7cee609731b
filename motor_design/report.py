"""The design report: Markdown tables and PNG figures modelled on the seed's (Figs 3.2-3.5,
3.22, 3.33-3.35).

Functions here only read a :class:`motor_design.pipeline.DesignResult` (its stage results
and its report data, ``res.report`` and ``res.thermal_reference``) and format them; they
compute nothing. The seed's numbers come from :mod:`motor_design.seed_reference`.
"""

from __future__ import annotations

import io

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

from . import seed_reference as seed  # noqa: E402

__all__ = ["figures", "markdown_report"]

RPM = 30 / np.pi
KMH = 3.6


def _png(fig) -> bytes:
    buf = io.BytesIO()
    fig.savefig(buf, format="png", dpi=120, bbox_inches="tight")
    plt.close(fig)
    return buf.getvalue()


def fig_power_torque_history(res) -> bytes:
    """Fig 3.2: traction power, motor power and torque, vehicle speed along the cycle."""
    d, r = res.demand, res.requirements
    i = d.ratio.tolist().index(r.ratio)
    fig, ax = plt.subplots(3, 1, figsize=(9, 7), sharex=True)
    ax[0].plot(d.time, d.power_traction[i] / 1e3, lw=0.8, label="traction (wheels)")
    ax[0].plot(d.time, d.power_motor[i] / 1e3, lw=0.8, label="electric motor")
    ax[0].set_ylabel("power [kW]")
    ax[0].legend(loc="upper left")
    ax[1].plot(d.time, d.torque_motor[i], lw=0.8, color="C2")
    ax[1].set_ylabel("motor torque [N m]")
    ax[2].plot(d.time, d.speed_vehicle * KMH, lw=0.8, color="k")
    ax[2].axhline(res.spec.duty.max_electric_speed * KMH, ls="--", color="C3", label="V_max,PE")
    ax[2].set_ylabel("vehicle speed [km/h]")
    ax[2].set_xlabel("time [s]")
    ax[2].legend(loc="upper left")
    fig.suptitle(f"{r.cycle}: motor demand at rear ratio {r.ratio:g} (seed Fig 3.2)")
    for a in ax:
        a.grid(alpha=0.3)
    return _png(fig)


def fig_power_vs_speed(res) -> bytes:
    """Fig 3.3: motor power against vehicle speed and motor speed."""
    d, r = res.demand, res.requirements
    i = d.ratio.tolist().index(r.ratio)
    fig, ax = plt.subplots(1, 2, figsize=(11, 4.2))
    pe = d.speed_vehicle <= res.spec.duty.max_electric_speed * (1 + 1e-12)
    for a, x, lab in ((ax[0], d.speed_vehicle * KMH, "vehicle speed [km/h]"), (ax[1], d.speed_motor[i] * RPM, "motor speed [rpm]")):
        a.scatter(x[~pe], d.power_motor[i][~pe] / 1e3, s=3, color="0.7", label="above V_max,PE")
        a.scatter(x[pe], d.power_motor[i][pe] / 1e3, s=3, color="C0", label="pure electric")
        a.axhline(r.peak_power / 1e3, color="C3", ls="--", label=f"peak {r.peak_power / 1e3:.1f} kW")
        a.set_xlabel(lab)
        a.set_ylabel("motor power [kW]")
        a.grid(alpha=0.3)
    ax[0].axvline(res.spec.duty.max_electric_speed * KMH, color="k", lw=0.8)
    ax[0].legend(loc="lower right", fontsize=8)
    fig.suptitle("(a) against vehicle speed, (b) against motor speed (seed Fig 3.3)")
    return _png(fig)


def fig_torque_vs_speed(res) -> bytes:
    """Fig 3.4: motor torque against motor speed and vehicle speed for each ratio."""
    d = res.demand
    fig, ax = plt.subplots(2, 1, figsize=(8, 7))
    for i, ratio in enumerate(d.ratio):
        ax[0].scatter(d.speed_vehicle * KMH, d.torque_motor[i], s=2, label=f"ratio {ratio:g}")
        ax[1].scatter(d.speed_motor[i] * RPM, d.torque_motor[i], s=2, label=f"ratio {ratio:g}")
    ax[0].set_xlabel("vehicle speed [km/h]")
    ax[1].set_xlabel("motor speed [rpm]")
    for a in ax:
        a.set_ylabel("motor torque [N m]")
        a.grid(alpha=0.3)
        a.legend(markerscale=4, fontsize=8)
    fig.suptitle("Motor torque along the cycle (seed Fig 3.4)")
    return _png(fig)


def fig_hill_start(res) -> bytes:
    """Fig 3.5: hill-start torque against the ratio for several accelerations."""
    sp, hs = res.spec, res.report.requirements
    fig, ax = plt.subplots(figsize=(7, 4.5))
    for a, t in hs.hill_start_curves:
        a_kmh = a * KMH
        ax.plot(hs.hill_start_ratios, t, label=f"{a_kmh:g} km/h/s", lw=2 if np.isclose(a_kmh, sp.duty.hill_start_acceleration * KMH) else 1)
    ax.axhline(res.requirements.design_torque, color="k", ls="--", label="design torque")
    ax.set_xlabel("rear ratio tau_em [-]")
    ax.set_ylabel("motor torque [N m]")
    ax.set_title(f"Hill start on {sp.duty.hill_start_grade * 100:g} % (seed Fig 3.5)")
    ax.grid(alpha=0.3)
    ax.legend(fontsize=8)
    return _png(fig)


def fig_cross_section(res) -> bytes:
    """The cross-section with the coils coloured by phase."""
    g, lay, xs = res.geometry, res.layout, res.report.cross_section
    fig, ax = plt.subplots(figsize=(6, 6))

    def fill(poly, **kw):
        polys = [poly] if poly.geom_type == "Polygon" else list(poly.geoms)
        for p in polys:
            x, y = p.exterior.xy
            ax.fill(np.array(x) * 1e3, np.array(y) * 1e3, **kw)
            for hole in p.interiors:
                hx, hy = hole.xy
                ax.fill(np.array(hx) * 1e3, np.array(hy) * 1e3, color="white")

    fill(xs.stator, color="0.65", lw=0)
    colours = ["C3", "C2", "C0"]
    for k in range(g.slots):
        for side, coil in ((xs.coil_sides[k][0], k), (xs.coil_sides[(k - 1) % g.slots][1], k)):
            fill(side, color=colours[lay.coil_phase[coil]], alpha=0.85 if lay.coil_sign[coil] > 0 else 0.45, lw=0)
    fill(xs.rotor_core, color="0.5", lw=0)
    fill(xs.shaft, color="0.3", lw=0)
    for j, mag in enumerate(xs.magnets):
        fill(mag, color="navy" if j % 2 == 0 else "steelblue", lw=0)
    ax.set_aspect("equal")
    ax.set_xlabel("x [mm]")
    ax.set_ylabel("y [mm]")
    phases = "".join("ABC"[i] for i in lay.coil_phase)
    ax.set_title(f"{g.slots} slots / {g.poles} poles, coils {phases}\nD_so {2e3 * g.R_so:.1f} mm, D_ro {2e3 * g.R_ro:.1f} mm, L {1e3 * g.L:.0f} mm")
    return _png(fig)


def fig_circle_diagram(res) -> bytes:
    """Fig 3.22: current circles, voltage ellipses (with R_s) at several speeds, torque
    curves, the MTPA locus and the peak envelope's trajectory coloured by mode."""
    c = res.report.maps.circle
    fig, ax = plt.subplots(figsize=(7.5, 6.5))
    t = np.linspace(0, 2 * np.pi, 361)
    for i, ls, lab in ((c.current_peak, "-", "peak"), (c.current_continuous, "--", "continuous")):
        ax.plot(i * np.cos(t), i * np.sin(t), "k", ls=ls, lw=1.2, label=f"current limit, {lab}")
    cmap = plt.get_cmap("plasma")
    for k, (w, x, y) in enumerate(c.ellipses):
        ax.plot(x, y, color=cmap(k / max(len(c.ellipses), 1)), lw=1, label=f"voltage limit {w * RPM:.0f} rpm")
    lim = c.extent
    for j, (torque, i_q) in enumerate(c.torque_curves):
        label = None if j else f"constant torque, {', '.join(f'{t:.0f}' for t, _ in c.torque_curves)} N m (and generating)"
        ax.plot(c.torque_i_d, i_q, color="0.6", lw=0.6, label=label)
        ax.plot(c.torque_i_d, -i_q, color="0.6", lw=0.6)
    ax.plot(c.mtpa_i_d, c.mtpa_i_q, "g", lw=1.5, label="MTPA")
    for mode, colour, name in ((1, "C0", "mode I"), (2, "C1", "mode II"), (3, "C3", "mode III")):
        sel = c.trajectory_mode == mode
        if sel.any():
            ax.plot(c.trajectory_i_d[sel], c.trajectory_i_q[sel], "o", ms=2.5, color=colour, label=f"envelope, {name}")
    ax.plot(c.centre_i_d, 0, "kx", ms=8, label="C = -psi_m / L_d")
    ax.set_xlim(-lim, 0.35 * lim)
    ax.set_ylim(-lim, lim)
    ax.set_aspect("equal")
    ax.axhline(0, color="k", lw=0.5)
    ax.axvline(0, color="k", lw=0.5)
    ax.set_xlabel("i_d [A peak]")
    ax.set_ylabel("i_q [A peak]")
    ax.set_title("Circle diagram (seed Fig 3.22), amplitude-invariant, R_s included")
    ax.legend(fontsize=7, loc="lower left")
    return _png(fig)


def figures(res) -> dict[str, bytes]:
    """PNG figures by file name."""
    from maps.plots import map_figures

    out = {}
    if res.requirements is not None:
        out["fig_3_2_demand_history.png"] = fig_power_torque_history(res)
        out["fig_3_3_power_vs_speed.png"] = fig_power_vs_speed(res)
        out["fig_3_4_torque_vs_speed.png"] = fig_torque_vs_speed(res)
        out["fig_3_5_hill_start.png"] = fig_hill_start(res)
    if res.geometry is not None:
        out["cross_section.png"] = fig_cross_section(res)
    if res.maps is not None:
        out["fig_3_22_circle_diagram.png"] = fig_circle_diagram(res)
        out.update(map_figures(res.maps))
    if res.thermal is not None:
        out.update(_thermal_figures(res))
    return out


# --------------------------------------------------------------------------- Markdown


def _row(*cells) -> str:
    return "| " + " | ".join(str(c) for c in cells) + " |"


def _table(header, rows) -> list[str]:
    return [_row(*header), _row(*["---"] * len(header)), *[_row(*r) for r in rows], ""]


def _pct(ours, ref) -> str:
    return f"{(ours / ref - 1) * 100:+.1f} %"


def _sci(x: float) -> str:
    """1.72e-8 rather than 1.72e-08."""
    text = f"{x:.3g}"
    if "e" not in text:
        return text
    mantissa, exponent = text.split("e")
    return f"{mantissa}e{int(exponent)}"


def _cycles_section(res) -> list[str]:
    rows = [[name, f"{s.duration:.0f}", f"{s.distance / 1e3:.2f}", f"{s.mean_speed * KMH:.1f}", f"{s.max_speed * KMH:.1f}",
             f"{s.min_acceleration:.2f}", f"{s.max_acceleration:.2f}"] for name, s in res.report.requirements.cycles]  # fmt: skip
    nedc = seed.TABLE_3_1["nedc"]
    lines = ["## Driving cycles (seed Table 3.1)", ""]
    lines += _table(["cycle", "duration s", "km", "mean km/h", "max km/h", "min m/s^2", "max m/s^2"], rows)
    lines += [f"The seed's NEDC row ({nedc['distance'] / 1e3:.2f} km, {nedc['min_acceleration']:.2f}/{nedc['max_acceleration']:.2f} "
              "m/s^2) does not match the regulation cycle; the row above is the regulation NEDC.", ""]  # fmt: skip
    return lines


def _requirements_section(res) -> list[str]:
    sp, r = res.spec, res.requirements
    lines = ["## Requirements (seed 3.2)", "", f"Cycle `{r.cycle}`, rolling radius {sp.vehicle.rolling_radius:.3f} m. "
             f"Vehicle: {sp.vehicle.notes}", ""]  # fmt: skip
    rows = []
    for k, ratio in enumerate(r.ratios):
        rows.append([f"{ratio:g}", f"{r.max_speed_by_ratio[k] * RPM:.0f}",
                     f"{seed.TABLE_3_2_MAX_SPEED.get(int(ratio), float('nan')) * RPM:.0f}",
                     f"{r.base_speed_by_ratio[k] * RPM:.0f}",
                     f"{seed.TABLE_3_3_BASE_SPEED.get(int(ratio), float('nan')) * RPM:.0f}",
                     f"{r.peak_torque_cycle_by_ratio[k]:.1f}", f"{r.hill_start_torque_by_ratio[k]:.1f}"])  # fmt: skip
    lines += _table(["ratio", "max speed rpm", "seed Tab 3.2", "base speed rpm", "seed Tab 3.3",
                     "cycle peak torque N m", "hill-start torque N m"], rows)  # fmt: skip
    radius = seed.IMPLIED_ROLLING_RADIUS
    lines += [f"Seed Table 3.2 implies a rolling radius of {radius['table_3_2']:.3f} m, Tables 3.3 and 3.4 one of "
              f"{radius['table_3_3']:.3f} m; one radius cannot reproduce both (see the notes in the example spec).", ""]  # fmt: skip
    t34 = seed.TABLE_3_4
    rows = [
        ["peak power at V <= V_max,PE [kW]", f"{r.peak_power / 1e3:.1f}", f"{t34['peak_power'] / 1e3:.0f}", _pct(r.peak_power, t34["peak_power"])],
        ["peak torque, cycle [N m]", f"{r.peak_torque_cycle:.1f}", f"{t34['peak_torque']:.0f}", _pct(r.peak_torque_cycle, t34["peak_torque"])],
        ["peak torque, hill start [N m]", f"{r.hill_start_torque:.1f}", "", ""],
        ["design torque [N m]", f"{r.design_torque:.1f}", f"{t34['peak_torque']:.0f}", _pct(r.design_torque, t34["peak_torque"])],
        ["nominal power [kW]", f"{r.nominal_power / 1e3:.1f}", f"{t34['nominal_power'] / 1e3:.0f}", _pct(r.nominal_power, t34["nominal_power"])],
        ["nominal torque [N m]", f"{r.nominal_torque:.1f}", f"{t34['nominal_torque']:.0f}", _pct(r.nominal_torque, t34["nominal_torque"])],
        ["base speed [rpm]", f"{r.base_speed * RPM:.0f}", f"{t34['base_speed'] * RPM:.0f}", _pct(r.base_speed, t34["base_speed"])],
        ["max speed [rpm]", f"{r.max_speed * RPM:.0f}", f"{t34['max_speed'] * RPM:.0f}", _pct(r.max_speed, t34["max_speed"])],
        [f"torque at {r.top_speed_check * KMH:.0f} km/h [N m]", f"{r.torque_at_top_speed:.1f}", f"{t34['torque_at_top_speed']:.0f}",
         _pct(r.torque_at_top_speed, t34["torque_at_top_speed"])],
        ["max acceleration, eq 3.13 [km/h/s]", f"{r.max_acceleration * KMH:.2f}", f"{t34['max_acceleration'] * KMH:.1f}",
         _pct(r.max_acceleration, t34["max_acceleration"])],
        ["0-50 km/h, torque and power limited [s]", f"{r.time_0_50:.2f}", f"< {seed.SECTION_3_2_1['time_0_50_max']:g}", ""],
    ]  # fmt: skip
    lines += ["### Table 3.4", ""] + _table(["quantity", "this design", "seed", "difference"], rows)
    chk = r.checks
    lines += [f"Checks: hill start {'passes' if chk['hill_start'] else 'FAILS'} "
              f"({r.hill_start_torque:.1f} N m needed, {r.design_torque:.1f} N m designed); "
              f"0-50 km/h {'passes' if chk['acceleration_0_50'] else 'FAILS'} ({r.time_0_50:.2f} s, limit {r.time_0_50_max:g} s).", ""]  # fmt: skip
    return lines


def _three_tables(key: str) -> str:
    """A dimension of seed Tables 3.8 (Hanselman), 3.9 (FEM-corrected) and 3.14 (final) [mm]."""
    return ", ".join(f"{t[key] * 1e3:.0f} (Tab {n})" for n, t in (("3.8", seed.TABLE_3_8), ("3.9", seed.TABLE_3_9), ("3.14", seed.TABLE_3_14)))


def _sizing_section(res) -> list[str]:
    g0, t37 = res.geometry_sized, seed.TABLE_3_7
    rows = [
        ["rotor outer diameter D_ro [mm]", f"{2e3 * g0.R_ro:.1f}", _three_tables("D_ro")],
        ["stator outer diameter D_so [mm]", f"{2e3 * g0.R_so:.1f}", _three_tables("D_so")],
        ["stack length L [mm]", f"{1e3 * g0.L:.1f}", f"{seed.TABLE_3_8['L'] * 1e3:.0f}"],
        ["bore radius R_si [mm]", f"{1e3 * g0.R_si:.2f}", ""],
        ["slot-bottom radius R_sb [mm]", f"{1e3 * g0.R_sb:.2f}", ""],
        ["shaft radius R_ri [mm]", f"{1e3 * g0.R_ri:.2f}", ""],
        ["back-iron width w_bi [mm]", f"{1e3 * g0.w_bi:.2f}", ""],
        ["tooth width w_tb [mm]", f"{1e3 * g0.w_tb:.2f}", ""],
        ["shoe depth d_1 + d_2 [mm]", f"{1e3 * (g0.d_1 + g0.d_2):.2f}", ""],
        ["winding depth d_3 [mm]", f"{1e3 * g0.d_3:.2f}", ""],
        ["slot area A_s [mm^2]", f"{1e6 * g0.A_s:.1f}", ""],
        ["magnet length l_m [mm]", f"{1e3 * g0.l_m:.2f}", f"{t37['l_m'] * 1e3:g}"],
        ["Carter coefficient k_c", f"{g0.k_c:.4f}", ""],
        ["magnet leakage factor k_ml", f"{g0.k_ml:.4f}", ""],
        ["permeance coefficient P_c", f"{g0.P_c:.3f}", f"{seed.PERMEANCE_COEFFICIENT:g}"],
        ["air-gap flux density B_g [T]", f"{g0.B_g:.3f}", ""],
        ["tooth / back-iron flux density [T]", f"{g0.B_tooth:.2f} / {g0.B_back_iron:.2f}", f"B_max {t37['B_max']:g}"],
        ["winding factor k_w1 (star of slots)", f"{g0.k_w1:.4f}", f"eq 3.53 gives {seed.EQ_3_53_WINDING_FACTOR:g}"],
        ["torque at J_max [N m]", f"{g0.torque:.2f}", f"{seed.TABLE_3_8['torque']:g}"],
        ["shear stress [kN/m^2]", f"{g0.shear_stress / 1e3:.1f}", f"{seed.TABLE_3_13['shear_stress_expected'] / 1e3:g} target"],
    ]  # fmt: skip
    return ["## Sizing (seed 3.4, Hanselman)", ""] + _table(["quantity", "sized", "seed"], rows)


def _winding_section(res) -> list[str]:
    sp, r, g0, g, e, lay = res.spec, res.requirements, res.geometry_sized, res.geometry, res.parameters, res.layout
    lines = ["## Winding and electrical parameters (seed 3.5.3)", ""]
    lines += [f"Layout (star of slots, tooth coils): coils `{''.join('ABC'[i] for i in lay.coil_phase)}` with "
              f"polarity `{' '.join('+' if s > 0 else '-' for s in lay.coil_sign)}`, k_w1 = {float(lay.winding_factor()):.4f}.", ""]  # fmt: skip
    if sp.motor.optimise_magnet_length:
        lines += [f"Magnet length for psi_m / L_d = i_max (eq 3.88): l_m = {1e3 * g.l_m:.3f} mm "
                  f"(from {1e3 * g0.l_m:.2f} mm); B_g = {g.B_g:.3f} T, teeth {g.B_tooth:.2f} T, "
                  f"back iron {g.B_back_iron:.2f} T, torque at J_max {g.torque:.1f} N m.", ""]  # fmt: skip
    n_rule, a_rule = res.turns_rule
    fixed = sp.motor.turns_per_coil is not None
    lines += [f"Turns: the base-speed rule gives N/a = {res.turns_exact:.3f} exactly, so N = {n_rule} turns per coil "
              f"on a = {a_rule} parallel path(s); {'the spec fixes' if fixed else 'used:'} N = {e.turns_per_coil}, "
              f"a = {e.parallel_paths}. Base speed at i_max: {e.base_speed * RPM:.0f} rpm "
              f"(target {r.base_speed * RPM:.0f} rpm); at the continuous current {e.base_speed_continuous * RPM:.0f} rpm.", ""]  # fmt: skip
    lines += [f"Torque at J_max: {g.torque:.1f} N m by the sizing equation ({sp.motor.sizing_torque_model}), "
              f"{e.torque_dq_peak:.1f} N m by the dq model (3/2 p psi_m i_max). Eq 3.52 takes the flat-top B_g at "
              f"R_ro where the dq torque takes its fundamental at R_si: the ratio is (4/pi) sin(alpha_m pi/2) "
              f"R_si/R_ro = {res.report.fundamental_ratio:.3f} for the flux of the "
              "same magnets, which is why the seed found Hanselman's sizing conservative against FEM (Fig 3.10).", ""]  # fmt: skip
    t10, t14 = seed.TABLE_3_10, seed.TABLE_3_14
    ind = e.inductance
    rows = [
        ["psi_m [mWb]", f"{e.psi_m * 1e3:.2f}", f"{t10['psi_m'] * 1e3:.2f} (Tab 3.10)"],
        ["L_d = L_q [uH]", f"{e.L_d * 1e6:.2f}", f"{t10['L_d'] * 1e6:.2f} (Tab 3.10 x 3/2)"],
        ["  air gap, fundamental [uH]", f"{ind.air_gap_fundamental * 1e6:.2f}", ""],
        ["  air gap, harmonic leakage [uH]", f"{ind.air_gap_harmonic * 1e6:.2f}", ""],
        ["  slot and tooth-tip leakage [uH]", f"{ind.slot * 1e6:.2f}", ""],
        ["  end winding [uH]", f"{ind.end_winding * 1e6:.3f}", ""],
        [f"R_s at {e.resistance_temperature_C:g} degC [mOhm]", f"{e.R_s * 1e3:.3f}", f"{t14['R_ph'] * 1e3:.2f} (Tab 3.14)"],
        ["end-turn length per end [mm]", f"{e.end_turn_length * 1e3:.1f}", ""],
        ["i_max peak / rms [A]", f"{e.i_max:.0f} / {e.i_max / np.sqrt(2):.0f}",
         f"{seed.PEAK_CURRENT_TRANSIENT:.0f} / {t14['current_transient_rms']:.0f} (Tab 3.14)"],
        ["i_cont peak / rms [A]", f"{e.i_cont:.0f} / {e.i_cont / np.sqrt(2):.0f}",
         f"{seed.PEAK_CURRENT_CONTINUOUS:.0f} / {t14['current_continuous_rms']:.0f} (Tab 3.14)"],
        ["characteristic current psi_m/L_d [A]", f"{e.characteristic_current:.0f}", ""],
        ["peak phase voltage [V]", f"{e.V_max:.2f}", _modulation_note(sp.supply.modulation, sp.supply.dc_voltage)],
    ]  # fmt: skip
    return lines + _table(["quantity", "this design", "seed"], rows)


def _mass_section(res) -> list[str]:
    mesh, sp, t14 = res.mesh, res.spec, seed.TABLE_3_14
    rows = [[p.name, f"{p.mass:.2f}", f"{p.inertia_axis * 1e4:.2f}"] for p in mesh.parts]
    rows.append(["**total (active parts)**", f"**{mesh.mass:.2f}**", ""])
    lines = ["## Masses and inertia (trimesh)", ""] + _table(["part", "mass kg", "J about axis 1e-4 kg m^2"], rows)
    lines += [f"Rotor inertia J_em = {mesh.rotor_inertia:.5f} kg m^2 (the requirements assumed "
              f"{sp.vehicle.motor_inertia:.5f}). Seed Table 3.14 gives {t14['mass']:g} kg from Motor-CAD, which also counts "
              f"the housing, bearings and end caps that are not modelled here: {mesh.mass:.1f} kg of "
              f"active parts is {_pct(mesh.mass, t14['mass'])} against it.", ""]  # fmt: skip
    return lines


def _maps_section(res) -> list[str]:
    m, mp, rep = res.machine, res.maps, res.report.maps
    bs, t13, t14 = rep.base_speeds, seed.TABLE_3_13, seed.TABLE_3_14
    i_cont = rep.current_continuous
    rows = [
        ["peak torque [N m]", f"{rep.peak_torque:.2f}", f"{t14['torque_transient']:g} (Tab 3.14)"],
        ["continuous torque [N m]", f"{rep.continuous_torque:.2f}", f"{t14['torque_continuous']:g} (Tab 3.14)"],
        ["peak power [kW]", f"{rep.peak_power / 1e3:.2f}", f"{t13['power_transient'] / 1e3:g} (Tab 3.13)"],
        ["continuous power [kW]", f"{rep.continuous_power / 1e3:.2f}", f"{t13['power_continuous'] / 1e3:g} (Tab 3.13)"],
        ["base speed, peak [rpm]", f"{bs.peak * RPM:.0f} (R_s = 0: {bs.peak_without_resistance * RPM:.0f})", f"{t14['base_speed_transient'] * RPM:.0f} (Tab 3.14)"],
        ["base speed, continuous [rpm]", f"{bs.continuous * RPM:.0f} (R_s = 0: {bs.continuous_without_resistance * RPM:.0f})",
         f"{t14['base_speed_continuous'] * RPM:.0f} (Tab 3.14)"],
        [f"torque at {rep.speed_max * RPM:.0f} rpm [N m]", f"{rep.torque_at_max_speed:.2f}",
         f"{t13['torque_at_max_speed']:g} at {t14['max_speed'] * RPM:.0f} rpm (Tab 3.13)"],
        ["generating torque at max speed [N m]", f"{rep.generating_torque_at_max_speed:.2f}", ""],
        ["max current, peak / continuous [A rms]", f"{m.i_max / np.sqrt(2):.0f} / {i_cont / np.sqrt(2):.0f}",
         f"{t14['current_transient_rms']:.0f} / {t14['current_continuous_rms']:.0f} (Tab 3.14)"],
        ["characteristic current psi_m/L_d [A peak]", f"{rep.characteristic_current:.0f}", f"{seed.PEAK_CURRENT_TRANSIENT:.0f} (= i_max, eq 3.88)"],
    ]  # fmt: skip
    modes = {1: "MTPA", 2: "current+voltage", 3: "MTPV"}
    used = ", ".join(f"{modes[k]} {n}" for k, n in rep.envelope_modes)
    out = ["## Field weakening and maps (seed 3.5.2, 3.5.4)", ""]
    t_cu = mp.machine.get("resistance_temperature_C")
    at = f" at {t_cu:g} degC" if t_cu is not None else ""
    out += [f"Peak phase voltage {m.V_max:.2f} V ({_modulation_note(res.spec.supply.modulation, res.spec.supply.dc_voltage)}); R_s = {m.R_s * 1e3:.3f} mOhm{at} is included in the voltage limit (eq 3.71); "
            "the seed's circle diagram neglects it (eq 3.73), which is the 'R_s = 0' figure.", ""]  # fmt: skip
    out += _table(["quantity", "this machine", "seed"], rows)
    out += [f"Envelope points by mode at the peak current: {used}. Grid {len(mp.speed)} x {len(mp.torque)}, "
            f"{100 * rep.feasible_fraction:.1f} % feasible. Iron loss {'included' if m.has_iron else 'not modelled (no iron data)'}; "
            "the inverter is ideal (DC power = 3/2 (v_d i_d + v_q i_q)). Maps are in `maps.h5`.", ""]  # fmt: skip
    return out


def _models_section(res) -> list[str]:
    rows = []
    if res.geometry is not None:
        cu = res.spec.motor.conductor_material()
        rows += [
            ["sizing", "Hanselman magnetic circuit, seed eqs 3.29-3.52 (R_si = R_ro + g, tau_s = R_si theta_s); rotor radius by brentq"],
            ["winding factor", "star of slots over the actual double-layer layout (not eq 3.53)"],
            ["psi_m", "k_w1 N_ph B_g1 D L / p with B_g1 = (4/pi) B_g sin(alpha_m pi/2) (seed eqs 3.23-3.24)"],
            ["L_d = L_q, air gap", "winding functions of the layout, gap k_c (g + l_m/mu_r) (Lipo 2012, ch. 2)"],
            ["slot and tooth-tip leakage", "permeance factors of Pyrhonen et al. 2008, sec 4.3 (tooth tip eq 4.63 with g + l_m/mu_r)"],
            ["end winding", "circular loop mu_0 N^2 r (ln(8r/a) - 7/4) per tooth coil (Grover 1946)"],
            ["R_s", f"seed eq 3.94; end turn pi/2 (w_tb + w_c) per end; {cu.name} {_sci(cu.resistivity_20C)} Ohm m, "
                    f"+{cu.temp_coeff * 100:.3g} %/K"],
            ["turns", "largest N/a not above the ratio that puts (0, i_max) on the voltage limit at the base speed"],
        ]  # fmt: skip
    if res.maps is not None:
        rows += [
            ["field weakening", "dq model with R_s (eq 3.71); MTPA / current+voltage / MTPV by CasADi Newton on the optimality conditions"],
            ["iron loss", "Bertotti k_h B^alpha f + k_e B^2 f^2 + k_a B^1.5 f^1.5 (eq 3.92), teeth and yoke, B scaled by the air-gap flux linkage"],
            ["DC current", "3/2 (v_d i_d + v_q i_q) / V_DC (eq 3.91), ideal inverter"],
        ]  # fmt: skip
    return ["## Models and sources", ""] + _table(["quantity", "model"], rows) if rows else []


def markdown_report(res, meta: dict, figure_names: list[str]) -> str:
    """A readable report of the design stages run."""
    sp = res.spec
    lines = [f"# Motor design report: {sp.name}", "", sp.description, ""]
    lines += [f"- generator: {meta.get('generator', '')}", f"- spec sha256: `{meta.get('spec_sha256', '')}`",
              f"- stages run: {', '.join(res.stages_run)}", ""]  # fmt: skip
    if res.warnings:
        lines += ["**Warnings**", ""] + [f"- {w}" for w in res.warnings] + [""]
    if res.requirements is not None:
        lines += _cycles_section(res) + _requirements_section(res)
    if res.geometry_sized is not None:
        lines += _sizing_section(res)
    if res.geometry is not None and res.parameters is not None:
        lines += _winding_section(res)
    if res.mesh is not None:
        lines += _mass_section(res)
    if res.maps is not None:
        lines += _maps_section(res)
    if res.thermal is not None:
        lines += _thermal_section(res)
    if res.fem is not None:
        from .fem.report import fem_markdown

        lines += [fem_markdown(res.fem)]
    lines += _models_section(res)
    if figure_names:
        lines += ["## Figures", ""] + [f"![{n}]({n})" for n in figure_names] + [""]
    return "\n".join(lines)


# --------------------------------------------------------------------------- thermal


def _thermal_figures(res) -> dict[str, bytes]:
    th, mp = res.thermal, res.maps
    out = {}
    # Fig 3.33: study points on the envelope
    fig, ax = plt.subplots(figsize=(7, 4.5))
    kp = mp.envelope_row(mp.current_density_peak)
    ax.plot(mp.speed * RPM, mp.envelope["torque_max"][kp], "k", lw=1.5, label="peak envelope")
    ax.plot(mp.speed * RPM, mp.envelope["torque_min"][kp], "k", lw=1.5)
    ax.plot(mp.speed * RPM, th.continuous_torque_max, "C3", lw=2, label="thermal continuous limit")
    ax.plot(mp.speed * RPM, th.continuous_torque_min, "C3", lw=2)
    pts = th.maps.points
    ax.plot(pts[:, 0] * RPM, pts[:, 1], "o", ms=4, color="C0", label="study points")
    ax.set_xlabel("speed [rpm]")
    ax.set_ylabel("torque [N m]")
    ax.set_title("Thermal study points (seed Fig 3.33) and the continuous rating")
    ax.grid(alpha=0.3)
    ax.legend(fontsize=8)
    out["fig_3_33_study_points.png"] = _png(fig)
    # Fig 3.35: winding K and tau maps
    fig, ax = plt.subplots(1, 2, figsize=(12, 4.5), layout="constrained")  # the colour bars' labels clear of the next panel
    for a, data, label in ((ax[0], th.maps.winding_K, "K [K/W]"), (ax[1], th.maps.winding_tau / 60, "tau [min]")):
        cs = a.contourf(mp.speed * RPM, mp.torque, data.T, levels=20, cmap="viridis")
        fig.colorbar(cs, ax=a, label=label)
        a.set_xlabel("speed [rpm]")
        a.set_ylabel("torque [N m]")
        a.set_facecolor("0.85")
    ax[0].set_title("Winding hot spot: thermal gain K (seed Fig 3.35a)")
    ax[1].set_title("Winding hot spot: time constant (seed Fig 3.35b)")
    out["fig_3_35_K_tau.png"] = _png(fig)
    # Fig 3.34: transient of the most stressed continuous point
    ref = res.thermal_reference
    if ref is not None and ref.stressed is not None:
        pt = ref.stressed.response
        t = pt.times
        fig, ax = plt.subplots(figsize=(8, 4.5))
        ax.plot(t / 60, pt.hot_spot, "C3", label="winding hot spot (network)")
        ax.plot(t / 60, pt.magnet, "C0", label="magnet (network)")
        for part, first, colour in (("winding", pt.first_order_winding, "C3"), ("magnet", pt.first_order_magnet, "C0")):
            ax.plot(t / 60, first, ls="--", color=colour, label=f"first order, {part}")
        ax.axhline(res.spec.cooling.winding_limit_C, color="C3", lw=0.8, ls=":", label=f"winding limit {res.spec.cooling.winding_limit_C:g} degC")
        ax.axhline(res.spec.cooling.magnet_limit_C, color="C0", lw=0.8, ls=":", label=f"magnet limit {res.spec.cooling.magnet_limit_C:g} degC")
        ax.set_xlabel("time [min]")
        ax.set_ylabel("temperature [degC]")
        ax.set_title(f"{pt.torque:.0f} N m at {pt.speed * RPM:.0f} rpm from the no-load state (seed Fig 3.34)")
        ax.grid(alpha=0.3)
        ax.legend(fontsize=8)
        out["fig_3_34_transient.png"] = _png(fig)
    return out


def _seed_point_explanation(res, pt) -> str:
    """Why the seed point's temperatures differ from the seed's Motor-CAD ones: every value
    from the result, the spec and :mod:`seed_reference`."""
    r, c, d, t14 = pt.response, res.spec.cooling, res.thermal.network.details, seed.TABLE_3_14
    rise = r.steady_winding_no_magnet_loss - r.base_winding
    per_watt = rise / max(pt.p_copper, 1e-9)
    seed_per_watt = seed.WINDING_RISE_CONTINUOUS / seed.COPPER_LOSS_CONTINUOUS
    verdict = "better than the seed's Motor-CAD model evidently did" if per_watt < seed_per_watt else "no better than the seed's Motor-CAD model"
    return (
        f"The seed's Motor-CAD model gives {t14['winding_steady_C']:g} degC (winding) and {t14['magnet_steady_C']:g} degC "
        f"(magnet) at this point, with Joule and iron loss only; without magnet loss the network here gives "
        f"{r.steady_winding_no_magnet_loss:.0f} and {r.steady_magnet_no_magnet_loss:.0f} degC ({r.steady_winding:.0f} and "
        f"{r.steady_magnet:.0f} degC with the {pt.p_magnet:.0f} W magnet-loss estimate). The seed states neither its losses "
        "at the point nor its housing, jacket, impregnation and interface data. Per watt of copper loss, its "
        f"{seed.WINDING_RISE_CONTINUOUS:.0f} K winding rise for the about {round(seed.COPPER_LOSS_CONTINUOUS, -1):.0f} W that "
        f"{t14['R_ph'] * 1e3:.2f} mOhm and {t14['current_continuous_rms']:.0f} A give is about {seed_per_watt:.1f} K/W; "
        f"here the rise is {rise:.0f} K for {pt.p_copper:.0f} W of copper and {pt.p_iron:.0f} W of iron loss, "
        f"{per_watt:.2f} K per copper watt: the network's slot ({d['k_winding_equivalent']:.2f} W/(m K) impregnated "
        f"winding, {c.liner_thickness * 1e3:g} mm liner), {c.interface_gap * 1e3:g} mm interface gaps and a water jacket of "
        f"{d['h_water'] / 1e3:.0f} kW/(m^2 K) ({c.coolant_flow * 60e3:g} l/min in one {c.jacket_channel_width * 1e3:g} x "
        f"{c.jacket_channel_height * 1e3:g} mm channel, {d['Re_water']:.0f} Reynolds) conduct {verdict}. The machine "
        f"also differs: D_ro is the Hanselman {2e3 * res.geometry.R_ro:.0f} mm, not the seed's FEM-corrected "
        f"{t14['D_ro'] * 1e3:.0f} mm."
    )


def _thermal_section(res) -> list[str]:
    th, sp, summ, ref = res.thermal, res.spec, res.report.thermal, res.thermal_reference
    net, t14 = th.network, seed.TABLE_3_14
    lines = ["## Thermal (seed 3.6)", ""]
    lines += [f"Lumped network of {net.n} nodes built from the geometry ({', '.join(summ.nodes)}), "
              f"coolant {sp.cooling.coolant_inlet_C:g} degC at {sp.cooling.coolant_flow * 60e3:g} l/min "
              f"(water-side h = {net.details['h_water']:.0f} W/(m^2 K), Re = {net.details['Re_water']:.0f}), "
              f"air {sp.cooling.ambient_air_C:g} degC; equivalent slot conductivity {net.details['k_winding_equivalent']:.2f} W/(m K). "
              f"Magnet loss model: {sp.cooling.magnet_loss_model}"
              + (f", magnets cut into {sp.motor.magnet_segments_circumferential} x {sp.motor.magnet_segments_axial} pieces per pole "
                 f"(across the pole x along the stack); the loss is in the map file's p_loss, DC current and efficiency "
                 f"(schema 1.1), the seed counts none" if sp.cooling.magnet_loss_model != "none" else "")
              + ".", ""]  # fmt: skip
    for pt in ref.points:
        r = pt.response
        lines += [f"- {pt.label}: {r.torque:.1f} N m at {r.speed * RPM:.0f} rpm, losses {r.loss:.0f} W "
                  f"(copper {pt.p_copper:.0f}, iron {pt.p_iron:.0f}, magnet {pt.p_magnet:.0f}); steady winding hot spot "
                  f"{r.steady_winding:.0f} degC, magnet {r.steady_magnet:.0f} degC"
                  + (f" (seed Table 3.14: {t14['winding_steady_C']:g} and {t14['magnet_steady_C']:g} degC)" if pt is ref.seed_point else "")]  # fmt: skip
    if ref.seed_point is not None:
        lines += ["", _seed_point_explanation(res, ref.seed_point)]
    w, m = summ.winding, summ.magnet
    lines += ["", f"First-order fits at {summ.study_points} study points: winding K {w.K_min:.3f}-{w.K_max:.3f} K/W, tau "
              f"{w.tau_min / 60:.1f}-{w.tau_max / 60:.1f} min; magnet K {m.K_min:.4f}-{m.K_max:.4f} K/W, tau "
              f"{m.tau_min / 60:.1f}-{m.tau_max / 60:.1f} min. Largest gap between the network and the first-order model: "
              f"{100 * w.fit_error_max:.0f} % (winding), {100 * m.fit_error_max:.0f} % (magnet) of the "
              "steady rise; the worst are the low-torque points where the iron heats the winding through the teeth (a "
              "two-time-constant response).", ""]  # fmt: skip
    mp = res.maps
    idx = [0, len(mp.speed) // 4, len(mp.speed) // 2, 3 * len(mp.speed) // 4, len(mp.speed) - 1]
    rows = [[f"{mp.speed[k] * RPM:.0f}", f"{th.continuous_torque_max[k]:.1f}", f"{th.continuous_torque_min[k]:.1f}",
             f"{th.peak_torque[k]:.1f}", "inf" if np.isinf(th.peak_hold_time[k]) else f"{th.peak_hold_time[k]:.0f}"] for k in idx]  # fmt: skip
    lines += _table(["speed rpm", "continuous motoring N m", "continuous generating N m", "peak N m", "peak hold s (from the no-load state)"], rows)
    if summ.runaway_points:
        lines += [f"K and tau include the copper resistance at the winding temperature; at {summ.runaway_points} of "
                  f"{summ.study_points} study points that feedback has no steady state (the point cannot be held at all), and "
                  "K, tau there are those without the feedback.", ""]  # fmt: skip
    lines += _rating_limits(res)
    for d, label in zip(res.demag, res.demag_labels):
        lines += [f"Demagnetization at {d.temperature_C:.0f} degC with i_d = {d.i_d:.0f} A ({label}): "
                  f"B_m = {d.B_m:.2f} T, H_m = {d.H_m / 1e3:.0f} kA/m against a knee at {d.H_knee / 1e3:.0f} kA/m: "
                  f"{'safe' if d.safe else 'IRREVERSIBLE DEMAGNETIZATION'} (H_m / H_knee = {d.margin:.2f})."]  # fmt: skip
    return lines + [""]


def _rating_limits(res) -> list[str]:
    """Where the continuous rating ends, and what the back-EMF means there."""
    summ, m = res.report.thermal, res.machine
    z = summ.no_continuous_rating
    if z is None:
        return []
    lines = [f"From {z.speed * RPM:.0f} rpm on there is no continuous rating: at zero torque the machine already "
             f"dissipates {z.loss:.0f} W (copper {z.p_copper:.0f} W from the field-weakening current i_d = {z.i_d:.0f} A, "
             f"iron {z.p_iron:.0f} W, magnet {z.p_magnet:.0f} W), which holds the winding or the magnet above its limit.", ""]  # fmt: skip
    if summ.back_emf_at_max_speed > m.V_max:
        lines += [f"At the maximum speed the back-EMF is {summ.back_emf_at_max_speed:.0f} V peak against {m.V_max:.1f} V available: "
                  "if the inverter stops field weakening (a trip), the machine brakes as an uncontrolled generator "
                  "into the DC link. With the motor permanently geared to the wheels this asks for a disconnect "
                  "clutch or a machine with less magnet flux per turn.", ""]  # fmt: skip
    return lines


def _modulation_note(modulation: str, v_dc: float) -> str:
    """What the peak phase voltage is, said where it is printed (seed-guide erratum 7)."""
    from .spec import phase_voltage_peak

    svpwm = phase_voltage_peak(v_dc, "svpwm")
    if modulation == "seed":
        v = phase_voltage_peak(v_dc, "seed")
        return (f"seed modulation, V_DC {v_dc:g} V: the seed's eq 3.69 puts V_DC/2 on its power-invariant dq vector, "
                f"(V_DC/2)/sqrt(3/2) = {v:.1f} V per phase in the amplitude-invariant frame, {100 * (1 - v / svpwm):.0f} % below "
                f"space-vector PWM's V_DC/sqrt(3) = {svpwm:.1f} V; supply.modulation: svpwm or sine to choose another")  # fmt: skip
    return f"{modulation} modulation, V_DC {v_dc:g} V (space-vector PWM: V_DC/sqrt(3) = {svpwm:.1f} V)"
