"""Data files the project wrote itself and ships with the package (tire property files).

``tire_file("205/55R16")`` gives the path of a bundled ``.tir`` file; ``available_tires()`` lists
them. How each number was obtained: ``docs/data.md``.
"""

from __future__ import annotations

from importlib.resources import files
from pathlib import Path

__all__ = ["available_tires", "resolve_tire", "tire_file"]

_TIRES = files(__name__).joinpath("tires")


def _normalise(name: str) -> str:
    return "".join(name.split()).replace("/", "_").upper().removesuffix(".TIR")


def available_tires() -> dict[str, Path]:
    """Map size designation (``"205/55R16"``) -> path of its bundled ``.tir`` file."""
    found: dict[str, Path] = {}
    for entry in sorted(_TIRES.iterdir(), key=lambda e: e.name):
        if entry.name.endswith(".tir"):
            found[entry.name.removesuffix(".tir").replace("_", "/", 1)] = Path(str(entry))
    return found


def tire_file(name: str) -> Path:
    """Path of a bundled tire file, by size designation (``"205/55R16"``, ``"205/55 R16"``).

    Raises
    ------
    KeyError
        If no bundled file matches; the message lists the bundled tires.
    """
    wanted = _normalise(name)
    for designation, path in available_tires().items():
        if _normalise(designation) == wanted:
            return path
    listed = ", ".join(available_tires())
    raise KeyError(f"no bundled tire file for {name!r}; bundled tires: {listed}")


def resolve_tire(text: str, folder: Path | None = None) -> Path:
    """A ``.tir`` path (relative to ``folder`` when given), or a bundled tire by designation.

    Raises
    ------
    FileNotFoundError
        If ``text`` is neither an existing file nor a bundled tire; the message lists these.
    """
    path = Path(text)
    if folder is not None and not path.is_absolute():
        path = folder / path
    if path.is_file():
        return path.resolve()
    try:
        return tire_file(text)
    except KeyError:
        raise FileNotFoundError(
            f"tire {text!r} is neither a file nor a bundled tire ({', '.join(available_tires())})"
        ) from None
