"""Smoke tests of the Taguchi figures: layout, labels, annotations, and that they save."""

from __future__ import annotations

from pathlib import Path

import pandas as pd
from matplotlib.figure import Figure

from tiremodels.doe.analysis import response_table, sensitivity_matrix, sn_ratios
from tiremodels.doe.plots import main_effects_plot, sensitivity_heatmap

L9 = pd.DataFrame(
    [[0, 0, 0], [0, 1, 1], [0, 2, 2], [1, 0, 1], [1, 1, 2], [1, 2, 0], [2, 0, 2], [2, 1, 0],
     [2, 2, 1]],
    columns=["inflation pressure", "C", "belt stiffness of the tread band"],
)  # fmt: skip
RESPONSES = pd.DataFrame(
    {
        "noise 1": [10.0, 12.0, 14.0, 15.0, 19.0, 17.0, 20.0, 21.0, 25.0],
        "noise 2": [11.0, 13.0, 15.0, 16.0, 18.0, 18.0, 21.0, 22.0, 24.0],
    }
)


def _tables() -> tuple[pd.DataFrame, pd.DataFrame]:
    means = response_table(L9, RESPONSES.mean(axis=1))
    sn = response_table(L9, sn_ratios(RESPONSES, "nominal"))
    return means, sn


def test_main_effects_plot_has_a_row_of_means_and_a_row_of_sn_panels(tmp_path: Path) -> None:
    means, sn = _tables()
    figure = main_effects_plot(means, sn, title="L9 example")
    assert isinstance(figure, Figure)
    assert len(figure.axes) == 6
    figure.savefig(tmp_path / "main_effects.png")
    assert [len(sub.axes) for sub in figure.subfigs] == [3, 3]
    bottoms = [round(ax.get_window_extent().y0) for ax in figure.axes]
    assert len(set(bottoms[:3])) == 1 and len(set(bottoms[3:])) == 1
    assert bottoms[0] > bottoms[3]  # means on top, SN ratios below
    headings = [sub.get_suptitle() for sub in figure.subfigs]
    assert headings == ["Main effects for means", "Main effects for SN ratios"]
    assert figure.axes[0].get_ylabel() == "mean of means"
    assert figure.axes[3].get_ylabel() == "mean of SN ratios [dB]"
    assert all(ax.get_xlabel() == "level" for ax in figure.axes)
    assert "belt stiffness" in figure.axes[2].get_title()
    assert "\n" in figure.axes[2].get_title()  # long names are wrapped
    # x = level 1..3, dashed line at the grand mean (17.5 for the means)
    assert [int(t) for t in figure.axes[0].get_xticks()] == [1, 2, 3]
    dashed = [line for line in figure.axes[0].get_lines() if line.get_linestyle() == "--"]
    assert float(dashed[0].get_ydata()[0]) == RESPONSES.to_numpy().mean()
    assert (tmp_path / "main_effects.png").stat().st_size > 0


def test_main_effects_plot_without_sn_has_one_row(tmp_path: Path) -> None:
    means, _ = _tables()
    figure = main_effects_plot(means)
    assert len(figure.axes) == 3
    figure.savefig(tmp_path / "means.png")


def test_sensitivity_heatmap_is_annotated_with_a_colorbar(tmp_path: Path) -> None:
    means, sn = _tables()
    matrix = sensitivity_matrix({("mean", "60 km/h"): means, ("SN", "60 km/h"): sn})
    figure = sensitivity_heatmap(matrix, title="sensitivity")
    heat, colorbar = figure.axes
    assert len(heat.texts) == matrix.size
    assert heat.texts[0].get_text() == f"{matrix.iloc[0, 0]:.2f}"
    assert [t.get_text() for t in heat.get_yticklabels()] == list(L9.columns)
    assert heat.get_xticklabels()[0].get_text() == "mean\n60 km/h"
    assert "Delta" in colorbar.get_ylabel()
    figure.savefig(tmp_path / "heatmap.png")
    assert (tmp_path / "heatmap.png").stat().st_size > 0
