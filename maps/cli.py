"""``motor-maps``: export a map file to other simulators, or build one from a CSV map.

    motor-maps export maps.h5 --format mat|csv|json|fastsim -o OUT
    motor-maps import map.csv envelope.csv -o maps.h5 [--dc-voltage 48] [--name NAME]

Exit code 2 with one line naming the file, the column and the row on bad input.
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

from .export import FORMATS
from .importers import ImportError_, import_csv_maps
from .io import MapFileError, read_map_file, write_map_file

__all__ = ["main"]


def main(argv=None) -> int:
    p = argparse.ArgumentParser(prog="motor-maps", description=__doc__.splitlines()[0])
    sub = p.add_subparsers(dest="command", required=True)
    e = sub.add_parser("export", help="export a map file")
    e.add_argument("map_file")
    e.add_argument("--format", required=True, choices=sorted(FORMATS))
    e.add_argument("-o", "--output", required=True, help="file (mat, json, fastsim) or folder (csv)")
    i = sub.add_parser("import", help="build a map file from a CSV map and envelope")
    i.add_argument("map_csv")
    i.add_argument("envelope_csv")
    i.add_argument("-o", "--output", required=True)
    i.add_argument("--dc-voltage", type=float, default=None, help="DC link [V], for the DC current")
    i.add_argument("--name", default="imported")
    args = p.parse_args(argv)
    try:
        if args.command == "export":
            out = FORMATS[args.format](read_map_file(args.map_file), Path(args.output))
        else:
            if args.dc_voltage is not None and not args.dc_voltage > 0:
                raise ImportError_(f"--dc-voltage = {args.dc_voltage}: must be positive")
            maps = import_csv_maps(args.map_csv, args.envelope_csv, args.dc_voltage, args.name)
            spec = f"imported: {Path(args.map_csv).name}, {Path(args.envelope_csv).name}\n"
            out = write_map_file(args.output, maps, spec, "p4-hybrid-motor import")
    except (MapFileError, ImportError_) as err:
        sys.stderr.write(f"motor-maps: error: {err}\n")
        return 2
    sys.stderr.write(f"wrote {out if not isinstance(out, list) else f'{len(out)} files'}\n")
    return 0


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
