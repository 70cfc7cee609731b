"""``p4-vehicle``: run the vehicle model and its studies from the command line.

    p4-vehicle braking-study vehicle.yaml -o out/braking     # seed 2.3, Figs 2.3-2.12
    p4-vehicle run vehicle.yaml --cycle wltc_class3b -o out/run
    p4-vehicle battery-sizing vehicle.yaml -o out/battery_sizing  # seed 4.4, Figs 4.5-4.15
    p4-vehicle cornering vehicle.yaml -o out/cornering        # seed 5, Figs 5.3-5.20
    p4-vehicle driveability vehicle.yaml -o out/driveability  # seed 6, Figs 6.6-6.19, Table 6.1
    p4-vehicle optimal vehicle.yaml -o out/optimal            # DP and ECMS against the rules

Bad input, or an output that cannot be written, gives one line naming the field or the path
and exit code 2. The output folder is replaced as a whole (``p4base.atomic.output_folder``):
after an error, or a kill at any moment, it holds the previous complete run or the new one.

Exit codes: 0 done; 2 bad input or an output that cannot be written (nothing written); 3 the
files are written but a run is not a result (``run``: a car that cannot follow its cycle; the
report and ``energy.csv`` flag it, stderr says which).
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

import numpy as np

from p4base.atomic import OutputError, describe

__all__ = ["main"]


_SPEC = "the vehicle spec (YAML), e.g. examples/vehicle/c_suv_p4.yaml"
_MAP = "a map file (HDF5) to use instead of the spec's rear_axle.motor_map (relative to the current folder)"
_FORMAT = argparse.ArgumentDefaultsHelpFormatter


def _common(sub, out: str):
    """The arguments every command takes: the spec, another map file, the output folder, plots."""
    sub.add_argument("spec", type=Path, help=_SPEC)
    sub.add_argument("--motor-map", type=Path, default=None, help=_MAP)
    sub.add_argument("-o", "--out", type=Path, default=Path(out), help="output folder")
    sub.add_argument("--no-plots", action="store_true", help="write no figures")


def _parser() -> argparse.ArgumentParser:
    from p4base.cycles import available_cycles

    cycles = ", ".join(available_cycles())
    p = argparse.ArgumentParser(prog="p4-vehicle", description=__doc__.split("\n\n")[0].replace("``", ""),
                                epilog=f"driving cycles: {cycles}, or a CSV file (time_s,speed_kmh[,grade_percent])")  # fmt: skip
    sub = p.add_subparsers(dest="command", required=True, metavar="COMMAND")
    b = sub.add_parser("braking-study", formatter_class=_FORMAT, help="regenerative-braking ramps: P1f vs P4 (seed 2.3)",
                       description="Braking ramps without friction brakes: the energy reaching the machine, P1f against "
                                   "P4 with the clutch closed and open (seed 2.3, Figs 2.3-2.12).")  # fmt: skip
    _common(b, "out/braking")
    b.add_argument("--speeds-kmh", type=float, nargs="+", default=None, help="initial speeds [km/h] (default 20 ... 100)")
    b.add_argument("--decelerations", type=float, nargs="+", default=None, help="decelerations [m/s^2], positive (default 0.3 ... 2.9)")
    b.add_argument("--map-limits", action="store_true", help="use the map file's machine instead of the seed's lossless one")
    z = sub.add_parser("battery-sizing", formatter_class=_FORMAT, help="battery sizing, methods 1-4 of seed 4.4",
                       description="The four battery-sizing methods of seed 4.4 (Figs 4.5-4.15) on chained cycles; "
                                   "results with their inputs in battery_sizing.h5.")  # fmt: skip
    _common(z, "out/battery_sizing")
    z.add_argument("--cycles", nargs="+", default=None, help=f"cycles (default nedc ftp75 wltc_class3b artemis; any of: {cycles})")
    z.add_argument("--strings", type=int, nargs="+", default=None, help="parallel 4.4 Ah strings (default 1 ... 10)")
    z.add_argument("--soc0-percent", type=float, nargs="+", default=None, help="initial SoC [%%] (default 40 50 60 70)")
    z.add_argument("--speeds-kmh", type=float, nargs="+", default=None, help="V_max,PE values [km/h] (default 20 ... 40)")
    z.add_argument("--dt", type=float, default=0.1, help="time step [s]")
    z.add_argument("--scheduler", default=None, help="dask.distributed scheduler address (default: the local cores)")
    c = sub.add_parser("cornering", formatter_class=_FORMAT, help="braking in a turn: 8-DOF car, Magic Formula tyres (seed 5)",
                       description="Braking in a turn with the rear machine (seed chapter 5): the linear check against the "
                                   "bicycle model, the yaw-moment and adherence maps (Figs 5.7-5.10), the seed's manoeuvres "
                                   "and braking splits with the Delta-alpha detector (Figs 5.3-5.6, 5.11-5.20).")  # fmt: skip
    _common(c, "out/cornering")
    c.add_argument("--dt", type=float, default=2.5e-3,
                   help="longest integration step [s] (classical Runge-Kutta; shorter where the wheels' slip dynamics need it)")
    c.add_argument("--fixed-step", action="store_true", help="integrate at --dt throughout")
    v = sub.add_parser("driveability", formatter_class=_FORMAT, help="driveline modes, FRFs and driveability indexes (seed 6)",
                       description="The coupled torsional-longitudinal driveline (seed chapter 6): natural frequencies, modal "
                                   "energy and clusters per gear, FRFs from engine torque to acceleration (eq 6.8), step "
                                   "responses and the indexes of Table 6.1, stiffness and speed sensitivity, the P4 axle "
                                   "(eqs 6.11-6.17) with the torque split and an active damping law.")  # fmt: skip
    _common(v, "out/driveability")
    o = sub.add_parser("optimal", formatter_class=_FORMAT, help="how far the rules are from the optimum: DP and ECMS",
                       description="The conventional car, the Simple Hybrid, ECMS tuned for charge sustenance and the "
                                   "dynamic-programming optimum on the same forward model, each cycle known in advance "
                                   "(vehicle/optimal): optimal.md, optimal.json, figures. About a minute per cycle.")  # fmt: skip
    _common(o, "out/optimal")
    o.add_argument("--cycle", nargs="+", default=["nedc", "wltc_class3b", "ftp75", "artemis"], help="cycle names or CSV files")
    o.add_argument("--dt", type=float, default=1.0, help="time step of every strategy and of the DP [s]")
    o.add_argument("--soc-step", type=float, default=0.001, help="the DP's SoC grid step (0-1)")
    o.add_argument("--strings", type=int, nargs="+", default=[], help="a capacity sweep: parallel 4.4 Ah strings (5: the seed's 22 Ah)")
    o.add_argument("--no-convergence", action="store_true", help="skip the DP at half the grid step (the grid-convergence check; it doubles the DP's time)")
    o.add_argument("--free-final-soc", action="store_true",
                   help="the DP may end at any SoC (default: charge-sustaining, within 0.5 %% of the start)")  # fmt: skip
    r = sub.add_parser("run", formatter_class=_FORMAT, help="drive cycles: the spec's strategy against the conventional car",
                       description="Drive the car on driving cycles with the spec's energy-management strategy and, as the "
                                   "reference, the same car without its machine: fuel, SoC, energies, time histories.",
                       epilog=f"driving cycles: {cycles}, or a CSV file (time_s,speed_kmh[,grade_percent])")  # fmt: skip
    _common(r, "out/run")
    r.add_argument("--cycle", nargs="+", default=["wltc_class3b"], help="cycle names or CSV files (see below)")
    r.add_argument("--repeat", type=int, default=1, help="chain each cycle this many times (3: charge-sustaining runs)")
    r.add_argument("--grade-percent", type=float, default=None,
                   help="a constant road grade (100 tan alpha, uphill positive) for every cycle; a cycle CSV may carry its own "
                        "grade_percent column instead")  # fmt: skip
    return p


def _positive(name, values, most):
    from p4base.specio import SpecError

    for v in values or ():
        if not 0 < v <= most:
            raise SpecError(f"--{name} = {v:g}: allowed above 0, up to {most:g}")


def _prepare_kernel(spec) -> None:
    """Compile (first use of this version: about a minute) or load the vehicle kernel, saying
    which, so that no long step is silent."""
    from rich.console import Console

    from . import _kernel_cache_dir
    from .kernel.loop import kernel_is_cached, warm_up
    from .spec import build_configs, build_plant

    cached = kernel_is_cached()
    text = ("loading the compiled vehicle kernel" if cached else
            f"compiling the vehicle kernel, once for this version (about a minute; cached in {_kernel_cache_dir()})")  # fmt: skip
    console = Console(stderr=True)
    with console.status(text):
        warm_up(build_plant(spec), build_configs(spec, 1))
    if not cached:
        console.print("compiled the vehicle kernel")


def _motor_maps(spec):
    """The spec's map file as ``maps.io.MotorMaps`` (None for the ideal machine); one-line
    errors."""
    from p4base.specio import SpecError

    if spec.rear_axle.motor_map == "ideal":
        return None
    from maps.io import MapFileError, read_map_file

    try:
        return read_map_file(spec.rear_axle.motor_map)
    except MapFileError as e:
        raise SpecError(f"rear_axle.motor_map: {e}") from None
    except OSError as e:
        raise SpecError(f"rear_axle.motor_map = {spec.rear_axle.motor_map}: cannot read ({e.strerror or e})") from None


def _cornering(spec, args, out) -> list:
    """The chapter-5 study: the car from the spec and its map file, then the report."""
    from rich.progress import Progress


    from .cornering.model import CFL, build_car
    from .cornering.study import run_cornering_study, write_cornering_report

    car = build_car(spec, _motor_maps(spec))
    with Progress(transient=True) as bar:
        task = bar.add_task("cornering", total=1)

        def tick(i, n, label):  # the first step also compiles the cornering kernel (once per version, cached)
            bar.update(task, completed=i, total=n, description=(label if i else label + " (first use: compiling)")[:60])

        study = run_cornering_study(car, dt=args.dt, cfl=0.0 if args.fixed_step else CFL, progress=tick)
    return write_cornering_report(study, out, plots=not args.no_plots)


def _check_options(args) -> None:
    """The command line's own values, before anything long starts (bad input never waits for a
    compilation) and before an output folder exists."""
    from p4base.specio import SpecError

    if args.command == "run":
        if args.grade_percent is not None and not (np.isfinite(args.grade_percent) and abs(args.grade_percent) <= 50):
            raise SpecError(f"--grade-percent = {args.grade_percent:g}: must be finite, between -50 and 50")
        if not 1 <= args.repeat <= 100:
            raise SpecError(f"--repeat = {args.repeat}: allowed 1 to 100")
        from p4base.cycles import load_cycle

        for name in args.cycle:
            load_cycle(name)
    elif args.command == "braking-study":
        _positive("speeds-kmh", args.speeds_kmh, 250)
        _positive("decelerations", args.decelerations, 15)
    elif args.command == "battery-sizing":
        from p4base.cycles import load_cycle

        for name in args.cycles or ():
            load_cycle(name)
        _positive("speeds-kmh", args.speeds_kmh, 200)
        _positive("strings", args.strings, 100)
        if not (np.isfinite(args.dt) and 1e-3 <= args.dt <= 1.0):
            raise SpecError(f"--dt = {args.dt:g}: allowed 1e-3 to 1 s")
        for z in args.soc0_percent or ():
            if not 0 < z < 100:
                raise SpecError(f"--soc0-percent = {z:g}: must be between 0 and 100")
    elif args.command == "optimal":
        from p4base.cycles import load_cycle

        for name in args.cycle:
            load_cycle(name)
        if not (np.isfinite(args.dt) and 0.1 <= args.dt <= 1.0):
            raise SpecError(f"--dt = {args.dt:g}: allowed 0.1 to 1 s")
        if not (np.isfinite(args.soc_step) and 2e-4 <= args.soc_step <= 0.01):
            raise SpecError(f"--soc-step = {args.soc_step:g}: allowed 2e-4 to 0.01 (0.02 % to 1 % of SoC)")
        _positive("strings", args.strings, 100)
    elif args.command == "cornering":
        if not (np.isfinite(args.dt) and 1e-5 <= args.dt <= 5e-3):
            raise SpecError(f"--dt = {args.dt:g}: allowed 1e-5 to 5e-3 s (the wheels' slip dynamics need a short step)")
        if args.fixed_step and args.dt > 1.5e-3:
            raise SpecError(f"--dt = {args.dt:g} with --fixed-step: at most 1.5e-3 s (RK4 is unstable on the wheels' slip "
                            "dynamics above it at low speed)")  # fmt: skip


def _command(spec, args, out) -> tuple[list, list[str]]:
    """Run the command and write its files into ``out``; the files, and a line for each run
    that is not a result (a car that cannot follow its cycle)."""

    if args.command == "cornering":
        return _cornering(spec, args, out), []
    if args.command == "driveability":
        from .driveline.report import write_driveability_report
        from .driveline.study import run_driveability_study

        from rich.progress import Progress

        motor = _motor_maps(spec)
        with Progress(transient=True) as bar:  # about ten steps of about a second each
            task = bar.add_task("driveability", total=10)
            study = run_driveability_study(spec, motor, progress=lambda i, n, label: bar.update(task, completed=i, total=n,
                                                                                                  description=label))  # fmt: skip
        return write_driveability_report(study, out, plots=not args.no_plots), []
    _prepare_kernel(spec)
    if args.command == "optimal":
        from rich.progress import Progress

        from .optimal.report import write_optimal_report
        from .optimal.study import run_optimal_study

        with Progress(transient=True) as bar:
            task = bar.add_task("optimal", total=1)
            study = run_optimal_study(spec, cycles=args.cycle, dt=args.dt, soc_step=args.soc_step,
                                      convergence=not args.no_convergence, strings=args.strings,
                                      charge_sustaining=not args.free_final_soc,
                                      progress=lambda i, n, label: bar.update(task, completed=i, total=n, description=label))  # fmt: skip
        return write_optimal_report(study, out, plots=not args.no_plots), []
    if args.command == "braking-study":
        from .studies.braking import (
            DEFAULT_DECELERATIONS,
            DEFAULT_SPEEDS_KMH,
            run_braking_study,
            write_braking_report,
        )

        motor = None
        if args.map_limits:
            from .spec import motor_tables

            motor = motor_tables(spec)
        study = run_braking_study(spec, args.speeds_kmh or DEFAULT_SPEEDS_KMH, args.decelerations or DEFAULT_DECELERATIONS,
                                  ideal_machines=not args.map_limits, motor=motor)  # fmt: skip
        files = write_braking_report(study, out, plots=not args.no_plots)
    elif args.command == "battery-sizing":
        from .studies.battery_sizing import SIZING_CYCLES
        from .studies.sizing_report import run_sizing_study, write_sizing_report

        res = run_sizing_study(spec, cycles=args.cycles or SIZING_CYCLES, strings=args.strings,
                               soc0=None if args.soc0_percent is None else [z / 100 for z in args.soc0_percent],
                               speeds_kmh=args.speeds_kmh, dt=args.dt, scheduler=args.scheduler)  # fmt: skip
        files = write_sizing_report(res, out, spec_text=args.spec.read_text(), plots=not args.no_plots)
    else:
        from .report import run_and_report

        grade = None if args.grade_percent is None else args.grade_percent / 100
        files, not_results = run_and_report(spec, args.cycle, out, repeat=args.repeat, plots=not args.no_plots, grade=grade,
                                            progress=True)  # fmt: skip
        return files, not_results
    return files, []


def main(argv=None) -> int:
    args = _parser().parse_args(argv)
    from .spec import load_vehicle_spec
    from p4base.specio import SpecError

    try:
        spec = load_vehicle_spec(args.spec)
        if args.motor_map is not None:  # drive the car with another machine
            spec = spec.model_copy(update={"rear_axle": spec.rear_axle.model_copy(update={"motor_map": str(args.motor_map)})})
        _check_options(args)
        from p4base.atomic import output_folder

        with output_folder(args.out, f"p4-vehicle {args.command}") as out:
            files, not_results = _command(spec, args, out)
    except (SpecError, OutputError) as e:
        print(f"p4-vehicle: error: {e}", file=sys.stderr)
        return 2
    except (ValueError, KeyError) as e:  # e.g. an unknown cycle name or a bad cycle file
        print(f"p4-vehicle: error: {e}", file=sys.stderr)
        return 2
    except OSError as e:  # reading: a spec, a cycle or a map file
        print(f"p4-vehicle: error: {e.filename or args.spec}: {describe(e)}", file=sys.stderr)
        return 2
    print(f"wrote {len(files)} files to {args.out}/")
    for line in not_results:
        print(f"p4-vehicle: not a result: {line}", file=sys.stderr)
    return 3 if not_results else 0


if __name__ == "__main__":
    sys.exit(main())
