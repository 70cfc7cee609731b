"""Cycle runs of a vehicle spec against its conventional baseline: tables, time histories and
plots (``p4-vehicle run``)."""

from __future__ import annotations

from dataclasses import replace
from pathlib import Path

import numpy as np

from p4base.atomic import atomic_path, atomic_write_text

from .kernel import ENERGY_UNITS, TRACE_UNITS
from .model import ENERGY_TERMS, TRACE_FIELDS
from p4base.cycles import load_cycle

from .run import SINKS, SOURCES, run_cycle
from .spec import VehicleSpec, build_configs, build_plant
from .studies.battery_sizing import soc_corrected_fuel

__all__ = ["run_and_report"]

_UNIT_SUFFIX = {"1": "", "m/s": "m_s", "rad/s": "rad_s", "N m": "Nm", "kg/s": "kg_s", "m^2/s": "m2_s"}


def _column(name: str, unit: str) -> str:
    """A CSV column name with its unit (``engine_torque_Nm``, ``soc_1`` for a fraction)."""
    suffix = _UNIT_SUFFIX.get(unit, unit)
    return f"{name}_{suffix or '1'}"


FOLLOW_FRACTION = 0.98
"""A run that covers less of the cycle's distance than this does not follow it: 2 % is about
a minute of WLTC driving lost, far outside the trace tolerance of the test procedures
(+-2 km/h, +-1 s in UN ECE R154), so only a car that cannot keep up falls short of it."""


def run_and_report(spec: VehicleSpec, cycles, out, repeat: int = 1, plots: bool = True, grade: float | None = None,
                   progress: bool = False) -> tuple[list[Path], list[str]]:  # fmt: skip
    """Run the spec's strategy and the conventional car on each cycle (``grade``: a constant
    tan(alpha) replacing the cycles' own) and write the report, CSVs and figures.

    Returns the files and the runs that are not a result: a car that drove less than
    ``FOLLOW_FRACTION`` of a cycle's distance (one line each; the report puts them first and
    ``energy.csv`` flags them in ``follows_cycle``)."""
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    plant = build_plant(spec)
    # the baseline: the same car without its machine and without start and stop
    cfg = build_configs(spec, 2, strategy=[spec.ems.strategy, "conventional"],
                        start_stop=np.array([float(spec.ems.start_stop), 0.0]))  # fmt: skip
    dt = spec.time_step
    every = max(round(1.0 / dt), 1)
    written, rows, md = [], [], []
    md += [f"# {spec.name}: cycle runs", "", (f"Strategy `{spec.ems.strategy}` against the conventional car (same engine, "
           "gearbox, driver). Energies in kJ. Balance: work in minus stored and dissipated, over the traction energy."), "",
           "| cycle | car | fuel [l/100 km] | SoC-corrected | vs conventional | SoC end - start | regen at DC [kJ] | RMS / max speed error [km/h] | balance |",
           "|---|---|---|---|---|---|---|---|---|"]  # fmt: skip
    warnings, not_followed = [], []
    from rich.progress import Progress

    bar = Progress(transient=True, disable=not progress)
    task = bar.add_task("cycle runs", total=len(cycles))
    bar.start()
    for name in cycles:
        bar.update(task, description=f"driving {name}")
        cyc = load_cycle(name)
        if grade is not None:
            cyc = replace(cyc, grade=np.full(cyc.time.shape, float(grade)))
        run = run_cycle(plant, cfg, cyc, dt=dt, repeat=repeat, record=True, sample_every=every)
        warnings += [f"{run.cycle}: {w}" for w in run.warnings]
        follows = run.distance >= FOLLOW_FRACTION * run.distance_reference
        if not np.all(follows):
            line = (f"{run.cycle}: the car drove {run.distance.min() / 1e3:.2f} km of the cycle's "
                    f"{run.distance_reference[0] / 1e3:.2f} km: it cannot follow the cycle, its fuel is not a result")  # fmt: skip
            warnings.append(line)
            not_followed.append(line)
        fuel = run.fuel_l_per_100km
        corrected = soc_corrected_fuel(plant, run.energy, run.distance)
        for k, label in enumerate((spec.ems.strategy, "conventional")):
            dsoc = run.final["soc"][k] - spec.battery.soc_initial if k == 0 and spec.ems.strategy == "simple_hybrid" else 0.0
            rel = 100 * (corrected[k] / corrected[1] - 1)
            md.append(f"| {run.cycle} | {label} | {fuel[k]:.2f} | {corrected[k]:.2f} | {rel:+.1f} % | {100 * dsoc:+.1f} % | "
                      f"{-run.energy['regen_electric'][k] / 1e3:.0f} | {run.speed_error_rms[k]:.3f} / {run.speed_error_max[k]:.2f} | "
                      f"{run.balance_residual[k]:.1e} |")  # fmt: skip
            rows.append([run.cycle, label, str(int(follows[k]))] + [f"{run.energy[t][k]:.6g}" for t in ENERGY_TERMS])
        trace_csv = "time_s," + ",".join(_column(f, TRACE_UNITS[f]) for f in TRACE_FIELDS if f != "t") + "\n"
        tr = run.trace
        for i in range(tr["t"].shape[1]):
            trace_csv += f"{tr['t'][0, i]:.3f}," + ",".join(f"{tr[f][0, i]:.6g}" for f in TRACE_FIELDS if f != "t") + "\n"
        written.append(atomic_write_text(out / f"trace_{run.cycle}.csv", trace_csv))
        if plots:
            written.append(_history_figure(run, spec, out / f"fig_4_9_history_{run.cycle}.png"))
        bar.advance(task)
    bar.stop()
    if warnings:
        md[1:1] = ["", "## Warnings", "", *[f"- {w}" for w in warnings]]
    if grade is not None:
        md += ["", f"Every cycle driven on a constant {100 * grade:g} % grade."]
    md += ["", "Fuel per 100 km of the distance the car drove (it equals the cycle's where the car follows it)."]
    md += ["", ("SoC-corrected: the run's net stored-energy change charged at the marginal efficiency of making it "
           "with the engine through the road and the P4 (vehicle.studies.battery_sizing.soc_corrected_fuel); the comparison uses it. "
           "Chain the cycle (--repeat 3) for a charge-sustaining run."), "", "Energy terms (work in: " + ", ".join(SOURCES) + "; stored and dissipated: " + ", ".join(SINKS) + ") are in "
           "`energy.csv` (SI: J unless the column name says otherwise); the time histories (1 s samples) in "
           "`trace_<cycle>.csv`; every column name ends with its unit.", ""]  # fmt: skip
    header = "cycle,car,follows_cycle," + ",".join(_column(t, ENERGY_UNITS[t]) for t in ENERGY_TERMS)
    written.append(atomic_write_text(out / "energy.csv", header + "\n" + "\n".join(",".join(r) for r in rows) + "\n"))
    written.append(atomic_write_text(out / "report.md", "\n".join(md) + "\n"))
    return written, not_followed


def _history_figure(run, spec, path):
    """Time histories in the manner of seed Fig 4.9: speed, mode, torques, SoC, fuel."""
    import matplotlib.pyplot as plt

    tr = {k: v[0] for k, v in run.trace.items()}
    t = tr["t"]
    fig, ax = plt.subplots(4, 1, figsize=(8, 8.5), sharex=True)
    ax[0].plot(t, tr["v_ref"] * 3.6, "k", lw=0.8, label="reference")
    ax[0].plot(t, tr["v"] * 3.6, "r--", lw=0.8, label="vehicle")
    ax[0].axhline(spec.ems.max_electric_speed * 3.6, color="g", lw=0.6, ls=":", label="V_max,PE")
    ax[0].set_ylabel("speed [km/h]")
    ax[0].legend(fontsize=7, ncol=3)
    ax[1].plot(t, tr["engine_torque"], lw=0.7, label="engine")
    ax[1].plot(t, tr["p4_torque"], lw=0.7, label="P4 machine")
    ax[1].plot(t, tr["p4_torque_limit_max"], "g:", lw=0.5, label="P4 limit")
    ax[1].plot(t, tr["p4_torque_limit_min"], "g:", lw=0.5)
    ax[1].set_ylabel("torque [N m]")
    ax[1].set_ylim(-150, 250)
    ax[1].legend(fontsize=7, ncol=3)
    ax[2].plot(t, tr["soc"] * 100, "b", lw=0.8)
    ax[2].set_ylabel("SoC [%]")
    ax2 = ax[2].twinx()
    ax2.plot(t, spec.coolant_temperature + tr["winding_rise"], "r", lw=0.6)
    ax2.set_ylabel("winding [°C]", color="r")
    ax[3].plot(t, np.cumsum(tr["fuel_rate"]) * (t[1] - t[0]) * 1e3, "k", lw=0.8)
    ax[3].set_ylabel("fuel [g]")
    ax[3].set_xlabel("time [s]")
    for a in ax:
        a.grid(alpha=0.3)
    ax[0].set_title(f"{spec.name} on {run.cycle}: {spec.ems.strategy}", fontsize=9)
    fig.tight_layout()
    with atomic_path(path) as tmp:
        fig.savefig(tmp, dpi=110, format="png")
    plt.close(fig)
    return path
