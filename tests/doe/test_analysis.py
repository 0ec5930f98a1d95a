"""Taguchi analysis against hand-worked examples (``docs/theory/doe_analysis.md``)."""

from __future__ import annotations

import math

import numpy as np
import pandas as pd
import pytest
from scipy import stats

from tiremodels.doe.analysis import (
    AnalysisError,
    anova,
    optimal_levels,
    predict,
    response_table,
    sensitivity_matrix,
    sn_ratio,
    sn_ratios,
)

# L4 (2^3), 0-based
L4 = pd.DataFrame([[0, 0, 0], [0, 1, 1], [1, 0, 1], [1, 1, 0]], columns=["A", "B", "C"])

# L9 (3^4), 0-based
L9 = pd.DataFrame(
    [
        [0, 0, 0, 0],
        [0, 1, 1, 1],
        [0, 2, 2, 2],
        [1, 0, 1, 2],
        [1, 1, 2, 0],
        [1, 2, 0, 1],
        [2, 0, 2, 1],
        [2, 1, 0, 2],
        [2, 2, 1, 0],
    ],
    columns=["A", "B", "C", "D"],
)
# sum 153, grand mean m = 17; SST = 49+25+9+4+4+0+9+16+64 = 180
Y9 = pd.Series([10.0, 12.0, 14.0, 15.0, 19.0, 17.0, 20.0, 21.0, 25.0])
# level means (3 runs each) and SS_factor = 3 * sum (m_level - 17)^2:
#   A: 12, 17, 22             SS_A = 3 (25 + 0 + 25)          = 150
#   B: 15, 52/3, 56/3         SS_B = 3 (4 + 1/9 + 25/9)       = 62/3
#   C: 16, 52/3, 53/3         SS_C = 3 (1 + 1/9 + 4/9)        = 14/3
#   D: 18, 49/3, 50/3         SS_D = 3 (1 + 4/9 + 1/9)        = 14/3   (sum = 180 = SST)
SST = 180.0
SS = {"A": 150.0, "B": 62.0 / 3.0, "C": 14.0 / 3.0, "D": 14.0 / 3.0}


def _hand_ss(levels: pd.DataFrame, y: pd.Series, factor: str) -> float:
    m = y.mean()
    return float(sum(len(g) * (g.mean() - m) ** 2 for _, g in y.groupby(levels[factor])))


# --- SN ratios ----------------------------------------------------------------------------


def test_sn_ratios_follow_minitab_formulas_on_two_replicates() -> None:
    y = [2.0, 4.0]  # ybar = 3, s^2 = 2 (ddof 1), n = 2
    assert sn_ratio(y, "larger") == pytest.approx(-10 * math.log10((1 / 4 + 1 / 16) / 2))
    assert sn_ratio(y, "larger") == pytest.approx(8.061799739838872)  # -10 log10(5/32)
    assert sn_ratio(y, "smaller") == pytest.approx(-10.0)  # -10 log10((4 + 16)/2)
    assert sn_ratio(y, "nominal") == pytest.approx(10 * math.log10(9 / 2))
    assert sn_ratio(y, "nominal_i") == pytest.approx(-10 * math.log10(2))
    assert sn_ratio(y, "nominal_adjusted") == pytest.approx(10 * math.log10((9 - 2 / 2) / 2))


def test_sn_ratios_on_three_replicates() -> None:
    y = np.array([1.0, 2.0, 3.0])  # ybar = 2, s^2 = 1
    assert sn_ratio(y, "nominal") == pytest.approx(10 * math.log10(4.0))
    assert sn_ratio(y, "nominal_i") == pytest.approx(0.0, abs=1e-12)
    assert sn_ratio(y, "nominal_adjusted") == pytest.approx(10 * math.log10(4 - 1 / 3))
    assert sn_ratio(y, "smaller") == pytest.approx(-10 * math.log10(14 / 3))


def test_nominal_sn_of_a_single_response_is_an_error() -> None:
    for kind in ("nominal", "nominal_i", "nominal_adjusted"):
        with pytest.raises(AnalysisError, match="single response"):
            sn_ratio([5.0], kind)


def test_larger_is_better_with_a_zero_response_is_an_error() -> None:
    with pytest.raises(AnalysisError, match="infinite"):
        sn_ratio([0.0, 3.0], "larger")


def test_zero_variance_nominal_sn_names_the_run() -> None:
    responses = pd.DataFrame({"n1": [1.0, 2.0], "n2": [2.0, 2.0]}, index=["run 1", "run 2"])
    with pytest.raises(AnalysisError, match="run 2"):
        sn_ratios(responses, "nominal")


def test_sn_ratios_give_one_value_per_run() -> None:
    responses = pd.DataFrame({"n1": [2.0, 1.0], "n2": [4.0, 3.0]}, index=[7, 8])
    ratios = sn_ratios(responses, "nominal")
    assert list(ratios.index) == [7, 8]
    assert ratios[7] == pytest.approx(10 * math.log10(9 / 2))
    assert ratios[8] == pytest.approx(10 * math.log10(4 / 2))


# --- response table -----------------------------------------------------------------------


def test_response_table_of_an_l4_by_hand() -> None:
    y = pd.Series([10.0, 20.0, 30.0, 60.0])
    table = response_table(L4, y)
    # A: (10+20)/2 = 15, (30+60)/2 = 45; B: (10+30)/2 = 20, (20+60)/2 = 40;
    # C: (10+60)/2 = 35, (20+30)/2 = 25
    expected = pd.DataFrame(
        {"A": [15.0, 45.0, 30.0, 1.0], "B": [20.0, 40.0, 20.0, 2.0], "C": [35.0, 25.0, 10.0, 3.0]},
        index=["Level 1", "Level 2", "Delta", "Rank"],
    )
    pd.testing.assert_frame_equal(table, expected)
    assert optimal_levels(table, "max") == {"A": 1, "B": 1, "C": 0}
    assert optimal_levels(table, "min") == {"A": 0, "B": 0, "C": 1}


def test_tied_deltas_share_the_smallest_rank() -> None:
    # A: 0.5, 2.5 (Delta 2); B: 0.5, 2.5 (Delta 2); C: (0+4)/2 = 2, (1+1)/2 = 1 (Delta 1)
    table = response_table(L4, pd.Series([0.0, 1.0, 1.0, 4.0]))
    assert table.loc["Rank"].tolist() == [1.0, 1.0, 3.0]
    # C and D of the L9 have Delta 5/3 from different sums: still a tie
    assert response_table(L9, Y9).loc["Rank"].tolist() == [1.0, 2.0, 3.0, 3.0]


def test_response_table_pads_factors_with_fewer_levels_with_nan() -> None:
    levels = L9[["A"]].assign(two=[0, 1, 0, 1, 0, 1, 0, 1, 0])
    table = response_table(levels, Y9)
    assert list(table.index) == ["Level 1", "Level 2", "Level 3", "Delta", "Rank"]
    assert np.isnan(table.loc["Level 3", "two"])
    # two: level 1 runs 1,3,5,7,9: (10+14+19+20+25)/5 = 17.6; level 2: (12+15+17+21)/4 = 16.25
    assert table.loc["Level 1", "two"] == pytest.approx(17.6)
    assert table.loc["Delta", "two"] == pytest.approx(17.6 - 16.25)


# --- ANOVA --------------------------------------------------------------------------------


def test_anova_of_an_l9_with_three_factors_matches_hand_sums_of_squares() -> None:
    result = anova(L9[["A", "B", "C"]], Y9)
    table = result.table
    for factor in ("A", "B", "C"):
        assert _hand_ss(L9, Y9, factor) == pytest.approx(SS[factor], abs=1e-12)
    error_ss = SST - SS["A"] - SS["B"] - SS["C"]  # = 14/3, by difference
    ve = error_ss / 2  # = 7/3
    assert result.error_dof == 2
    assert result.error_variance == pytest.approx(7 / 3, abs=1e-9)
    assert result.grand_mean == pytest.approx(17.0, abs=1e-12)
    assert result.pooled == ()
    assert list(table.index) == ["A", "B", "C", "Error", "Total"]
    assert list(table.columns) == ["dof", "SS", "MS", "F", "p", "percent", "pure_percent"]
    assert table["dof"].tolist() == [2, 2, 2, 2, 8]
    np.testing.assert_allclose(table["SS"], [150, 62 / 3, 14 / 3, error_ss, SST], atol=1e-9)
    # F = MS / Ve: 75/(7/3) = 225/7, (31/3)/(7/3) = 31/7, (7/3)/(7/3) = 1
    np.testing.assert_allclose(table["F"].iloc[:3], [225 / 7, 31 / 7, 1.0], atol=1e-9)
    np.testing.assert_allclose(
        table["p"].iloc[:3], stats.f.sf([225 / 7, 31 / 7, 1.0], 2, 2), atol=1e-9
    )
    assert table.loc["C", "p"] == pytest.approx(0.5, abs=1e-9)  # F(2,2) at 1: sf = 1/(1+F)
    assert table.loc["Error", "MS"] == pytest.approx(ve, abs=1e-9)
    assert np.isnan(table.loc["Error", "F"])
    np.testing.assert_allclose(
        table["percent"], [100 * 150 / 180, 100 * (62 / 3) / 180, 100 * (14 / 3) / 180,
                           100 * (14 / 3) / 180, 100.0], atol=1e-9,
    )  # fmt: skip
    # pure: (SS - 2 Ve)/SST; error (SS_e + Ve * 6)/SST
    pure = [
        100 * (150 - 14 / 3) / 180,
        100 * (62 / 3 - 14 / 3) / 180,
        100 * (14 / 3 - 14 / 3) / 180,
        100 * (14 / 3 + 7 / 3 * 6) / 180,
        100.0,
    ]
    np.testing.assert_allclose(table["pure_percent"], pure, atol=1e-9)
    assert table["pure_percent"].iloc[:4].sum() == pytest.approx(100.0, abs=1e-9)


def test_pooling_a_factor_adds_its_ss_and_dof_to_the_error() -> None:
    result = anova(L9[["A", "B", "C"]], Y9, pool=["C"])
    table = result.table
    assert result.pooled == ("C",)
    assert list(table.index) == ["A", "B", "Error", "Total"]
    assert result.error_dof == 4
    assert table.loc["Error", "SS"] == pytest.approx(SS["C"] + SS["D"], abs=1e-9)  # 28/3
    ve = (28 / 3) / 4  # = 7/3 again
    assert result.error_variance == pytest.approx(ve, abs=1e-9)
    assert table.loc["A", "F"] == pytest.approx(75 / ve, abs=1e-9)
    assert table.loc["A", "p"] == pytest.approx(stats.f.sf(75 / ve, 2, 4), abs=1e-9)
    assert table.loc["B", "p"] == pytest.approx(stats.f.sf((31 / 3) / ve, 2, 4), abs=1e-9)
    # pure percent: A (150 - 14/3)/180 = 80.74 %, B 16/180 = 8.89 %, Error (28/3 + 4 Ve)/180
    assert table.loc["A", "pure_percent"] == pytest.approx(100 * (436 / 3) / 180, abs=1e-9)
    assert table.loc["B", "pure_percent"] == pytest.approx(100 * 16 / 180, abs=1e-9)
    assert table.loc["Error", "pure_percent"] == pytest.approx(100 * (56 / 3) / 180, abs=1e-9)


def test_anova_of_an_l4_with_two_factors() -> None:
    y = pd.Series([10.0, 20.0, 30.0, 60.0])  # m = 30, SST = 400+100+0+900 = 1400
    result = anova(L4[["A", "B"]], y)
    # SS_A = 4 * 15^2 = 900, SS_B = 4 * 10^2 = 400, error = 100 (1 dof, = SS_C)
    np.testing.assert_allclose(result.table["SS"], [900, 400, 100, 1400], atol=1e-9)
    assert result.table.loc["A", "F"] == pytest.approx(9.0, abs=1e-9)
    assert result.table.loc["A", "p"] == pytest.approx(stats.f.sf(9.0, 1, 1), abs=1e-9)


def test_factors_named_c_and_with_spaces_work() -> None:
    levels = L9[["A", "B", "C"]].set_axis(["C", "my factor", "I"], axis=1)
    result = anova(levels, Y9, pool=["I"])
    assert list(result.table.index) == ["C", "my factor", "Error", "Total"]
    assert result.table.loc["C", "SS"] == pytest.approx(150.0, abs=1e-9)
    assert result.table.loc["my factor", "SS"] == pytest.approx(62 / 3, abs=1e-9)
    assert result.pooled == ("I",)


def test_saturated_l9_gives_nan_f_and_p_not_zero() -> None:
    result = anova(L9, Y9)
    assert result.error_dof == 0
    assert result.table.loc["Error", "dof"] == 0
    assert result.table["F"].isna().all()
    assert result.table["p"].isna().all()
    np.testing.assert_allclose(result.table["SS"].iloc[:4], list(SS.values()), atol=1e-9)


def test_auto_pool_makes_a_saturated_fit_testable() -> None:
    # C and D each carry (14/3)/180 = 2.6 % < 5 %: both pooled, fe = 4
    result = anova(L9, Y9, auto_pool=0.05)
    assert result.pooled == ("C", "D")
    assert result.error_dof == 4
    assert np.isfinite(result.table.loc[["A", "B"], ["F", "p"]].to_numpy()).all()
    # a threshold below every share still pools the smallest effect(s) until fe >= 2
    result = anova(L9, Y9, auto_pool=0.001)
    assert result.error_dof == 2
    assert result.pooled == ("C",)  # C and D tie at 14/3; the stable sort takes C first


def test_constant_responses_are_an_error() -> None:
    with pytest.raises(AnalysisError, match="all responses equal"):
        anova(L9, pd.Series([3.0] * 9))


def test_pooling_an_unknown_factor_is_an_error() -> None:
    with pytest.raises(AnalysisError, match="not factors"):
        anova(L9, Y9, pool=["E"])


# --- prediction ---------------------------------------------------------------------------


def test_prediction_at_the_best_levels_of_the_l9_with_c_pooled() -> None:
    levels = L9[["A", "B", "C"]]
    result = anova(levels, Y9, pool=["C"])
    best = optimal_levels(response_table(levels, Y9))
    assert best == {"A": 2, "B": 2, "C": 2}
    prediction = predict(levels, Y9, best, anova_result=result)
    # m + (22 - 17) + (56/3 - 17) = 17 + 5 + 5/3
    assert prediction.mean == pytest.approx(23 + 2 / 3, abs=1e-9)
    assert prediction.n_eff == pytest.approx(9 / (1 + 2 + 2), abs=1e-12)  # 1.8
    f_crit = stats.f.ppf(0.95, 1, 4)  # 7.7086
    ve = 7 / 3
    assert prediction.ci_mean == pytest.approx(math.sqrt(f_crit * ve / 1.8), abs=1e-9)
    assert prediction.ci_mean == pytest.approx(3.1611, abs=1e-4)
    assert prediction.ci_confirmation == pytest.approx(
        math.sqrt(f_crit * ve * (1 / 1.8 + 1)), abs=1e-9
    )
    three = predict(levels, Y9, best, anova_result=result, confirmation_runs=3)
    assert three.ci_confirmation == pytest.approx(math.sqrt(f_crit * ve * (1 / 1.8 + 1 / 3)))
    assert prediction.levels == {"A": 2, "B": 2}


def test_prediction_with_selected_factors_pools_the_rest() -> None:
    direct = predict(L9[["A", "B", "C"]], Y9, {"A": 2, "B": 2}, factors=["A", "B"])
    pooled = predict(
        L9[["A", "B", "C"]], Y9, {"A": 2, "B": 2}, anova(L9[["A", "B", "C"]], Y9, pool=["C"])
    )
    assert direct == pooled


def test_prediction_needs_error_dof() -> None:
    with pytest.raises(AnalysisError, match="error dof"):
        predict(L9, Y9, {"A": 0, "B": 0, "C": 0, "D": 0})


# --- sensitivity matrix -------------------------------------------------------------------


def test_sensitivity_matrix_columns_sum_to_one_and_rank_like_delta() -> None:
    t4 = response_table(L4, pd.Series([10.0, 20.0, 30.0, 60.0]))  # Deltas 30, 20, 10
    t9 = response_table(L9[["A", "B", "C"]], Y9)  # Deltas 10, 11/3, 5/3
    matrix = sensitivity_matrix({"Fz": t4, "Fx": t9})
    assert list(matrix.columns) == ["Fz", "Fx"]
    np.testing.assert_allclose(matrix.sum(), [1.0, 1.0], atol=1e-12)
    np.testing.assert_allclose(matrix["Fz"], [0.5, 1 / 3, 1 / 6], atol=1e-12)
    np.testing.assert_allclose(matrix["Fx"], [10 / (46 / 3), (11 / 3) / (46 / 3), 5 / 46])
    for key, table in (("Fz", t4), ("Fx", t9)):
        assert matrix[key].rank(ascending=False).tolist() == table.loc["Rank"].tolist()


def test_sensitivity_matrix_with_response_speed_keys_has_multiindex_columns() -> None:
    t4 = response_table(L4, pd.Series([10.0, 20.0, 30.0, 60.0]))
    matrix = sensitivity_matrix({("Fz", 60.0): t4, ("Fz", 120.0): t4, ("Fx", 60.0): t4})
    assert isinstance(matrix.columns, pd.MultiIndex)
    assert list(matrix.columns) == [("Fz", 60.0), ("Fz", 120.0), ("Fx", 60.0)]
    assert matrix[("Fz", 120.0)]["A"] == pytest.approx(0.5)
    np.testing.assert_allclose(matrix["Fz"].sum(), [1.0, 1.0])
