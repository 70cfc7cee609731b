"""``motor-maps``: export a map file to other simulators, or build one from a CSV map.

    motor-maps export maps.h5 --format mat|csv|json|fastsim [-o OUT]
    motor-maps import map.csv envelope.csv -o maps.h5 [--dc-voltage 48] [--name NAME]
    motor-maps check maps.h5 [more.h5 ...]

Exit code 2 with one line naming the file, the column and the row on bad input, or the path
of an output that cannot be written.
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

from p4base.atomic import OutputError, atomic_path, describe, output_folder

from .export import FORMATS
from .importers import ImportError_, import_csv_maps
from .io import MapFileError, read_map_file, write_map_file
from .validate import check_map_file

__all__ = ["default_export_path", "main"]

_SUFFIX = {"mat": ".mat", "json": ".json", "fastsim": "_fastsim.yaml", "csv": "_csv"}


def default_export_path(map_file: Path, fmt: str) -> Path:
    """Where an export goes without ``-o``: beside the map file, its stem and the format's
    suffix (``maps.mat``, ``maps.json``, ``maps_fastsim.yaml``, the folder ``maps_csv``)."""
    return map_file.with_name(map_file.stem + _SUFFIX[fmt])


def main(argv=None) -> int:
    fmt = argparse.ArgumentDefaultsHelpFormatter
    p = argparse.ArgumentParser(prog="motor-maps", description=__doc__.splitlines()[0])
    sub = p.add_subparsers(dest="command", required=True, metavar="COMMAND")
    e = sub.add_parser("export", help="export a map file", formatter_class=fmt,
                       description="Export a map file for another simulator (docs/formats.md says what each holds).")  # fmt: skip
    e.add_argument("map_file", help="the map file (HDF5), e.g. out/seed_48V/maps.h5")
    e.add_argument("--format", required=True, choices=sorted(FORMATS), help="mat: Simulink tables; csv: long and wide; json; fastsim: a FASTSim 3 ElectricMachine")
    e.add_argument("-o", "--output", default=None,
                   help="file (mat, json, fastsim) or folder (csv); default: beside the map file, maps.mat, maps.json, "
                        "maps_fastsim.yaml or maps_csv/")  # fmt: skip
    i = sub.add_parser("import", help="build a map file from a CSV map and envelope", formatter_class=fmt,
                       description="Build a map file from a catalogue efficiency or loss map and its torque envelope (CSV).")  # fmt: skip
    i.add_argument("map_csv", help="speed, torque and efficiency (or loss) columns")
    i.add_argument("envelope_csv", help="speed and torque limit columns")
    i.add_argument("-o", "--output", required=True, help="the map file to write (HDF5)")
    i.add_argument("--dc-voltage", type=float, default=None, help="DC link [V], for the DC current")
    i.add_argument("--name", default="imported", help="the machine's name in the file")
    c = sub.add_parser("check", help="check map files against docs/map-file.md", formatter_class=fmt,
                       description="Check map files against the contract (docs/map-file.md): one line per problem, exit 2 if any.")  # fmt: skip
    c.add_argument("map_files", nargs="+", help="map files (HDF5)")
    args = p.parse_args(argv)
    if args.command == "check":
        return _check(args.map_files)
    try:
        if args.command == "export":
            output = Path(args.output) if args.output is not None else default_export_path(Path(args.map_file), args.format)
            maps = read_map_file(args.map_file)
            if args.format == "csv":  # a folder of files: replaced as a whole
                with output_folder(output, "motor-maps export") as tmp:
                    out = FORMATS[args.format](maps, tmp)
                out = [output / Path(p).relative_to(tmp) for p in out]
            else:
                out = FORMATS[args.format](maps, output)
        else:
            if args.dc_voltage is not None and not args.dc_voltage > 0:
                raise ImportError_(f"--dc-voltage = {args.dc_voltage}: must be positive")
            maps = import_csv_maps(args.map_csv, args.envelope_csv, args.dc_voltage, args.name)
            spec = f"imported: {Path(args.map_csv).name}, {Path(args.envelope_csv).name}\n"
            with atomic_path(args.output) as tmp:  # checked before it takes the name (a previous file stays)
                write_map_file(tmp, maps, spec, "p4-hybrid-motor import")
                found = check_map_file(tmp)
                if found:  # what the import would write breaks the contract: not a map file
                    raise ImportError_(f"{args.map_csv}: the map it gives is not valid: {found[0]}")
            out = Path(args.output)
    except (MapFileError, ImportError_, OutputError) as err:
        sys.stderr.write(f"motor-maps: error: {err}\n")
        return 2
    except OSError as err:  # a file that cannot be read or written
        sys.stderr.write(f"motor-maps: error: {err.filename or args.output}: {describe(err)}\n")
        return 2
    sys.stderr.write(f"wrote {out if not isinstance(out, list) else f'{len(out)} files'}\n")
    return 0


def _check(paths) -> int:
    bad = 0
    for path in paths:
        found = check_map_file(path)
        if found:
            bad += 1
            for line in found:
                sys.stderr.write(f"motor-maps: {path}: {line}\n")
        else:
            sys.stdout.write(f"{path}: ok\n")
    return 2 if bad else 0


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
