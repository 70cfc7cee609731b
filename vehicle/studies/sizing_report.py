"""Report and figures of the battery-sizing study (seed 4.4, Figs 4.5-4.15)."""

from __future__ import annotations

from pathlib import Path

import numpy as np

from p4base.atomic import atomic_path, atomic_write_text

from .battery_sizing import (
    SIZING_CYCLES,
    CapacitySweep,
    SpeedSweep,
    delta_soc_matrix,
    equilibrium_points,
    nominal_voltage,
    recoverable_energy,
    save_sweep,
    unbracketed_crossings,
)  # fmt: skip

__all__ = ["run_sizing_study", "saturation_capacity", "write_sizing_report"]

NAMES = {"nedc": "NEDC", "ftp75": "FTP-75", "wltc_class3b": "WLTC", "artemis": "Artemis U+R"}


def saturation_capacity(cap: CapacitySweep, fraction: float = 0.95) -> np.ndarray:
    """Capacity [Ah] at which the recovered energy first reaches ``fraction`` of its largest
    value, linearly interpolated between the swept capacities (one per cycle)."""
    out = []
    for r in cap.recovered:
        target = fraction * r.max()
        k = int(np.argmax(r >= target))
        if k == 0:
            out.append(cap.capacity_Ah[0])
        else:
            q0, q1, r0, r1 = cap.capacity_Ah[k - 1], cap.capacity_Ah[k], r[k - 1], r[k]
            out.append(q0 + (q1 - q0) * (target - r0) / (r1 - r0))
    return np.array(out)


def run_sizing_study(spec, plant=None, cycles=SIZING_CYCLES, strings=None, soc0=None, speeds_kmh=None, dt=0.1,
                     scheduler=None, progress=True):  # fmt: skip
    """Methods 1-4 on ``cycles``; returns a dict of results."""
    from ..spec import build_plant
    from . import battery_sizing as bs

    plant = plant or build_plant(spec)
    strings = bs.STRINGS if strings is None else np.asarray(strings, float)
    soc0 = bs.SOC0 if soc0 is None else soc0
    speeds_kmh = bs.SPEEDS_KMH if speeds_kmh is None else speeds_kmh
    method1 = {c: recoverable_energy(spec, c, dt) for c in cycles}
    cap = bs.capacity_sweep(spec, plant, cycles, strings, dt=dt, scheduler=scheduler, progress=progress)
    sweep = bs.speed_sweep(spec, plant, cycles, strings, soc0, speeds_kmh, dt=dt, scheduler=scheduler, progress=progress)
    v_star = equilibrium_points(sweep)
    # eq 4.23 at the smallest capacity with an equilibrium on every cycle at the highest SoC0
    k_soc = len(sweep.soc0) - 1
    ok = np.all(np.isfinite(v_star[:, :, k_soc]), axis=0)
    matrix, q_star = None, None
    if ok.any():
        kq = int(np.argmax(ok))
        q_star = float(sweep.capacity_Ah[kq])
        matrix = delta_soc_matrix(spec, plant, cycles, strings[kq], float(sweep.soc0[k_soc]), v_star[:, kq, k_soc], dt)
    return {"method1": method1, "capacity": cap, "sweep": sweep, "v_star": v_star, "q_star": q_star,
            "soc0_star": float(sweep.soc0[k_soc]), "matrix": matrix, "motor_derating_C": tuple(spec.ems.motor_temperature)}  # fmt: skip


def _method1_section(method1: dict, cycles) -> list[str]:
    """Method 1's table, and why a cycle whose E_reg,pot is not positive gets no size."""
    L = ["## Method 1: maximum recoverable energy (eqs 4.14-4.20, Fig 4.5)", "",
         ("Point mass on the cycle's trace; each time step is an acceleration (+) or a deceleration (-) phase by the sign "
          "of its kinetic-energy change, flat cruise and standstill neither (their resistance work is the cruise column)."), "",
         "| cycle | E_kin+ [kJ] | E_res+ [kJ] | E_res- [kJ] | E_res cruise [kJ] | E_reg,pot (eq 4.17) [kJ] | Q (eq 4.20) [Ah] | braking at the tyres [kJ] | Q of it [Ah] |",
         "|---|---|---|---|---|---|---|---|---|"]  # fmt: skip
    for c in cycles:
        m = method1[c]
        q = f"{m['capacity_Ah']:.1f}" if m["gives_size"] else "no size"
        L.append(f"| {NAMES.get(c, c)} | {m['kin_plus'] / 1e3:.0f} | {m['res_plus'] / 1e3:.0f} | {m['res_minus'] / 1e3:.0f} | "
                 f"{m['res_cruise'] / 1e3:.0f} | {m['reg_pot'] / 1e3:.0f} | {q} | {m['braking'] / 1e3:.0f} | {m['capacity_braking_Ah']:.1f} |")  # fmt: skip
    L.append("")
    for c in cycles:
        m = method1[c]
        if not m["gives_size"]:
            L += [f"{NAMES.get(c, c)}: eq 4.20 gives no size, since E_reg,pot = E_kin+ - E_res- = {m['kin_plus'] / 1e3:.0f} - "
                  f"{m['res_minus'] / 1e3:.0f} = {m['reg_pot'] / 1e3:.0f} kJ is not positive: the resistances dissipate more during "
                  f"the decelerations than the kinetic energy the accelerations gained (their gentle parts need "
                  f"{m['traction_minus'] / 1e3:.0f} kJ of traction, more than the {m['braking'] / 1e3:.0f} kJ the brakes absorb).", ""]  # fmt: skip
    return L + [("Eq 4.17 subtracts all resistance work of the deceleration phases, including the gentle parts that the "
                 "resistances alone decelerate faster than the trace (which need traction); the braking energy at the tyres, "
                 "int max(-(M a + F_res) V, 0) dt, counts only what brakes must absorb. On a cycle from rest to rest "
                 "E_reg,pot = braking - (that traction)."), ""]  # fmt: skip


def _method2_against_method1(method1: dict, cap: CapacitySweep) -> list[str]:
    """How what the car recovers (method 2) compares with method 1's E_reg,pot and braking."""
    cycles = cap.cycles
    best = cap.recovered.max(axis=1)
    L = ["### Method 2 against method 1", "",
         "| cycle | E_reg,pot, method 1 [kJ] | braking at the tyres, method 1 [kJ] | recovered, method 2, most [kJ] | of the braking [%] |",
         "|---|---|---|---|---|"]  # fmt: skip
    for i, c in enumerate(cycles):
        m = method1[c]
        L.append(f"| {NAMES.get(c, c)} | {m['reg_pot'] / 1e3:.0f} | {m['braking'] / 1e3:.0f} | {best[i] / 1e3:.0f} | "
                 f"{100 * best[i] / m['braking']:.0f} |")  # fmt: skip
    over = [f"{NAMES.get(c, c)} ({best[i] / 1e3:.0f} against {method1[c]['reg_pot'] / 1e3:.0f} kJ)"
            for i, c in enumerate(cycles) if best[i] > method1[c]["reg_pot"]]  # fmt: skip
    above = [NAMES.get(c, c) for i, c in enumerate(cycles) if np.any(cap.recovered[i] > method1[c]["braking"])]
    L.append("")
    if over:
        L.append(f"The car recovers more than method 1's E_reg,pot on {', '.join(over)}. This is no contradiction: the two "
                 "measure different things.")  # fmt: skip
    L.append("Method 1's E_reg,pot (eq 4.17) is a point-mass quantity that nets the braking energy of the decelerations "
             "against the traction their gentle parts need, as if braking in one deceleration paid for coasting in another; "
             "the car recovers in each deceleration what its brakes would otherwise absorb, and pays the traction of the gentle "
             "ones from the engine or the cells (booked as consumed energy). Method 2's recovered energy is what is stored in "
             "the cells over the last of three chained cycles, after the rear path, the machine and the cells' charge "
             "efficiency, so its bound is method 1's braking energy at the tyres, "
             "int max(-(M a + F_res) V, 0) dt, not E_reg,pot.")  # fmt: skip
    share = best / np.array([method1[c]["braking"] for c in cycles])
    if above:
        L.append(f"Method 2 exceeds that bound on {', '.join(above)}: a fault of the model, not physics.")
    else:
        L.append(f"It stays below it on every cycle and capacity, reaching {100 * share.min():.0f}-{100 * share.max():.0f} % of it at the "
                 "best capacity; the rest goes to the friction brakes where a limit acts and to the losses on the way to the cells.")  # fmt: skip
    return L + [""]


def _save(fig, path):
    import matplotlib.pyplot as plt

    with atomic_path(path) as tmp:
        fig.savefig(tmp, dpi=110, format="png")
    plt.close(fig)
    return path


def write_sizing_report(res: dict, out, spec_text: str = "", plots: bool = True) -> list[Path]:
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    cap: CapacitySweep = res["capacity"]
    sweep: SpeedSweep = res["sweep"]
    cycles = cap.cycles
    V = nominal_voltage()
    written = [save_sweep(out / "battery_sizing.h5", sweep, cap, spec_text)]
    sat = saturation_capacity(cap)
    L = [f"# Battery sizing (seed 4.4), pack voltage {V:.1f} V", "",
         *_method1_section(res["method1"], cycles),
         "## Method 2: capacity sweep with every limit, electric until a limit acts (Figs 4.6-4.8)", "",
         "Last of three chained cycles minus the previous one; SoC0 = 50 %. Recovered: energy stored in the cells (eta_c V_oc |I|).", "",
         "| cycle | " + " | ".join(f"{q:.1f} Ah" for q in cap.capacity_Ah) + " |", "|---|" + "---|" * len(cap.capacity_Ah)]  # fmt: skip
    for i, c in enumerate(cycles):
        L.append(f"| {NAMES.get(c, c)} recovered [kJ] | " + " | ".join(f"{x / 1e3:.0f}" for x in cap.recovered[i]) + " |")
        L.append(f"| {NAMES.get(c, c)} fuel reduction [%] | " + " | ".join(f"{x:.1f}" for x in cap.reduction[i]) + " |")
        L.append(f"| {NAMES.get(c, c)} Delta SoC [%] | " + " | ".join(f"{100 * x:+.2f}" for x in cap.delta_soc[i]) + " |")
    L += ["", "Conventional car (same engine, gearbox and driver, no start and stop): "
          + ", ".join(f"{NAMES.get(c, c)} {f:.2f} l/100 km" for c, f in zip(cycles, cap.fuel_conventional)) + ".",
          ("Fuel of the hybrid is corrected for the last cycle's net stored-energy change at the marginal efficiency of "
          "making it with the engine through the road and the P4 (`vehicle.studies.battery_sizing.soc_corrected_fuel`)."), "",
          "Capacity where the recovered energy reaches 95 % of its maximum: "
          + ", ".join(f"{NAMES.get(c, c)} {q:.1f} Ah" for c, q in zip(cycles, sat)) + ".", ""]  # fmt: skip
    if cap.winding_end_C is not None:
        lo, hi = res.get("motor_derating_C", (110.0, 130.0))
        hot = [NAMES.get(c, c) for c, w in zip(cycles, cap.winding_end_C) if np.nanmax(w) > lo]
        L += ["Winding temperature at the end of the chained cycles (the range over the packs): "
              + ", ".join(f"{NAMES.get(c, c)} {np.nanmin(w):.0f}-{np.nanmax(w):.0f} degC" for c, w in zip(cycles, cap.winding_end_C))
              + f". The seed's motor derating (4.3.1) acts from {lo:g} degC (nothing at {hi:g} degC)"
              + (f": on {', '.join(hot)} the recovered energy is limited by the machine's temperature, so those saturate at "
                 "a smaller capacity than their braking energy alone would give (the seed lists temperatures among the limits "
                 "of Fig 4.6)." if hot else "; no cycle reaches it."), ""]  # fmt: skip
    L += _method2_against_method1(res["method1"], cap)
    v_star = res["v_star"]
    L += ["## Methods 3-4: V_max,PE x capacity x SoC0 and the equilibrium points (Figs 4.10-4.15)", "",
          f"Runs kept: {100 * sweep.valid.mean():.0f} % (dropped where the SoC reached {30} %, the start of the traction derating).", "",
          "Equilibrium speed V* [km/h] (recovered = consumed), by cycle, capacity (rows) and SoC0 (columns):", ""]  # fmt: skip
    for i, c in enumerate(cycles):
        L += [f"**{NAMES.get(c, c)}**", "", "| Q [Ah] | " + " | ".join(f"SoC0 {100 * z:.0f} %" for z in sweep.soc0) + " |",
              "|---|" + "---|" * len(sweep.soc0)]  # fmt: skip
        for k, q in enumerate(sweep.capacity_Ah):
            L.append(f"| {q:.1f} | " + " | ".join("–" if not np.isfinite(x) else f"{x:.1f}" for x in v_star[i, k]) + " |")
        smallest = [sweep.capacity_Ah[np.argmax(np.isfinite(v_star[i, :, z]))] if np.isfinite(v_star[i, :, z]).any() else np.nan
                    for z in range(len(sweep.soc0))]  # fmt: skip
        L += ["", "Smallest capacity with an equilibrium point: " + ", ".join(
            f"SoC0 {100 * z:.0f} % → {'none' if not np.isfinite(q) else f'{q:.1f} Ah'}" for z, q in zip(sweep.soc0, smallest)), ""]  # fmt: skip
        gaps = [g for g in unbracketed_crossings(sweep) if g[0] == i]
        if gaps:
            L += ["Where a '–' has a sign change of Delta E beside it: the crossing lies between two speeds but the run on "
                  "one side was dropped (its SoC fell below 30 %), so no pair of kept runs brackets it. Delta E steps where "
                  "a constant-speed part of the cycle turns electric at once"
                  + (" (the NEDC's plateaus at 15, 32 and 50 km/h)" if c == "nedc" else "") + ": "
                  + "; ".join(f"{sweep.capacity_Ah[k]:.1f} Ah at SoC0 {100 * sweep.soc0[z]:.0f} %: {a / 1e3:+.0f} kJ at "
                              f"{v0:g} km/h, {b / 1e3:+.0f} kJ at {v1:g} km/h (SoC down to {100 * low:.0f} %)"
                              for _, k, z, v0, v1, a, b, low in gaps) + ".", ""]  # fmt: skip
    if res["matrix"] is not None:
        L += [f"## Delta SoC matrix (eq 4.23) at Q* = {res['q_star']:.1f} Ah, SoC0* = {100 * res['soc0_star']:.0f} %", "",
              "Rows: the cycle driven; columns: the equilibrium speed of the cycle named. Delta SoC per cycle over three chained cycles from SoC0* [%].", "",
              "| driven \\ V* of | " + " | ".join(f"{NAMES.get(c, c)} ({v:.1f} km/h)" for c, v in zip(cycles, v_star[:, int(np.argmax(sweep.capacity_Ah >= res['q_star'])), -1])) + " |",
              "|---|" + "---|" * len(cycles)]  # fmt: skip
        for i, c in enumerate(cycles):
            L.append(f"| {NAMES.get(c, c)} | " + " | ".join(f"{100 * x:+.2f}" for x in res["matrix"][i]) + " |")
        L.append("")
    written.append(atomic_write_text(out / "battery_sizing.md", "\n".join(L) + "\n"))
    if plots:
        written += _figures(res, out)
    return written


def _figures(res, out):
    import matplotlib.pyplot as plt

    cap, sweep, v_star = res["capacity"], res["sweep"], res["v_star"]
    cycles = cap.cycles
    labels = [NAMES.get(c, c) for c in cycles]
    files = []
    fig, ax = plt.subplots(figsize=(6, 3.5))
    x = np.arange(len(cycles))
    ax.bar(x - 0.2, [res["method1"][c]["capacity_Ah"] for c in cycles], 0.4, label="eq 4.17-4.20")
    for k, c in enumerate(cycles):
        if not res["method1"][c]["gives_size"]:
            ax.text(k - 0.2, 0, "no size\n(E_reg,pot < 0)", ha="center", va="bottom", fontsize=7)
    ax.bar(x + 0.2, [res["method1"][c]["capacity_braking_Ah"] for c in cycles], 0.4, label="braking at the tyres")
    ax.set_xticks(x, labels)
    ax.set_ylabel("capacity to store it all [Ah]")
    ax.legend(fontsize=8)
    ax.grid(alpha=0.3, axis="y")
    ax.set_title("Fig 4.5: potential recoverable energy as a capacity", fontsize=9)
    files.append(_save(fig, out / "fig_4_5_recoverable_capacity.png"))
    fig, ax = plt.subplots(1, 3, figsize=(12, 3.6))
    for i, c in enumerate(labels):
        ax[0].plot(cap.capacity_Ah, cap.recovered[i] / 1e3, "o-", ms=3, label=c)
        ax[1].plot(cap.capacity_Ah, cap.q_act_Ah[i], "o-", ms=3, label=c)
        ax[2].plot(cap.capacity_Ah, cap.reduction[i], "o-", ms=3, label=c)
    for i, line in enumerate(ax[0].get_lines()):
        ax[0].axhline(cap.braking[i] / 1e3, color=line.get_color(), ls="--", lw=0.8)
    ax[0].plot([], [], "k--", lw=0.8, label="braking at the tyres (method 1)")
    ax[1].plot(cap.capacity_Ah, cap.capacity_Ah, "k:", lw=0.8, label="Q_act = Q")
    for a, t, y in zip(ax, ("Fig 4.6: recovered energy", "Fig 4.7: exploited capacity", "Fig 4.8: fuel reduction"),
                       ("energy stored in the cells [kJ]", "Q_act [Ah]", "vs conventional [%]")):  # fmt: skip
        a.set_title(t, fontsize=9)
        a.set_xlabel("capacity [Ah]")
        a.set_ylabel(y)
        a.grid(alpha=0.3)
    ax[0].legend(fontsize=7, loc="lower right")
    fig.tight_layout()
    files.append(_save(fig, out / "fig_4_6_4_8_capacity_sweep.png"))
    for z in range(len(sweep.soc0)):
        fig, axes = plt.subplots(1, len(cycles), figsize=(3.3 * len(cycles), 3.4), sharey=False)
        for i, c in enumerate(labels):
            for s in np.linspace(0, len(sweep.speeds_kmh) - 1, min(5, len(sweep.speeds_kmh))).astype(int):
                axes[i].plot(sweep.capacity_Ah, sweep.delta_energy[i, :, z, s] / 1e3, "o-", ms=3, label=f"{sweep.speeds_kmh[s]:g} km/h")
            axes[i].axhline(0, color="k", lw=0.6)
            axes[i].set_title(c, fontsize=9)
            axes[i].set_xlabel("capacity [Ah]")
            axes[i].grid(alpha=0.3)
        axes[0].set_ylabel("recovered - consumed [kJ]")
        axes[0].legend(fontsize=6, title="V_max,PE", title_fontsize=6)
        fig.suptitle(f"Figs 4.10-4.12: Delta E, SoC0 = {100 * sweep.soc0[z]:.0f} % (dropped runs not drawn)", fontsize=12)
        fig.tight_layout()
        files.append(_save(fig, out / f"fig_4_12_delta_energy_soc0_{100 * sweep.soc0[z]:.0f}.png"))
    fig, axes = plt.subplots(1, len(cycles), figsize=(3.3 * len(cycles), 3.4), sharey=True)
    for i, c in enumerate(labels):
        for z in range(len(sweep.soc0)):
            axes[i].plot(sweep.capacity_Ah, v_star[i, :, z], "o-", ms=3, label=f"SoC0 {100 * sweep.soc0[z]:.0f} %")
        axes[i].set_title(c, fontsize=9)
        axes[i].set_xlabel("capacity [Ah]")
        axes[i].grid(alpha=0.3)
    axes[0].set_ylabel("V* for energy balance [km/h]")
    axes[0].legend(fontsize=7)
    fig.suptitle("Figs 4.13-4.15: equilibrium points", fontsize=9)
    fig.tight_layout()
    files.append(_save(fig, out / "fig_4_13_4_15_equilibrium.png"))
    return files
