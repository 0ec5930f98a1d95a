"""Figures of a Taguchi analysis: main-effects plots and a factor-sensitivity heatmap.

Every function returns a :class:`matplotlib.figure.Figure` built with the object-oriented API (no
pyplot state). Inputs are the tables of :mod:`tiremodels.doe.analysis`.
"""

from __future__ import annotations

import textwrap

import numpy as np
import pandas as pd
from matplotlib.axes import Axes
from matplotlib.figure import Figure, SubFigure

__all__ = ["main_effects_plot", "sensitivity_heatmap"]

_PANEL_WIDTH = 1.7  # inches per factor panel
_TITLE_WIDTH = 14  # characters per line of a factor title


def _level_means(table: pd.DataFrame) -> pd.DataFrame:
    """The ``"Level k"`` rows of a response table."""
    rows = [row for row in table.index if str(row).startswith("Level ")]
    if not rows:
        raise ValueError("not a response table: no 'Level k' rows")
    return table.loc[rows].astype(float)


def _effects_row(target: SubFigure, table: pd.DataFrame, heading: str, ylabel: str) -> list[Axes]:
    """One row of main-effects panels, one per factor, sharing the y axis."""
    means = _level_means(table)
    axes = list(np.atleast_1d(target.subplots(1, means.shape[1], sharey=True)))
    for ax, factor in zip(axes, means.columns, strict=True):
        column = means[factor].dropna()
        x = np.array([int(str(row).removeprefix("Level ")) for row in column.index])
        ax.plot(x, column.to_numpy(), marker="o", color="C0")
        # the mean of a factor's level means is the grand mean for a balanced (orthogonal) array
        ax.axhline(float(column.mean()), color="0.5", ls="--", lw=0.8)
        ax.set_xticks(x)
        ax.set_xlim(x.min() - 0.4, x.max() + 0.4)
        ax.set_title(textwrap.fill(str(factor), _TITLE_WIDTH), fontsize=8)
        ax.set_xlabel("level", fontsize=8)
        ax.tick_params(labelsize=7)
        ax.grid(True, alpha=0.3)
    axes[0].set_ylabel(ylabel, fontsize=8)
    target.suptitle(heading, fontsize=9)
    return axes


def main_effects_plot(
    means: pd.DataFrame, sn: pd.DataFrame | None = None, title: str = ""
) -> Figure:
    """Taguchi main-effects plot: level means of every factor, one small panel per factor.

    Parameters
    ----------
    means : pandas.DataFrame
        Response table (:func:`tiremodels.doe.analysis.response_table`) of the run means.
    sn : pandas.DataFrame, optional
        Response table of the SN ratios; drawn as a second row of panels below the means.
    title : str
        Figure title.

    Returns
    -------
    matplotlib.figure.Figure
        Top row "Main effects for means", bottom row "Main effects for SN ratios"; panels side
        by side sharing y within a row, x = level 1..k, dashed line at the grand mean (the mean
        of the factor's level means).
    """
    n_factors = means.shape[1]
    n_rows = 1 if sn is None else 2
    width = max(6.0, _PANEL_WIDTH * n_factors + 0.8)
    figure = Figure(figsize=(width, 3.0 * n_rows + (0.4 if title else 0.0)), layout="constrained")
    rows = figure.subfigures(n_rows, 1, squeeze=False).ravel()
    _effects_row(rows[0], means, "Main effects for means", "mean of means")
    if sn is not None:
        _effects_row(rows[1], sn, "Main effects for SN ratios", "mean of SN ratios [dB]")
    if title:
        figure.suptitle(title, fontsize=10)
    return figure


def _column_label(key: object) -> str:
    if isinstance(key, tuple):
        return "\n".join(str(part) for part in key)
    return str(key)


def sensitivity_heatmap(matrix: pd.DataFrame, title: str = "") -> Figure:
    """Heatmap of a sensitivity matrix: factors as rows, responses as columns.

    Parameters
    ----------
    matrix : pandas.DataFrame
        :func:`tiremodels.doe.analysis.sensitivity_matrix` output, values in 0..1 (share of
        the response's total Delta); MultiIndex columns are labelled one level per line.
    title : str
        Figure title.

    Returns
    -------
    matplotlib.figure.Figure
        Each cell annotated with its value, a colorbar from 0 to 1.
    """
    values = matrix.to_numpy(dtype=float)
    n_rows, n_columns = values.shape
    figure = Figure(
        figsize=(max(4.0, 0.9 * n_columns + 2.8), max(2.5, 0.42 * n_rows + 2.6)),
        layout="constrained",
    )
    ax = figure.subplots()
    image = ax.imshow(values, vmin=0.0, vmax=1.0, cmap="viridis", aspect="auto")
    ax.set_xticks(np.arange(n_columns))
    labels = [_column_label(key) for key in matrix.columns]
    long_labels = max((len(label) for label in labels), default=0) > 10
    ax.set_xticklabels(
        labels,
        fontsize=8,
        rotation=40 if long_labels else 0,
        ha="right" if long_labels else "center",
    )
    ax.set_yticks(np.arange(n_rows))
    ax.set_yticklabels([str(factor) for factor in matrix.index], fontsize=8)
    ax.set_xlabel("response")
    ax.set_ylabel("factor")
    for i in range(n_rows):
        for j in range(n_columns):
            value = values[i, j]
            text = "" if np.isnan(value) else f"{value:.2f}"
            # dark text on the bright (yellow) end of viridis, white on the dark end
            color = "black" if value > 0.6 else "white"
            ax.text(j, i, text, ha="center", va="center", fontsize=7, color=color)
    colorbar = figure.colorbar(image, ax=ax)
    colorbar.set_label("share of the response's total Delta", fontsize=8)
    if title:  # wrapped to the width of the figure (about 12 characters per inch at 9 pt)
        width_inches = figure.get_size_inches()[0]
        ax.set_title(textwrap.fill(title, max(20, int(12 * width_inches))), fontsize=9)
    return figure
