"""Write the project's own tire property files (``tiremodels/data/tires/*.tir``).

The three pneumatic tires of the source papers are 205/60 R15 (the rigid-ring/DOE paper's second
tire, for which TNO published a complete MF-Swift 6.2 example file), 205/55 R16 (the ALE FE paper)
and 265/45 R21 (the rigid-ring/DOE paper's first tire). The 205/60 R15 file takes the published
TNO values; the two others scale them by the size and inflation laws of ``docs/data.md``. Every
value carries a comment naming its origin.

Run from the repository root (it reads the published file from ``../shared/data``)::

    python tools/derive_tire_files.py            # rewrite the files
    python tools/derive_tire_files.py --check    # exit 1 if the checked-in files differ
"""

from __future__ import annotations

import argparse
import math
import sys
from dataclasses import dataclass
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

from tiremodels.io.tir import TirFile, read_tir  # noqa: E402
from tiremodels.size import TireSize, parse_size  # noqa: E402

REFERENCE_FILE = ROOT.parent / "shared" / "data" / "tir" / "TNO_car205_60R15.tir"
OUTPUT_DIR = ROOT / "tiremodels" / "data" / "tires"
CITATION = "TNO_car205_60R15.tir (TNO 2013, MF-Swift 6.2 example), published value"

# The keys the project's in-plane models use, by section, in file order.
KEYS: dict[str, tuple[str, ...]] = {
    "MODEL": ("FITTYP", "LONGVL", "VXLOW", "ROAD_INCREMENT", "ROAD_DIRECTION"),
    "DIMENSION": ("UNLOADED_RADIUS", "WIDTH", "RIM_RADIUS", "RIM_WIDTH", "ASPECT_RATIO"),
    "OPERATING_CONDITIONS": ("INFLPRES", "NOMPRES"),
    "INERTIA": ("MASS", "IXX", "IYY", "BELT_MASS", "BELT_IXX", "BELT_IYY", "GRAVITY"),
    "VERTICAL": (
        "FNOMIN", "VERTICAL_STIFFNESS", "VERTICAL_DAMPING", "BREFF", "DREFF", "FREFF", "Q_RE0",
        "Q_V1", "Q_V2", "Q_FZ2", "Q_FCX", "PFZ1", "BOTTOM_OFFST", "BOTTOM_STIFF",
    ),
    "STRUCTURAL": (
        "LONGITUDINAL_STIFFNESS", "FREQ_LONG", "FREQ_WINDUP", "DAMP_LONG", "DAMP_WINDUP",
        "DAMP_RESIDUAL", "DAMP_VLOW", "Q_BVX", "Q_BVT", "PCFX1", "PCFX2", "PCFX3",
    ),
    "CONTACT_PATCH": (
        "Q_RA1", "Q_RA2", "Q_RB1", "Q_RB2", "ELLIPS_SHIFT", "ELLIPS_LENGTH", "ELLIPS_HEIGHT",
        "ELLIPS_ORDER", "ELLIPS_MAX_STEP", "ELLIPS_NWIDTH", "ELLIPS_NLENGTH",
    ),
    "INFLATION_PRESSURE_RANGE": ("PRESMIN", "PRESMAX"),
    "VERTICAL_FORCE_RANGE": ("FZMIN", "FZMAX"),
    "LONG_SLIP_RANGE": ("KPUMIN", "KPUMAX"),
    "SCALING_COEFFICIENTS": ("LFZO", "LCX", "LMUX", "LEX", "LKX", "LHX", "LVX", "LMY"),
    "LONGITUDINAL_COEFFICIENTS": (
        "PCX1", "PDX1", "PDX2", "PDX3", "PEX1", "PEX2", "PEX3", "PEX4", "PKX1", "PKX2", "PKX3",
        "PHX1", "PHX2", "PVX1", "PVX2", "PPX1", "PPX2", "PPX3", "PPX4",
    ),
    "ROLLING_COEFFICIENTS": ("QSY1", "QSY2", "QSY3", "QSY4", "QSY7", "QSY8"),
}  # fmt: skip


# Geometry from the size designation: key -> (how, TireSize attribute).
SIZE_KEYS: dict[str, tuple[str, str]] = {
    "UNLOADED_RADIUS": ("rim radius + width x aspect ratio", "unloaded_radius"),
    "WIDTH": ("nominal section width", "width"),
    "RIM_RADIUS": ("half the rim diameter", "rim_radius"),
    "ASPECT_RATIO": ("nominal aspect ratio", "aspect_ratio"),
}


@dataclass(frozen=True)
class Target:
    """A tire to derive: its size, inflation pressure [Pa], nominal load [N] and where from."""

    size: str
    file_name: str
    pressure: float
    pressure_origin: str
    nominal_load: float | None
    load_origin: str
    paper: str


TARGETS = (
    Target(
        "205/60R15", "205_60R15.tir", 220000.0, CITATION, None, CITATION,
        "rigid-ring / Taguchi paper (seeds/001), noise-factor tire 2",
    ),
    Target(
        "205/55R16", "205_55R16.tir", 200000.0,
        "ALE FE paper (seeds/000): test cases at 2.0e5 and 2.5e5 Pa; the lower is nominal",
        4000.0, "ALE FE paper (seeds/000): 4000 N force-controlled test load",
        "ALE FE / MEM paper (seeds/000)",
    ),
    Target(
        "265/45R21", "265_45R21.tir", 250000.0,
        "[assumed] 2.5e5 Pa, a usual cold pressure for an SUV tire of this size",
        6300.0, "rigid-ring / Taguchi paper (seeds/001): its 6300 N load level",
        "rigid-ring / Taguchi paper (seeds/001), noise-factor tire 1",
    ),
)  # fmt: skip


def _number(value: float | int | str) -> float:
    if isinstance(value, str):
        raise TypeError(f"expected a number, got {value!r}")
    return float(value)


def derive(reference: TirFile, target: Target) -> tuple[list[tuple[str, str, object, str]], str]:
    """Return (section, key, value, origin) rows for one target tire, and a scaling summary."""
    ref_size = parse_size("205/60R15")
    size: TireSize = parse_size(target.size)
    ref = {k: _number(v) for s in KEYS if s in reference.sections for k, v in reference[s].items()
           if k in KEYS[s] and not isinstance(v, str)}  # fmt: skip
    same = target.size == "205/60R15"

    # Dimensionless scale ratios (docs/data.md, "Scaling laws").
    footprint = (size.width * size.unloaded_radius) / (ref_size.width * ref_size.unloaded_radius)
    radius = size.unloaded_radius / ref_size.unloaded_radius
    pressure = target.pressure / ref["NOMPRES"]
    stiffness = math.sqrt(footprint) * (1.0 + ref["PFZ1"] * (pressure - 1.0))
    frequency = math.sqrt(ref_size.section_height / size.section_height) * math.sqrt(pressure)
    load = (target.nominal_load / ref["FNOMIN"]) if target.nominal_load else stiffness
    summary = (
        f"size ratio W R0 = {footprint:.4f}, radius ratio = {radius:.4f}, pressure ratio = "
        f"{pressure:.4f}, stiffness ratio = {stiffness:.4f}, frequency ratio = {frequency:.4f}"
    )

    def scaled(key: str, factor: float, law: str) -> tuple[float, str]:
        if same:
            return ref[key], CITATION
        return ref[key] * factor, f"derived: TNO 205/60R15 value x {factor:.4f} ({law})"

    rows: list[tuple[str, str, object, str]] = []
    for section, keys in KEYS.items():
        for key in keys:
            origin = CITATION if same else "TNO 205/60R15 value kept (dimensionless or size-free)"
            value: object = reference[section].get(key)
            if key == "FITTYP":
                value = 62
            elif key in SIZE_KEYS:
                law, attribute = SIZE_KEYS[key]
                value = getattr(size, attribute)
                origin = f"from the size {target.size}: {law}"
                if same:
                    origin += f"; equals the {CITATION}"
            elif key == "RIM_WIDTH":
                value, origin = scaled(key, size.width / ref_size.width, "width ratio")
            elif key in ("INFLPRES", "NOMPRES"):
                value, origin = target.pressure, target.pressure_origin
            elif key in ("MASS", "BELT_MASS"):
                value, origin = scaled(key, footprint, "mass ~ W R0")
            elif key in ("IXX", "IYY", "BELT_IXX", "BELT_IYY"):
                value, origin = scaled(key, footprint * radius**2, "inertia ~ W R0^3")
            elif key in ("VERTICAL_STIFFNESS", "LONGITUDINAL_STIFFNESS"):
                value, origin = scaled(key, stiffness, "stiffness ~ sqrt(W R0) (1 + PFZ1 dp)")
            elif key == "VERTICAL_DAMPING":
                value, origin = scaled(key, math.sqrt(stiffness * footprint), "~ sqrt(c m)")
            elif key == "FNOMIN":
                if target.nominal_load is not None:
                    value, origin = target.nominal_load, target.load_origin
                else:
                    value, origin = ref[key], CITATION
            elif key == "FZMAX":
                value, origin = scaled(key, load, "with FNOMIN")
            elif key in ("FREQ_LONG", "FREQ_WINDUP"):
                value, origin = scaled(key, frequency, "f ~ sqrt(p / h_sidewall)")
            if value is None:
                raise KeyError(f"{REFERENCE_FILE} lacks [{section}] {key}")
            if isinstance(value, float) and not same:
                value = float(f"{value:.6g}")
            rows.append((section, key, value, origin))
    return rows, summary


def render(target: Target, rows: list[tuple[str, str, object, str]], summary: str) -> str:
    """Format the rows as a ``.tir`` file (SI units), each value with its origin comment."""
    lines = [
        "[MDI_HEADER]",
        "FILE_TYPE                = 'tir'",
        "FILE_VERSION             = 3.0",
        "FILE_FORMAT              = 'ASCII'",
        "!",
        f"! tiremodels property file for a {target.size} passenger-car tire (in-plane keys only)",
        f"! Tire of the {target.paper}.",
        "! Written by tools/derive_tire_files.py; every value says where it comes from.",
        "! Derivation and scaling laws: docs/data.md.",
        f"! Scaling from the TNO 205/60 R15 file: {summary}",
        "!",
        "$------------------------------------------------------------------units",
        "[UNITS]",
        "LENGTH                   = 'meter'",
        "FORCE                    = 'newton'",
        "ANGLE                    = 'radians'",
        "MASS                     = 'kg'",
        "TIME                     = 'second'",
        "PRESSURE                 = 'pascal'",
    ]
    current = None
    for section, key, value, origin in rows:
        if section != current:
            lines.append(f"${'-' * (70 - len(section))}{section.lower()}")
            lines.append(f"[{section}]")
            current = section
        text = repr(value) if isinstance(value, float) else str(value)
        lines.append(f"{key:<24} = {text:<16} $ {origin}")
    return "\n".join(lines) + "\n"


def main(argv: list[str] | None = None) -> int:
    """Write (or with ``--check`` compare) the tire files; return a process exit code."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--check", action="store_true", help="compare, do not write")
    args = parser.parse_args(argv)
    if not REFERENCE_FILE.is_file():
        print(f"the published reference file is missing: {REFERENCE_FILE}", file=sys.stderr)
        return 2
    reference = read_tir(REFERENCE_FILE)
    differs = []
    for target in TARGETS:
        rows, summary = derive(reference, target)
        text = render(target, rows, summary)
        path = OUTPUT_DIR / target.file_name
        if args.check:
            if not path.is_file() or path.read_text() != text:
                differs.append(path.name)
        else:
            path.parent.mkdir(parents=True, exist_ok=True)
            path.write_text(text)
            print(f"wrote {path.relative_to(ROOT)}: {summary}")
    if differs:
        print(
            f"out of date: {', '.join(differs)} (run tools/derive_tire_files.py)", file=sys.stderr
        )
        return 1
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
