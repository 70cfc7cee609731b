"""``optimal.md``, ``optimal.json`` and the figures of the optimal-energy-management study."""

from __future__ import annotations

from pathlib import Path

import numpy as np

from ..outputs import json_safe
from .study import SOC_TOLERANCE, STRATEGIES, OptimalStudy

__all__ = ["write_optimal_report"]

_LABEL = {"conventional": "conventional", "simple_hybrid": "Simple Hybrid", "ecms": "ECMS", "dp": "DP"}
_COLOUR = {"conventional": "0.5", "simple_hybrid": "C0", "ecms": "C2", "dp": "C3"}


def _data(study: OptimalStudy) -> dict:
    out = {c: {s: dict(v) for s, v in r.items()} for c, r in study.results.items()}
    for c in out:
        out[c]["dp"]["dp_cost_kg"] = study.dp_own[c]["cost_kg"]
        out[c]["dp"]["replay_vs_dp_cost"] = study.dp_own[c]["rel"]
        if c in study.convergence:
            out[c]["dp"]["grid_convergence"] = study.convergence[c]
    meta = {"spec": study.spec_name, "dt_s": study.dt, "soc0": study.soc0, "soc_step": study.soc_step,
            "soc_tolerance": SOC_TOLERANCE, "dp_charge_sustaining": study.charge_sustaining, "units": "fuel in l/100 km of the distance driven, SoC 0-1, runtimes in s"}  # fmt: skip
    sweep = {f"{ah:g}": {c: {s: dict(v) for s, v in r.items()} for c, r in res.items()} for ah, res in study.capacity.items()}
    return {**out, "meta": meta, **({"capacity_sweep_Ah": sweep} if sweep else {})}


def _winding_dp(study: OptimalStudy, cycle: str) -> float:
    return float(study.results[cycle]["dp"].get("winding_max_C", np.nan))


def _markdown(study: OptimalStudy) -> str:
    L = [f"# {study.spec_name}: how far the rules are from the optimum", "",
         (f"Every strategy on the same forward model at a {study.dt:g} s step; the DP's optimum is replayed through it "
          "(strategy `prescribed`), so each number comes from the same bookkeeping. Fuel in l/100 km as run and "
          f"SoC-corrected; ECMS is tuned to end within {100 * SOC_TOLERANCE:g} % (points) of SoC0 = {100 * study.soc0:g} %, "
          + ("the DP constrained to the same" if study.charge_sustaining else "the DP free to end at any SoC")
          + f"; DP's SoC grid step {100 * study.soc_step:g} %."), "",
         "| cycle | strategy | fuel | SoC-corrected | behind DP | final SoC | runtime [s] |", "|---|---|---|---|---|---|---|"]  # fmt: skip
    findings = []
    for c, r in study.results.items():
        best = r["dp"]["fuel_soc_corrected_l_100km"]
        for s in STRATEGIES:
            x = r[s]
            gap = 100 * (x["fuel_soc_corrected_l_100km"] / best - 1)
            L.append(f"| {c} | {_LABEL[s]} | {x['fuel_l_100km']:.3f} | {x['fuel_soc_corrected_l_100km']:.3f} | {gap:+.1f} % | "
                     f"{100 * x['soc_final']:.1f} % | {x['runtime_s']:.2f} |")  # fmt: skip
        beaten = [s for s in STRATEGIES if s != "dp" and r[s]["fuel_soc_corrected_l_100km"] < best]
        thermal = study.dp_own.get(c, {}).get("rise_levels", 1) > 1
        if beaten and thermal:
            findings.append(f"- **{c}: {', '.join(_LABEL[s] for s in beaten)} below the DP on SoC-corrected fuel**: the DP "
                            "carried the winding's rise as a state (the derating acts); its rise grid is too coarse for "
                            "this cycle, or the correction's credit for a rule's net charge is worth more than the DP's "
                            "charge-sustaining optimum can reach: compare at equal final SoC.")  # fmt: skip
        elif beaten:
            findings.append(f"- **{c}: {', '.join(_LABEL[s] for s in beaten)} below the DP on SoC-corrected fuel**: the "
                            "correction values the Simple Hybrid's net discharge at the engine's marginal cost, which a "
                            "charge-sustaining run cannot; compare at equal final SoC.")  # fmt: skip
    L += ["", "## Checks", ""]
    for c in study.results:
        own = study.dp_own[c]
        line = (f"- {c}: replayed fuel {1e3 * own['replay_kg']:.1f} g against the DP's own cost {1e3 * own['cost_kg']:.1f} g "
                f"({100 * own['rel']:+.2f} %)")  # fmt: skip
        if own.get("rise_levels", 1) > 1:
            line += (f"; the winding reached the motor derating (DP run {_winding_dp(study, c):.0f} degC, derating from "
                     f"{study.motor_derating_C[0]:g} degC): its rise was the DP's third state on {own['rise_levels']} levels")
        if c in study.convergence:
            cv = study.convergence[c]
            line += (f"; halving the SoC grid step (to {100 * study.soc_step / 2:g} %) changes the DP's fuel by {100 * cv['rel']:+.2f} % (its value, with the "
                     f"grid's interpolation error, by {100 * cv['value_rel']:+.2f} %)")
        L.append(line)
    L += findings
    if study.capacity:
        L += ["", "## Capacity sweep (SoC-corrected l/100 km)", "", "| pack [Ah] | cycle | " + " | ".join(_LABEL[s] for s in STRATEGIES) + " |",
              "|---|---|" + "---|" * len(STRATEGIES)]  # fmt: skip
        for ah, res in study.capacity.items():
            for c, r in res.items():
                L.append(f"| {ah:g} | {c} | " + " | ".join(f"{r[s]['fuel_soc_corrected_l_100km']:.3f}" for s in STRATEGIES) + " |")
    L += ["", ("The DP (vehicle/optimal/dp.py): state SoC and the engine's on-time (and the winding's rise where the motor "
               "derating acts, see Checks), controls pure electric or the engine "
               "with the P4 at one of 18 torques, each stage one step of the forward kernel; the Simple Hybrid's run gives "
               "the other states (gear, the other temperatures); braking is regeneration first for every strategy. Its optimum is the "
               "best this car can do with these rules for braking and shifting, not a bound over every possible gearbox."), ""]  # fmt: skip
    return "\n".join(L) + "\n"


def _figures(study: OptimalStudy, out: Path) -> list[Path]:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    written = []
    cycles = list(study.results)
    fig, ax = plt.subplots(figsize=(7, 3.6))
    w = 0.2
    for i, s in enumerate(STRATEGIES):
        ax.bar(np.arange(len(cycles)) + (i - 1.5) * w, [study.results[c][s]["fuel_soc_corrected_l_100km"] for c in cycles], w,
               color=_COLOUR[s], label=_LABEL[s])  # fmt: skip
    ax.set_xticks(range(len(cycles)), cycles)
    ax.set_ylabel("fuel, SoC-corrected [l/100 km]")
    ax.legend(ncol=4, fontsize=8, loc="lower center")
    ax.set_title("Energy management against the optimum")
    fig.tight_layout()
    p = out / "optimal_fuel.png"
    fig.savefig(p, dpi=120)
    plt.close(fig)
    written.append(p)
    for c in cycles:
        tr = study.traces[c]
        fig, axs = plt.subplots(3, 1, figsize=(9, 7), sharex=True)
        t = tr["dp"]["t"]
        axs[0].plot(t, tr["dp"]["v"] * 3.6, "k", lw=0.8)
        axs[0].set_ylabel("speed [km/h]")
        for s in ("simple_hybrid", "ecms", "dp"):
            axs[1].plot(tr[s]["t"], 100 * tr[s]["soc"], color=_COLOUR[s], label=_LABEL[s], lw=1)
        axs[1].set_ylabel("SoC [%]")
        axs[1].legend(fontsize=8)
        for s in ("simple_hybrid", "dp"):
            axs[2].plot(tr[s]["t"], tr[s]["p4_torque"], color=_COLOUR[s], label=_LABEL[s], lw=0.8)
        axs[2].set_ylabel("P4 torque [N m]")
        axs[2].set_xlabel("time [s]")
        axs[2].legend(fontsize=8)
        axs[0].set_title(f"{c}: where the rules lose (the split of the Simple Hybrid beside the DP's)")
        fig.tight_layout()
        p = out / f"optimal_{c}.png"
        fig.savefig(p, dpi=110)
        plt.close(fig)
        written.append(p)
    return written


def write_optimal_report(study: OptimalStudy, out, plots: bool = True) -> list[Path]:
    """``optimal.md``, ``optimal.json`` ({cycle: {strategy: {fuel_l_100km,
    fuel_soc_corrected_l_100km, soc_final, runtime_s, ...}}, meta, capacity_sweep_Ah}) and the
    figures in ``out``."""
    import json

    from p4base.atomic import atomic_write_text

    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    written = [atomic_write_text(out / "optimal.json", json.dumps(json_safe(_data(study)), indent=1, allow_nan=False) + "\n"),
               atomic_write_text(out / "optimal.md", _markdown(study))]  # fmt: skip
    if plots:
        written += _figures(study, out)
    return written
