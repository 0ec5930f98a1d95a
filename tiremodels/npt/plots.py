"""Figures of the non-pneumatic tire: the mesh by part, undeformed or deformed."""

from __future__ import annotations

import numpy as np
from matplotlib.axes import Axes
from matplotlib.collections import LineCollection, PolyCollection
from matplotlib.figure import Figure
from numpy.typing import ArrayLike

from tiremodels.npt.geometry import NPTMesh

__all__ = ["plot_npt_mesh"]

#: Fill colour of every solid part.
PART_COLOURS = {
    "inner_ring": "#8c8c8c",
    "spokes": "#4c72b0",
    "shear_band": "#dd8452",
    "tread": "#333333",
}


def plot_npt_mesh(
    npt: NPTMesh,
    displacement: ArrayLike | None = None,
    *,
    ax: Axes | None = None,
    window: tuple[float, float, float, float] | None = None,
    title: str | None = None,
) -> Figure:
    """The mesh by part (and the reinforcement layers as lines), optionally deformed.

    Parameters
    ----------
    npt : NPTMesh
        The mesh (:func:`~tiremodels.npt.geometry.build_npt_mesh`).
    displacement : array_like, shape (n_dofs,), optional
        Nodal displacement [m] to draw the deformed shape with (true scale).
    ax : Axes, optional
        Axes to draw on; a new figure otherwise.
    window : (x_min, x_max, z_min, z_max), optional
        Limits [m]; the whole tire by default.
    title : str, optional
        Axes title.
    """
    mesh = npt.mesh
    nodes = np.array(mesh.nodes)
    if displacement is not None:
        u = np.asarray(displacement, dtype=np.float64).reshape(-1, 2)
        if u.shape != nodes.shape:
            raise ValueError(f"displacement has {u.size} values, expected {nodes.size}")
        nodes = nodes + u
    if ax is None:
        figure = Figure(figsize=(7.0, 7.0))
        ax = figure.add_subplot()
    else:
        figure = ax.figure  # type: ignore[assignment]
    for part, colour in PART_COLOURS.items():
        polygons = nodes[mesh.blocks[part]] * 1e3
        ax.add_collection(
            PolyCollection(
                list(polygons),
                facecolors=colour,
                edgecolors=colour if part == "spokes" else "white",  # thin: no white edges
                linewidths=0.4 if part == "spokes" else 0.2,
                label=part.replace("_", " "),
            )
        )
    for layer in ("membrane_inner", "membrane_outer"):
        segments = nodes[mesh.blocks[layer]] * 1e3
        ax.add_collection(LineCollection(list(segments), colors="#c44e52", linewidths=1.0))
    ax.plot([], [], color="#c44e52", label="reinforcement layers")
    if window is None:
        r = npt.geometry.outer_radius * 1e3 * 1.05
        ax.set_xlim(-r, r)
        ax.set_ylim(-r, r)
    else:
        ax.set_xlim(window[0] * 1e3, window[1] * 1e3)
        ax.set_ylim(window[2] * 1e3, window[3] * 1e3)
    ax.set_aspect("equal")
    ax.set_xlabel("x [mm]")
    ax.set_ylabel("z [mm]")
    ax.legend(loc="upper right", fontsize=8)
    if title:
        ax.set_title(title)
    return figure
