"""Tire size designations: ISO metric ("205/55R16") and non-pneumatic flotation ("26x9N14").

Geometry from a designation (SI units):

* metric ``W/AR R D``: section width ``W`` [mm], aspect ratio ``AR`` [%], rim diameter ``D`` [in];
  unloaded radius = D/2 + W * AR (the nominal sidewall height), rim radius = D/2.
* flotation ``OD x W N D`` (or ``OD x W R D``, ``OD x W - D``): outer diameter ``OD`` [in],
  width ``W`` [in], rim diameter ``D`` [in]; ``N`` marks a non-pneumatic tire (Michelin's use).
"""

from __future__ import annotations

import re
from dataclasses import dataclass
from typing import Literal

__all__ = ["TireSize", "parse_size"]

INCH = 0.0254  # m

_METRIC = re.compile(
    r"""^\s*(?:P|LT|T)?\s*
    (?P<width>\d{3})\s*/\s*(?P<aspect>\d{2,3})\s*
    (?:(?P<speed>[A-Z]{1,2})(?=R))?
    (?P<construction>R|ZR|B|D|-)\s*
    (?P<rim>\d{2}(?:\.\d)?)
    (?:\s+\d{2,3}(?:/\d{2,3})?\s*[A-Z]?)?\s*$""",
    re.VERBOSE | re.IGNORECASE,
)
_FLOTATION = re.compile(
    r"""^\s*(?P<outer>\d{2}(?:\.\d+)?)\s*[xX]\s*(?P<width>\d{1,2}(?:\.\d+)?)\s*
    (?P<construction>N|R|-|NHS)\s*(?P<rim>\d{2}(?:\.\d)?)\s*$""",
    re.VERBOSE | re.IGNORECASE,
)


@dataclass(frozen=True)
class TireSize:
    """Geometry read from a size designation.

    Attributes
    ----------
    designation : str
        The text as given.
    width : float
        Nominal section width [m].
    rim_radius : float
        Nominal rim (bead seat) radius [m].
    unloaded_radius : float
        Nominal free radius of the tire [m].
    aspect_ratio : float
        Section height over section width [-].
    construction : {"radial", "bias", "non-pneumatic"}
        Construction code.
    """

    designation: str
    width: float
    rim_radius: float
    unloaded_radius: float
    aspect_ratio: float
    construction: Literal["radial", "bias", "non-pneumatic"]

    @property
    def section_height(self) -> float:
        """Unloaded radius minus rim radius [m]."""
        return self.unloaded_radius - self.rim_radius

    @property
    def outer_diameter(self) -> float:
        """Twice the unloaded radius [m]."""
        return 2.0 * self.unloaded_radius


def parse_size(designation: str) -> TireSize:
    """Parse a tire size designation.

    Parameters
    ----------
    designation : str
        ISO metric such as ``"205/55R16"``, ``"265/45 R21"``, ``"P205/60R15 91V"``, or a
        flotation / non-pneumatic size such as ``"26x9N14"``.

    Returns
    -------
    TireSize
        The nominal geometry in SI units.

    Raises
    ------
    ValueError
        If the text matches neither form; the message shows both expected forms.
    """
    if not isinstance(designation, str):
        raise ValueError(f"size = {designation!r} must be a string such as '205/55R16'")
    metric = _METRIC.match(designation)
    if metric is not None:
        width = int(metric["width"]) / 1000.0
        aspect = int(metric["aspect"]) / 100.0
        rim_radius = float(metric["rim"]) * INCH / 2.0
        code = metric["construction"].upper()
        construction: Literal["radial", "bias", "non-pneumatic"] = (
            "radial" if code in {"R", "ZR"} else "bias"
        )
        if not 0.2 <= aspect <= 1.2:
            raise ValueError(
                f"size = {designation!r}: aspect ratio {aspect * 100:.0f} % must lie in 20..120 %"
            )
        return TireSize(
            designation=designation.strip(),
            width=width,
            rim_radius=rim_radius,
            unloaded_radius=rim_radius + width * aspect,
            aspect_ratio=aspect,
            construction=construction,
        )
    flotation = _FLOTATION.match(designation)
    if flotation is not None:
        outer_radius = float(flotation["outer"]) * INCH / 2.0
        width = float(flotation["width"]) * INCH
        rim_radius = float(flotation["rim"]) * INCH / 2.0
        if rim_radius >= outer_radius:
            raise ValueError(
                f"size = {designation!r}: rim diameter {flotation['rim']} in must be smaller "
                f"than the outer diameter {flotation['outer']} in"
            )
        code = flotation["construction"].upper()
        return TireSize(
            designation=designation.strip(),
            width=width,
            rim_radius=rim_radius,
            unloaded_radius=outer_radius,
            aspect_ratio=(outer_radius - rim_radius) / width,
            construction="non-pneumatic" if code.startswith("N") else "radial",
        )
    raise ValueError(
        f"size = {designation!r} is not a tire size designation; expected metric "
        "'WIDTH/ASPECT R RIM' such as '205/55R16' or flotation 'OUTERxWIDTH N RIM' "
        "such as '26x9N14'"
    )
