"""The ``tiremodels`` command.

::

    tiremodels --version
    tiremodels tir show FILE               sections and values of a .tir file, in SI units
    tiremodels road plot SPEC --out F.png  plot a road, e.g. trapezoid:height=0.01,...
    tiremodels run cleat ... --out DIR     roll a tire over a cleat (any model: --model SPEC)
    tiremodels run static ...              press a tire onto a flat road (curve, pressure)
    tiremodels overview --out DIR          report on the bundled tires and reference roads
    tiremodels study list                  the bundled studies (DOE or comparison kind)
    tiremodels study run FILE --out DIR    run a study (file or bundled name), write its report

Errors end the command with a one-line message and exit status 2 (``--debug`` shows the
traceback).
"""

from __future__ import annotations

import argparse
import logging
import sys
from collections.abc import Callable, Mapping, Sequence
from pathlib import Path
from typing import TYPE_CHECKING, Literal

from tiremodels import __version__

if TYPE_CHECKING:
    from tiremodels.model import TireModel
    from tiremodels.rigs import Rig, RigResult, RoadRunResult, StaticLoadResult

logger = logging.getLogger("tiremodels")

__all__ = ["main"]

_SI_SYMBOLS = {
    "length": "m",
    "force": "N",
    "angle": "rad",
    "mass": "kg",
    "time": "s",
    "pressure": "Pa",
}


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


def _model(args: argparse.Namespace) -> TireModel:
    """The model of ``--model SPEC``, or the rigid ring of ``--tire``."""
    from tiremodels.calibrate.spec import parse_model_spec
    from tiremodels.comparison import build_model
    from tiremodels.data import resolve_tire
    from tiremodels.model import registered_models
    from tiremodels.rigidring import RigidRingTire, SolverOptions

    if args.model is None:
        integrator: Literal["cvodes", "rk4"] = args.integrator or "cvodes"
        return RigidRingTire.from_tir(
            resolve_tire(args.tire), solver=SolverOptions(integrator=integrator)
        )
    if args.integrator is not None:
        raise ValueError(
            f"--integrator {args.integrator} is for the rigid ring of --tire; with --model, "
            "give the model's options in its SPEC (e.g. rigid-ring:205/60R15:integrator=rk4)"
        )
    spec = parse_model_spec(args.model)
    if getattr(registered_models()[spec.fidelity], "from_tir", None) is None:
        if spec.tire != "-":
            raise ValueError(
                f"--model {args.model}: fidelity {spec.fidelity!r} is not built from a tire "
                f"file; write its TIRE as '-', e.g. {spec.fidelity}:-:mesh=coarse"
            )
        return build_model(spec.fidelity, "", spec.options)
    return build_model(spec.fidelity, resolve_tire(spec.tire), spec.options)


def _check_fields_folder(fields: str | None, out: str | None) -> None:
    """Refuse a ``--fields`` folder that writing would destroy, before anything runs.

    The field folder is replaced whole (atomically), so it must not be, contain or lie inside
    ``--out``, and an existing non-empty folder must hold an earlier field output (its
    ``README.txt`` and a ``.pvd`` collection), not other files.
    """
    if fields is None:
        return
    target = Path(fields).resolve()
    if out is not None:
        other = Path(out).resolve()
        if target == other or other in target.parents or target in other.parents:
            raise ValueError(
                f"--fields {fields}: must be another folder than --out {out}, neither inside "
                "the other (each is replaced whole when written)"
            )
    if target.exists():
        if not target.is_dir():
            raise ValueError(f"--fields {fields}: exists and is not a folder")
        earlier = (target / "README.txt").is_file() and any(target.glob("*.pvd"))
        if any(target.iterdir()) and not earlier:
            raise ValueError(
                f"--fields {fields}: the folder exists and holds other files than an earlier "
                "field output (it would be replaced whole); give a new or empty folder"
            )


def _run_with_fields(model: TireModel, rig: Rig, args: argparse.Namespace) -> RigResult:
    """``model.run(rig)``, the refusal of fields said in the command line's terms."""
    from tiremodels.rigs import FieldsUnavailableError

    try:
        return model.run(rig)
    except FieldsUnavailableError as error:
        shown = args.model or f"the rigid ring of --tire {args.tire}"
        raise ValueError(
            f"--fields: {shown} writes no fields for this test ({error}); drop --fields, or "
            "run an FE or NPT model, e.g. --model fe:205/55R16:mesh=coarse"
        ) from error


def _write_fields(result: StaticLoadResult | RoadRunResult, target: str) -> str:
    """Write a result's field history into the folder ``target``; a one-line summary."""
    from tiremodels.report import atomic_folder

    fields = result.fields
    assert fields is not None  # the rig asked for fields: the result holds them or raised
    out = Path(target)
    with atomic_folder(out) as folder:
        files = fields.write(folder)
    noun = "file" if len(files) == 1 else "files"
    return f"wrote {len(files)} field {noun} to {out} ({', '.join(fields.meshes)}; README.txt)"


def _run_cleat(args: argparse.Namespace) -> int:
    from tiremodels.plots import plot_road_run, plot_road_run_spectra
    from tiremodels.report import atomic_folder
    from tiremodels.rigidring import RigidRingTire
    from tiremodels.rigs import Modal, RoadRun, RoadRunResult
    from tiremodels.road import parse_road_spec

    _check_fields_folder(args.fields, args.out)
    road = parse_road_spec(args.cleat)
    speed = args.speed_kph / 3.6
    model = _model(args)
    ring = isinstance(model, RigidRingTire)
    options = {
        "load": args.load,
        "axle": args.axle,
        "sample_rate": args.sample_rate,
        "fields": args.fields is not None,
        "field_stride": args.field_stride,
    }
    if args.distance is not None:
        start = args.start if args.start is not None else 0.0
        rig = RoadRun(road=road, speed=speed, start=start, distance=args.distance, **options)
    else:  # past the cleat by --after (the ring: at least 1 s of rolling for its spectrum)
        rig = RoadRun.past_feature(
            road, speed, after=args.after, start=args.start, min_duration=1.0 if ring else 0.0,
            **options,
        )  # fmt: skip
    result = _run_with_fields(model, rig, args)
    assert isinstance(result, RoadRunResult)
    modes = None
    if ring:  # the ring's modes mark the spectrum (the FE tire's Modal is a longer run)
        modes = model.run(Modal(load=args.load, speed=speed, rim="free")).modes  # type: ignore[attr-defined]
    table = result.timeseries
    columns = ["t", "x", "Fx", "Fz", "My", "contact_normal_force", "effective_height",
               "effective_slope"]  # fmt: skip
    export = table[[c for c in columns if c in table.columns]].rename(
        columns={
            "contact_normal_force": "Fz_contact",
            "effective_height": "w",
            "effective_slope": "beta_y",
        }
    )
    out = Path(args.out)
    with atomic_folder(out) as folder:
        export.to_csv(folder / "timeseries.csv", index=False)
        plot_road_run(result).savefig(folder / "forces.png", dpi=110)
        plot_road_run_spectra(result, modal=modes).savefig(folder / "spectrum.png", dpi=110)
    print(
        f"wrote {out}/timeseries.csv, forces.png, spectrum.png: {rig.describe()}; "
        f"Fz {table['Fz'].min():.0f}..{table['Fz'].max():.0f} N, "
        f"Fx {table['Fx'].min():.0f}..{table['Fx'].max():.0f} N "
        f"({result.wall_time * 1e3:.0f} ms)"
    )
    if args.fields is not None:
        print(_write_fields(result, args.fields))
    return 0


def _run_static(args: argparse.Namespace) -> int:
    from tiremodels.report import atomic_folder
    from tiremodels.rigs import StaticLoad, StaticLoadResult

    _check_fields_folder(args.fields, args.out)
    model = _model(args)
    fields = args.fields is not None
    if args.load is not None:
        rig = StaticLoad(loads=tuple(args.load), fields=fields)
    else:
        rig = StaticLoad(deflections=tuple(args.deflection), fields=fields)
    result = _run_with_fields(model, rig, args)
    assert isinstance(result, StaticLoadResult)
    curve = result.curve
    for _, row in curve.iterrows():
        print(
            f"Fz {row['Fz']:.1f} N, deflection {row['deflection'] * 1e3:.3f} mm, "
            f"radial stiffness {row['radial_stiffness'] / 1e3:.2f} kN/m, "
            f"contact length {row['contact_length'] * 1e3:.1f} mm"
        )
    if args.out is not None:
        out = Path(args.out)
        with atomic_folder(out) as folder:
            curve.to_csv(folder / "curve.csv", index=False)
            if result.pressure is not None:
                result.pressure.to_csv(folder / "pressure.csv", index=False)
        print(f"wrote {out}/curve.csv{', pressure.csv' if result.pressure is not None else ''}")
    if fields:
        print(_write_fields(result, args.fields))
    return 0


def _add_model_options(parser: argparse.ArgumentParser, what: str) -> None:
    """``--tire`` (the rigid ring) or ``--model SPEC`` (any registered fidelity)."""
    which = parser.add_mutually_exclusive_group(required=True)
    which.add_argument(
        "--tire", help=f"{what} the rigid ring of a .tir file or bundled size (205/60R15)"
    )
    which.add_argument(
        "--model", metavar="SPEC",
        help="any model: FIDELITY:TIRE[:key=value,...], e.g. fe:205/55R16:mesh=coarse, "
        "npt:-:mesh=coarse (a model not built from a .tir file takes '-')",
    )  # fmt: skip
    parser.add_argument(
        "--integrator", choices=("cvodes", "rk4"), default=None,
        help="with --tire: the ring's integrator (default cvodes)",
    )  # fmt: skip
    parser.add_argument(
        "--fields", metavar="DIR", default=None,
        help="also write the FE fields (deformed mesh, displacement, stress, contact and cavity "
        "pressure) to DIR: one .vtu per output, .pvd collections, README.txt (FE and NPT "
        "models; needs meshio: pip install 'tiremodels[fields]')",
    )  # fmt: skip


def _study_run(args: argparse.Namespace) -> int:
    from tiremodels.rigstudy import RigStudyResult
    from tiremodels.study import StudyResult, run_study

    executor: Literal["serial", "processes", "dask"] = "serial"
    if args.scheduler:
        executor = "dask"
    elif args.workers > 1:
        executor = "processes"
    result = run_study(
        args.file,
        args.out,
        executor=executor,
        workers=args.workers,
        scheduler=args.scheduler,
        retry_failed=args.retry_failed,
        progress=not args.quiet,
    )
    failed = int((result.runs["status"] != "ok").sum())
    computed = len(result.runs) - result.reused
    print(
        f"wrote {result.report}: {len(result.runs)} runs ({failed} failed); {computed} computed "
        f"in {result.wall_time:.1f} s, {result.reused} reused from {Path(args.out) / 'runs'}"
    )
    if isinstance(result, StudyResult):
        for _, row in result.comparison.iterrows():
            print(f"  paper: {row['paper']} -> {row['agreement']}")
    elif isinstance(result, RigStudyResult):
        for _, row in result.published.iterrows():
            print(f"  {row['quantity']}: ours {row['ours']}, published {row['published']} "
                  f"{row['difference']}".rstrip())  # fmt: skip
    else:
        for _, row in result.expectations.iterrows():
            print(f"  expect: {row['comparison']} [{row['road']}]: {row['expectation']} -> "
                  f"{row['verdict']}")  # fmt: skip
    return 0


def _study_list(args: argparse.Namespace) -> int:
    from tiremodels.study import StudySpec, bundled_studies, load_study

    for name, path in bundled_studies().items():
        spec = load_study(path)
        if isinstance(spec, StudySpec):
            kind, runs = "doe", len(spec.design().runs()) * len(spec.speeds_kph)
        else:
            kind, runs = spec.kind, spec.run_count
        print(f"{name:<32} {kind:<10} {runs:>4} runs  {spec.title}")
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

    run = commands.add_parser("run", help="run a virtual test").add_subparsers(
        dest="run_command", metavar="TEST", required=True
    )
    cleat = run.add_parser(
        "cleat",
        help="roll a tire over a cleat (the rigid ring, or any model with --model)",
        description="Writes OUT/timeseries.csv (t [s], x [m], Fx, Fz [N], My [N m], "
        "Fz_contact [N]; the rigid ring also w [m], beta_y [rad]; ISO-W), OUT/forces.png and "
        "OUT/spectrum.png; with --fields DIR the FE fields every --field-stride samples.",
    )
    _add_model_options(cleat, "roll")
    cleat.add_argument("--speed-kph", type=float, required=True, help="forward speed [km/h]")
    cleat.add_argument("--load", type=float, required=True, help="vertical load [N]")
    cleat.add_argument(
        "--cleat",
        required=True,
        help="road spec, e.g. trapezoid:height=0.01,top_length=0.05,ramp_length=0.01,start=1",
    )
    cleat.add_argument("--axle", choices=("fixed", "free"), default="fixed")
    cleat.add_argument("--out", required=True, help="output folder")
    cleat.add_argument("--sample-rate", type=float, default=2000.0, help="output rate [Hz]")
    cleat.add_argument(
        "--start",
        type=float,
        default=None,
        help="road position at t = 0 [m] (default: 0.5 m before the cleat)",
    )
    cleat.add_argument(
        "--after",
        type=float,
        default=1.0,
        help="distance to roll past the cleat [m] (default 1; the rigid ring rolls at least 1 s)",
    )
    cleat.add_argument("--distance", type=float, default=None, help="distance to roll [m]")
    cleat.add_argument(
        "--field-stride", type=int, default=1, metavar="N",
        help="with --fields: one field file every N output samples (default 1)",
    )  # fmt: skip
    cleat.set_defaults(handler=_run_cleat)

    static = run.add_parser(
        "static",
        help="press a tire onto a flat road (the rigid ring, or any model with --model)",
        description="Prints Fz, deflection, radial stiffness and contact length per point; "
        "writes OUT/curve.csv and OUT/pressure.csv with --out, the FE fields (one file per "
        "point) with --fields DIR.",
    )
    _add_model_options(static, "press")
    target = static.add_mutually_exclusive_group(required=True)
    target.add_argument("--load", type=float, nargs="+", metavar="N", help="loads [N]")
    target.add_argument("--deflection", type=float, nargs="+", metavar="M", help="deflections [m]")
    static.add_argument("--out", default=None, help="output folder for the tables")
    static.set_defaults(handler=_run_static)

    study = commands.add_parser("study", help="DOE and comparison studies").add_subparsers(
        dest="study_command", metavar="ACTION", required=True
    )
    study_run = study.add_parser(
        "run",
        help="run a study file (or a bundled study by name) and write its report",
        description="Writes OUT/report.html, OUT/figures/*.png, OUT/tables/*.csv (a comparison "
        "study also OUT/spectra.csv); the run store OUT/runs/ lets a rerun skip every finished "
        "run.",
    )
    study_run.add_argument("file", help="study TOML file, or a name from `tiremodels study list`")
    study_run.add_argument("--out", required=True, help="output folder")
    where = study_run.add_mutually_exclusive_group()
    where.add_argument("--workers", type=int, default=1, help="local worker processes")
    where.add_argument("--scheduler", default=None, help="Dask scheduler address (tcp://...)")
    study_run.add_argument(
        "--retry-failed", action="store_true", help="run again the runs that failed before"
    )
    study_run.set_defaults(handler=_study_run)
    study_list = study.add_parser("list", help="the bundled studies, with their kind")
    study_list.set_defaults(handler=_study_list)

    calibrate = commands.add_parser(
        "calibrate",
        help="calibrate the rigid ring from another model's virtual tests, write a .tir",
        description="Runs the virtual tests (static press, modes, cleat runs) on the reference "
        "model, identifies the rigid ring's stiffness, contact length, modal, enveloping and "
        "damping parameters, and writes FILE.tir and a fit report (FILE_report/). A fe-mem "
        "reference is trained first on the fit's cleat run (kept in FILE_reduction/).",
    )
    calibrate.add_argument(
        "--from-model", required=True, metavar="SPEC",
        help="reference model FIDELITY:TIRE[:key=value,...], e.g. fe:205/55R16:mesh=coarse",
    )  # fmt: skip
    calibrate.add_argument("--out", required=True, help="the calibrated .tir file to write")
    calibrate.add_argument(
        "--prior", default=None,
        help="ring to start from: .tir file or bundled size (default: the reference's tire)",
    )  # fmt: skip
    calibrate.add_argument("--report", default=None, help="report folder (default FILE_report)")
    calibrate.add_argument("--load", type=float, default=4000.0, help="operating load [N]")
    calibrate.add_argument(
        "--fit-speed-kph", type=float, default=30.0, help="speed of the dynamic fit [km/h]"
    )
    calibrate.add_argument(
        "--validation-speed-kph", type=float, default=60.0,
        help="speed of the held-out cleat run [km/h]",
    )  # fmt: skip
    calibrate.set_defaults(handler=_calibrate)

    overview = commands.add_parser(
        "overview", help="report on the bundled tire files and the reference roads"
    )
    overview.add_argument("--out", default="report", help="report folder (default: report)")
    overview.set_defaults(handler=_overview)
    return parser


def _calibrate(args: argparse.Namespace) -> int:
    from pathlib import Path

    import numpy as np

    from tiremodels.calibrate import CalibrationPlan, calibrate_ring
    from tiremodels.calibrate.spec import build_reference, parse_model_spec
    from tiremodels.data import resolve_tire
    from tiremodels.rigidring import RigidRingTire, SolverOptions

    spec = parse_model_spec(args.from_model)
    out = Path(args.out)
    if out.suffix.lower() != ".tir":
        raise ValueError(f"--out {out}: expected a .tir file name")
    if not out.parent.is_dir():
        raise FileNotFoundError(f"--out {out}: the folder {out.parent} does not exist")
    plan = CalibrationPlan(
        load=args.load,
        fit_speed_kph=args.fit_speed_kph,
        validation_speed_kph=args.validation_speed_kph,
    )
    prior_tire = resolve_tire(args.prior if args.prior is not None else spec.tire)
    prior = RigidRingTire.from_tir(prior_tire, solver=SolverOptions(integrator="rk4"))
    reference = build_reference(spec, plan, out.with_name(f"{out.stem}_reduction"))
    result = calibrate_ring(reference, prior, plan)
    report = Path(args.report) if args.report is not None else out.with_name(f"{out.stem}_report")
    result.write_report(report)
    result.write_tir(out)
    targets = result.targets
    fitted = targets[targets["fitted"]]
    worst = fitted.iloc[int(np.argmax(fitted["error_calibrated"].abs().to_numpy()))]
    held = result.validation.set_index("metric")["calibrated"]
    correlations = ", ".join(
        f"{name} {value:.3f}" for name, value in held.items() if str(name).endswith("correlation")
    )
    print(f"wrote {out} ({len(result.values)} calibrated keys) and {report / 'report.html'}")
    print(
        f"largest error on a fitted target: {100 * worst['error_calibrated']:+.2f} % "
        f"({worst['metric']}); {correlations}"
    )
    print(f"{result.wall_times['total']:.0f} s")
    return 0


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
