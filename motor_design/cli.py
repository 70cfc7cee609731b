"""``design-motor spec.yaml [-o DIR]``: run the design pipeline on a spec.

Exit codes: 0 done, 2 bad input, a design that cannot meet its targets, a machine whose maps
are not a result (an empty envelope) or an output that cannot be written (one line on stderr
naming the field or the path, the value and what is allowed). The output folder is replaced as a
whole (``p4base.atomic.output_folder``): on an error, or a kill at any moment, it holds the
previous complete run or the new one, never a mix.
"""

from __future__ import annotations

import argparse
import hashlib
import json
import sys
from datetime import datetime, timezone
from pathlib import Path

from . import __version__
from p4base.atomic import OutputError, atomic_write_bytes, describe, output_folder
from .sizing import DesignError
from .spec import SpecError, load_spec, schema
from .winding import WindingError

__all__ = ["main", "write_outputs"]


def default_output(spec_path) -> Path:
    """The output folder without ``-o``: ``out/<spec file stem>`` (``examples/seed_48V.yaml``
    -> ``out/seed_48V``, the folder ``examples/vehicle/c_suv_p4.yaml`` reads its map from)."""
    return Path("out") / Path(spec_path).stem


def _json_default(o):
    import numpy as np

    if isinstance(o, np.generic):
        return o.item()
    if isinstance(o, np.ndarray):
        return o.tolist()
    raise TypeError(f"not JSON serialisable: {type(o).__name__}")


def write_outputs(res, out_dir: Path, quiet: bool = True) -> list[Path]:
    """Write the design summary, the report, the figures and the GLB model into ``out_dir``
    (the CLI gives the temporary folder of :func:`p4base.atomic.output_folder`).

    Everything is computed in memory first; each file is then written atomically. A map file
    that breaks its own contract (``maps.validate``: an empty envelope, no feasible point, NaN
    where the machine runs) raises :class:`DesignError`: it is not a design.
    """
    from .report import figures, markdown_report

    meta = {
        "generator": f"p4-hybrid-motor {__version__}",
        "created": datetime.now(timezone.utc).isoformat(timespec="seconds"),
        "spec_sha256": hashlib.sha256(res.spec_text.encode()).hexdigest(),
    }
    summary = {"meta": meta, **res.summary()}
    files: dict[str, bytes] = {"design.json": json.dumps(summary, indent=2, default=_json_default).encode()}
    figs = figures(res)
    if res.fem is not None:
        from .fem.report import fem_data, fem_figures

        files["fem.json"] = json.dumps(fem_data(res.fem), indent=2, default=_json_default).encode()
        figs.update(fem_figures(res.fem))
    files.update(figs)
    files["report.md"] = markdown_report(res, meta, list(figs)).encode()
    if res.mesh is not None:
        files["machine.glb"] = res.mesh.export_glb()
    written = []
    if res.maps is not None:
        from maps.io import write_map_file

        from maps.validate import check_map_file

        sets = [("maps.h5", res.maps, "the machine's maps")]
        if res.fem is not None and res.fem.maps is not None:
            sets.append(("maps_fem.h5", res.fem.maps, "the field solution's maps"))
        for name, maps, what in sets:
            written.append(write_map_file(out_dir / name, maps, res.spec_text, meta["generator"]))
            found = check_map_file(written[-1])
            if found:
                more = f" (and {len(found) - 1} more)" if len(found) > 1 else ""
                raise DesignError(f"{what} are not a result: {found[0]}{more}")
    for name, data in files.items():
        written.append(atomic_write_bytes(out_dir / name, data))
    return written


def _parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(prog="design-motor", description=__doc__.splitlines()[0])
    p.add_argument("spec", nargs="?", help="the design spec (YAML)")
    p.add_argument("-o", "--output", help="output folder (default: out/<spec file name without .yaml>, e.g. out/seed_48V, "
                                          "where the shipped vehicle spec looks for the map file)")
    p.add_argument("--schema", action="store_true", help="print the spec's JSON Schema and exit")
    p.add_argument("-q", "--quiet", action="store_true", help="no progress display")
    p.add_argument("--fem", action="store_true", help="also the 2D finite-element check (fem.json, fem_*.png; about a minute; "
                                                      "the spec's fem.enabled does the same)")
    return p


def main(argv: list[str] | None = None) -> int:
    args = _parser().parse_args(argv)
    if args.schema:
        sys.stdout.write(json.dumps(schema(), indent=2) + "\n")
        return 0
    if not args.spec:
        _parser().print_usage(sys.stderr)
        sys.stderr.write("design-motor: error: give a spec file (or --schema)\n")
        return 2
    from .pipeline import MACHINE_STAGES, STAGES, run_design

    try:
        spec, text = load_spec(args.spec)
        if args.fem and hasattr(spec, "machine"):
            raise SpecError(f"--fem: {args.spec} gives a machine by its parameters (machine:), which has no cross-section "
                            "to solve; the finite-element check needs a design spec (vehicle, duty, motor)")  # fmt: skip
        out_dir = Path(args.output) if args.output else default_output(args.spec)
        if out_dir.exists() and not out_dir.is_dir():
            raise SpecError(f"-o {out_dir}: exists and is not a folder")
        if args.quiet:
            with output_folder(out_dir, f"design-motor {__version__}") as tmp:  # an unwritable target fails first
                res = run_design(spec, text, fem=args.fem or None)
                files = write_outputs(res, tmp)
        else:
            from rich.progress import BarColumn, Progress, TextColumn, TimeElapsedColumn

            with Progress(
                TextColumn("[bold]{task.description}"), BarColumn(), TextColumn("{task.completed}/{task.total}"),
                TimeElapsedColumn(), transient=False, console=None,
            ) as bar:  # fmt: skip
                fem = (args.fem or spec.fem.enabled) if not hasattr(spec, "machine") else False
                stages = (*(MACHINE_STAGES if hasattr(spec, "machine") else STAGES), *(("fem",) if fem else ()), "report and figures")
                task = bar.add_task("design", total=len(stages))

                def progress(stage: str) -> None:
                    main_stage = stage.split(":")[0]  # "fem: cogging" is a step of the fem stage
                    bar.update(task, description=stage, completed=stages.index(main_stage))

                with output_folder(out_dir, f"design-motor {__version__}") as tmp:
                    res = run_design(spec, text, progress=progress, fem=args.fem or None)
                    progress("report and figures")
                    files = write_outputs(res, tmp)
                bar.update(task, description="done", completed=len(stages))
    except (SpecError, DesignError, WindingError, OutputError) as e:
        sys.stderr.write(f"design-motor: error: {e}\n")
        return 2
    except OSError as e:  # reading: the spec, a cycle file
        sys.stderr.write(f"design-motor: error: {e.filename or args.spec}: {describe(e)}\n")
        return 2
    if not args.quiet:
        sys.stderr.write(f"wrote {len(files)} files to {out_dir}/ (report.md, design.json, maps.h5, figures"
                         + (", fem.json" if res.fem is not None else "")
                         + (", maps_fem.h5" if res.fem is not None and res.fem.maps is not None else "") + ")\n")
    return 0

if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
