"""The ``tiremodels`` command.

::

    tiremodels --version
    tiremodels tir show FILE               sections and values of a .tir file, in SI units
    tiremodels road plot SPEC --out F.png  plot a road, e.g. trapezoid:height=0.01,...
    tiremodels overview --out DIR          report on the bundled tires and reference roads

Errors end the command with a one-line message and exit status 2 (``--debug`` shows the
traceback). Later issues add ``run`` and ``study``.
"""

from __future__ import annotations

import argparse
import logging
import sys
from collections.abc import Callable, Mapping, Sequence
from pathlib import Path

from tiremodels import __version__

logger = logging.getLogger("tiremodels")

__all__ = ["main"]

_SI_SYMBOLS = {"length": "m", "force": "N", "angle": "rad", "mass": "kg", "time": "s",
               "pressure": "Pa"}  # fmt: skip


def si_unit_label(exponents: Mapping[str, int]) -> str:
    """Format dimension exponents as an SI unit label, e.g. {force: 1, length: -1} -> "N/m".

    A pure inverse time is shown as "Hz" (the .tir frequencies FREQ_* are in Hz).
    """
    if dict(exponents) == {"time": -1}:
        return "Hz"
    numerator = [
        _SI_SYMBOLS[q] + (f"^{e}" if e != 1 else "") for q, e in exponents.items() if e > 0
    ]
    denominator = [
        _SI_SYMBOLS[q] + (f"^{-e}" if e != -1 else "") for q, e in exponents.items() if e < 0
    ]
    if not numerator and not denominator:
        return ""
    top = " ".join(numerator) if numerator else "1"
    return top + ("/" + " ".join(denominator) if denominator else "")


def _tir_show(args: argparse.Namespace) -> int:
    from tiremodels.io.tir import dimension_of, read_tir

    tir = read_tir(args.file)
    out = sys.stdout
    version = tir.mf_version or "unknown"
    out.write(f"# {tir.source}  (MF {version}; values in SI units)\n")
    for section, values in tir.sections.items():
        if args.section and section.upper() != args.section.upper():
            continue
        out.write(f"[{section}]\n")
        for key, value in values.items():
            unit = "" if section == "UNITS" else si_unit_label(dimension_of(section, key))
            shown = repr(value) if isinstance(value, str) else f"{value:.10g}"
            out.write(f"  {key:<26} {shown:>16} {unit}\n".rstrip() + "\n")
    if tir.shape is not None and not args.section:
        out.write(f"[SHAPE] {' '.join(tir.shape.header)}: {len(tir.shape.rows)} rows\n")
    return 0


def _road_plot(args: argparse.Namespace) -> int:
    import numpy as np

    from tiremodels.road import parse_road_spec, plot_road

    road = parse_road_spec(args.spec)
    x = None
    if args.x_min is not None or args.x_max is not None:
        low, high = road.x_range
        x_min = args.x_min if args.x_min is not None else low
        x_max = args.x_max if args.x_max is not None else high
        if not (np.isfinite(x_min) and np.isfinite(x_max)) or x_max <= x_min:
            raise ValueError(f"--x-min {x_min} / --x-max {x_max}: need finite x_min < x_max")
        x = np.linspace(x_min, x_max, 4001)
    figure = plot_road(road, x=x)
    out = Path(args.out)
    out.parent.mkdir(parents=True, exist_ok=True)
    figure.savefig(out, dpi=120)
    print(f"wrote {out} ({road.describe()})")
    return 0


def _overview(args: argparse.Namespace) -> int:
    from tiremodels.overview import build_overview

    path = build_overview(Path(args.out))
    print(f"wrote {path}")
    return 0


def _parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(
        prog="tiremodels",
        description="One tire at several fidelities through one interface.",
    )
    parser.add_argument("--version", action="version", version=f"tiremodels {__version__}")
    verbosity = parser.add_mutually_exclusive_group()
    verbosity.add_argument("-v", "--verbose", action="count", default=0, help="more messages")
    verbosity.add_argument("-q", "--quiet", action="store_true", help="errors only")
    parser.add_argument("--debug", action="store_true", help="show tracebacks on errors")
    commands = parser.add_subparsers(dest="command", metavar="COMMAND")

    tir = commands.add_parser("tir", help=".tir property files").add_subparsers(
        dest="tir_command", metavar="ACTION", required=True
    )
    show = tir.add_parser("show", help="print sections and values in SI units")
    show.add_argument("file", help="path of a .tir file")
    show.add_argument("--section", help="print only this section")
    show.set_defaults(handler=_tir_show)

    road = commands.add_parser("road", help="road profiles").add_subparsers(
        dest="road_command", metavar="ACTION", required=True
    )
    plot = road.add_parser(
        "plot",
        help="plot a road profile",
        description="SPEC examples: 'trapezoid:height=0.01,top_length=0.05,ramp_length=0.01', "
        "'iso8608:class=C,length=100,seed=1', 'crg:PATH'.",
    )
    plot.add_argument("spec", help="road specification KIND[:key=value,...]")
    plot.add_argument("--out", required=True, help="output image (PNG, SVG, PDF)")
    plot.add_argument("--x-min", type=float, default=None, help="start of the plot [m]")
    plot.add_argument("--x-max", type=float, default=None, help="end of the plot [m]")
    plot.set_defaults(handler=_road_plot)

    overview = commands.add_parser(
        "overview", help="report on the bundled tire files and the reference roads"
    )
    overview.add_argument("--out", default="report", help="report folder (default: report)")
    overview.set_defaults(handler=_overview)
    return parser


def _configure_logging(verbose: int, quiet: bool) -> None:
    level = (
        logging.ERROR if quiet else (logging.WARNING, logging.INFO, logging.DEBUG)[min(verbose, 2)]
    )
    logging.basicConfig(level=level, format="%(levelname)s %(name)s: %(message)s")


def main(argv: Sequence[str] | None = None) -> int:
    """Run the command line; return the process exit status."""
    parser = _parser()
    args = parser.parse_args(argv)
    _configure_logging(args.verbose, args.quiet)
    handler: Callable[[argparse.Namespace], int] | None = getattr(args, "handler", None)
    if handler is None:
        parser.print_help()
        return 0
    try:
        return handler(args)
    except BrokenPipeError:  # output piped into `head` and closed early: not an error
        sys.stderr.close()
        return 0
    except Exception as error:  # one line for people, the traceback with --debug
        if args.debug:
            raise
        print(f"tiremodels: error: {error}", file=sys.stderr)
        return 2


if __name__ == "__main__":
    raise SystemExit(main())
