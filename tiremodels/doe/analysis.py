"""Taguchi analysis of an inner/outer array experiment: SN ratios, response tables, ANOVA.

Inputs are plain pandas objects, so the module does not care how the runs were made:

- ``levels``: one row per inner-array run, one column per factor, 0-based level indices (ints);
- ``responses``: same index, one column per replicate (outer-array / noise condition), floats;
  or a Series with one value per run.

The formulas are in ``docs/theory/doe_analysis.md`` (SN ratios after Minitab, log base 10,
sample standard deviation with ``ddof=1``; percent contribution and prediction after Taguchi).
"""

from __future__ import annotations

import warnings
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from typing import Any, Literal, cast

import numpy as np
import pandas as pd
import statsmodels.api as sm
import statsmodels.formula.api as smf
from numpy.typing import ArrayLike
from scipy import stats

__all__ = [
    "AnalysisError",
    "AnovaResult",
    "Prediction",
    "SNKind",
    "anova",
    "optimal_levels",
    "predict",
    "response_table",
    "sensitivity_matrix",
    "sn_ratio",
    "sn_ratios",
]

SNKind = Literal["larger", "smaller", "nominal", "nominal_i", "nominal_adjusted"]
"""Signal-to-noise ratio kinds (Minitab's names: larger/smaller is better, nominal is best)."""

_SN_KINDS: tuple[str, ...] = ("larger", "smaller", "nominal", "nominal_i", "nominal_adjusted")
_NOMINAL_KINDS = ("nominal", "nominal_i", "nominal_adjusted")
_ERROR = "Error"
_TOTAL = "Total"
_ANOVA_COLUMNS = ["dof", "SS", "MS", "F", "p", "percent", "pure_percent"]


class AnalysisError(ValueError):
    """An analysis that is undefined for the given data (infinite SN, constant responses, ...)."""


# --------------------------------------------------------------------------------------------
# SN ratios
# --------------------------------------------------------------------------------------------


def sn_ratio(values: ArrayLike, kind: SNKind) -> float:
    """Signal-to-noise ratio of one run's replicates [dB].

    Parameters
    ----------
    values : array_like
        The ``n`` replicate responses of one run (1-d, finite).
    kind : {"larger", "smaller", "nominal", "nominal_i", "nominal_adjusted"}
        ``larger``: ``-10 log10(mean(1/y^2))``; ``smaller``: ``-10 log10(mean(y^2))``;
        ``nominal``: ``10 log10(ybar^2/s^2)``; ``nominal_i``: ``-10 log10(s^2)``;
        ``nominal_adjusted``: ``10 log10((ybar^2 - s^2/n)/s^2)``; ``s`` with ``ddof=1``.

    Returns
    -------
    float
        The SN ratio [dB].

    Raises
    ------
    AnalysisError
        If the ratio is undefined or infinite: ``n = 1`` with a nominal kind, a zero value for
        larger-is-better, all zeros for smaller-is-better, zero variance for a nominal kind,
        ``ybar^2 <= s^2/n`` for the adjusted kind; or empty / non-finite values.
    """
    return _sn_ratio(values, kind, run=None)


def _sn_ratio(values: ArrayLike, kind: str, run: object | None) -> float:
    where = "" if run is None else f" (run {run!r})"
    if kind not in _SN_KINDS:
        raise AnalysisError(f"unknown SN kind {kind!r}{where}: expected one of {_SN_KINDS}")
    y = np.asarray(values, dtype=float).ravel()
    if y.size == 0:
        raise AnalysisError(f"SN ratio of no values{where}")
    if not np.all(np.isfinite(y)):
        raise AnalysisError(f"SN ratio needs finite values{where}, got {y.tolist()}")
    n = y.size
    if kind == "larger":
        if np.any(y == 0.0):
            raise AnalysisError(
                f"larger-is-better SN is infinite{where}: a response is zero (1/y^2 undefined)"
            )
        return float(-10.0 * np.log10(np.mean(1.0 / y**2)))
    if kind == "smaller":
        mean_square = float(np.mean(y**2))
        if mean_square == 0.0:
            raise AnalysisError(f"smaller-is-better SN is infinite{where}: all responses are zero")
        return float(-10.0 * np.log10(mean_square))
    if n == 1:
        raise AnalysisError(
            f"{kind!r} SN is undefined for a single response{where}: it needs the sample "
            "standard deviation of at least 2 replicates"
        )
    variance = float(np.var(y, ddof=1))
    if variance == 0.0:
        raise AnalysisError(f"{kind!r} SN is infinite{where}: the replicates have zero variance")
    if kind == "nominal_i":
        return float(-10.0 * np.log10(variance))
    mean = float(np.mean(y))
    if kind == "nominal":
        return float(10.0 * np.log10(mean**2 / variance))
    adjusted = mean**2 - variance / n
    if adjusted <= 0.0:
        raise AnalysisError(
            f"adjusted nominal SN is undefined{where}: ybar^2 - s^2/n = {adjusted:g} <= 0"
        )
    return float(10.0 * np.log10(adjusted / variance))


def sn_ratios(responses: pd.DataFrame | pd.Series, kind: SNKind) -> pd.Series:
    """SN ratio of every run (row) of a response table.

    Parameters
    ----------
    responses : pandas.DataFrame or pandas.Series
        One row per run, one column per replicate; a Series is one replicate per run.
    kind : SNKind
        See :func:`sn_ratio`.

    Returns
    -------
    pandas.Series
        SN ratio [dB] per run, same index as ``responses``, named ``"SN"``.

    Raises
    ------
    AnalysisError
        As :func:`sn_ratio`; the message names the run.
    """
    frame = responses.to_frame() if isinstance(responses, pd.Series) else responses
    ratios = [_sn_ratio(row, kind, run=run) for run, row in frame.iterrows()]
    return pd.Series(ratios, index=frame.index, name="SN", dtype=float)


# --------------------------------------------------------------------------------------------
# Response table
# --------------------------------------------------------------------------------------------


def _check_inputs(levels: pd.DataFrame, values: pd.Series) -> tuple[pd.DataFrame, pd.Series]:
    """Validate level indices and align the values to them."""
    if levels.shape[1] == 0:
        raise AnalysisError("levels has no factor columns")
    if len(set(levels.columns)) != levels.shape[1]:
        raise AnalysisError(f"factor names are not unique: {list(levels.columns)}")
    if len(values) != len(levels) or not values.index.equals(levels.index):
        raise AnalysisError(
            f"values ({len(values)} runs) must have the same index as levels ({len(levels)} runs)"
        )
    if levels.isna().any().any():
        raise AnalysisError("levels contains missing entries")
    as_int = levels.astype(int)
    if not (as_int == levels).all().all() or (as_int < 0).any().any():
        raise AnalysisError("levels must be 0-based integer level indices")
    y = values.astype(float)
    if not np.all(np.isfinite(y.to_numpy())):
        raise AnalysisError("values must be finite")
    return as_int, y


def _level_label(level: int) -> str:
    return f"Level {level + 1}"


def response_table(levels: pd.DataFrame, values: pd.Series) -> pd.DataFrame:
    """Taguchi response table: mean of ``values`` at each level of each factor.

    Parameters
    ----------
    levels : pandas.DataFrame
        One row per run, one column per factor, 0-based level indices.
    values : pandas.Series
        One value per run (a response mean or an SN ratio), same index as ``levels``.

    Returns
    -------
    pandas.DataFrame
        Rows ``"Level 1" .. "Level k"`` (``k`` the largest level count; NaN where a factor has
        fewer levels or a level has no run), ``"Delta"`` (max - min of the level means) and
        ``"Rank"`` (1 = largest Delta; ties share the smallest rank); columns are the factors.
    """
    levels, y = _check_inputs(levels, values)
    n_levels = int(levels.to_numpy().max()) + 1
    rows = [_level_label(level) for level in range(n_levels)]
    table = pd.DataFrame(index=[*rows, "Delta", "Rank"], columns=levels.columns, dtype=float)
    for factor in levels.columns:
        means = y.groupby(levels[factor]).mean()
        for level, mean in means.items():
            table.loc[_level_label(int(cast(int, level))), factor] = mean
    level_means = table.loc[rows]
    table.loc["Delta"] = level_means.max() - level_means.min()
    delta = pd.Series(table.loc["Delta"], dtype=float)
    scale = float(np.abs(delta.to_numpy()).max())
    # rank Deltas rounded to 9 significant digits of the largest: equal effects computed by
    # different sums can differ in the last bit and would otherwise not tie
    rounded = (delta / scale).round(9) if scale > 0.0 else delta
    table.loc["Rank"] = rounded.rank(ascending=False, method="min")
    return table


def optimal_levels(table: pd.DataFrame, goal: Literal["max", "min"] = "max") -> dict[str, int]:
    """Best level of every factor in a response table.

    Parameters
    ----------
    table : pandas.DataFrame
        A :func:`response_table` result.
    goal : {"max", "min"}
        Pick the level with the largest (e.g. SN ratios) or smallest level mean.

    Returns
    -------
    dict of str to int
        0-based level index per factor; on a tie the lowest level wins.
    """
    if goal not in ("max", "min"):
        raise AnalysisError(f"goal must be 'max' or 'min', got {goal!r}")
    level_rows = [row for row in table.index if str(row).startswith("Level ")]
    means = table.loc[level_rows].astype(float)
    best: dict[str, int] = {}
    for factor in means.columns:
        column = means[factor].to_numpy()
        if np.all(np.isnan(column)):
            raise AnalysisError(f"factor {factor!r} has no level means")
        index = np.nanargmax(column) if goal == "max" else np.nanargmin(column)
        best[str(factor)] = int(str(level_rows[int(index)]).removeprefix("Level ")) - 1
    return best


# --------------------------------------------------------------------------------------------
# ANOVA
# --------------------------------------------------------------------------------------------


@dataclass(frozen=True)
class AnovaResult:
    """ANOVA of a Taguchi experiment with all factors categorical.

    Attributes
    ----------
    table : pandas.DataFrame
        Index: the unpooled factors, ``"Error"``, ``"Total"``; columns ``dof``, ``SS``, ``MS``,
        ``F``, ``p``, ``percent`` (``SS/SST*100``) and ``pure_percent`` (Taguchi's
        ``(SS - dof*Ve)/SST*100``; Error: ``(SS_e + Ve*sum(dof_factors))/SST*100``). With 0
        error dof, ``MS`` of Error, ``F``, ``p`` and ``pure_percent`` are NaN.
    pooled : tuple of str
        Factors merged into the error.
    error_dof : int
        Error degrees of freedom ``fe``.
    error_variance : float
        Error variance ``Ve = SS_e / fe`` (NaN when ``fe = 0``).
    grand_mean : float
        Mean of all values ``m``.
    """

    table: pd.DataFrame
    pooled: tuple[str, ...]
    error_dof: int
    error_variance: float
    grand_mean: float


def _fit_sums_of_squares(
    levels: pd.DataFrame, y: pd.Series, factors: Sequence[str]
) -> tuple[dict[str, tuple[int, float]], int, float]:
    """Factor dof and SS, residual dof and SS of an OLS fit with every factor categorical."""
    # positional names: a factor called "C", "I", "Q", "y" or "my factor" would break patsy
    safe = {factor: f"f_{i}" for i, factor in enumerate(factors)}
    data = pd.DataFrame({safe[f]: levels[f].to_numpy() for f in factors})
    data["y"] = y.to_numpy()
    formula = "y ~ " + " + ".join(f"C({safe[f]})" for f in factors)
    model = smf.ols(formula, data=data).fit()
    residual_dof = round(float(model.df_resid))
    with warnings.catch_warnings():
        # statsmodels divides by the 0 residual dof of a saturated fit; F is recomputed below
        warnings.simplefilter("ignore", RuntimeWarning)
        # type II SS; a saturated fit has no scale for the Wald tests type II uses, so take the
        # sequential (type I) SS, identical to type II for an orthogonal array
        table = sm.stats.anova_lm(model, typ=2 if residual_dof > 0 else 1)
    effects = {
        f: (
            round(float(table.loc[f"C({safe[f]})", "df"])),
            float(table.loc[f"C({safe[f]})", "sum_sq"]),
        )
        for f in factors
    }
    residual_ss = float(model.ssr) if residual_dof > 0 else 0.0
    return effects, residual_dof, residual_ss


def anova(
    levels: pd.DataFrame,
    values: pd.Series,
    pool: Sequence[str] = (),
    auto_pool: float | None = None,
) -> AnovaResult:
    """Analysis of variance with every factor categorical, optionally pooling small effects.

    Parameters
    ----------
    levels : pandas.DataFrame
        One row per run, one column per factor, 0-based level indices.
    values : pandas.Series
        One value per run (mean or SN ratio).
    pool : sequence of str
        Factors to pool into the error: the model is refit without them (their SS and dof join
        the error).
    auto_pool : float, optional
        A fraction, e.g. 0.05: also pool every factor whose ``SS/SST`` in the full fit is below
        it. If the fit is then still saturated (0 error dof), pool the smallest-SS factors one
        by one until the error has at least 2 dof. At least one factor is always kept.

    Returns
    -------
    AnovaResult
        With 0 error dof (a saturated fit, e.g. an L9 with 4 factors) F and p are NaN, not the
        0 statsmodels prints.

    Raises
    ------
    AnalysisError
        Constant values (SST = 0), a factor with a single level, an unknown pooled factor, or
        pooling every factor.
    """
    levels, y = _check_inputs(levels, values)
    factors = [str(f) for f in levels.columns]
    levels = levels.set_axis(factors, axis=1)
    if np.ptp(y.to_numpy()) == 0.0:
        raise AnalysisError(
            f"all responses equal ({float(y.iloc[0]):g}): SST = 0, no variation to analyse"
        )
    for factor in factors:
        if levels[factor].nunique() < 2:
            raise AnalysisError(f"factor {factor!r} has a single level: it has no effect to test")
    unknown = [f for f in pool if f not in factors]
    if unknown:
        raise AnalysisError(f"pooled factors {unknown} are not factors of levels ({factors})")
    grand_mean = float(y.mean())
    total_ss = float(((y - grand_mean) ** 2).sum())

    pooled = set(pool)
    if auto_pool is not None:
        full_effects, _, _ = _fit_sums_of_squares(levels, y, factors)
        pooled |= {f for f, (_, ss) in full_effects.items() if ss / total_ss < auto_pool}
        # smallest SS first; SS equal to 9 digits (ties of an orthogonal array that differ in
        # the last bit) keep the column order
        by_size = sorted(factors, key=lambda f: round(full_effects[f][1] / total_ss, 9))
        if pooled >= set(factors):
            pooled.discard(by_size[-1])  # always keep the largest effect
        error_dof = len(y) - 1 - sum(full_effects[f][0] for f in factors if f not in pooled)
        if error_dof == 0:  # still saturated: pool the smallest effects until fe >= 2
            for factor in by_size[:-1]:
                if error_dof >= 2:
                    break
                if factor not in pooled:
                    pooled.add(factor)
                    error_dof += full_effects[factor][0]
    kept = [f for f in factors if f not in pooled]
    if not kept:
        raise AnalysisError("every factor is pooled: nothing left to analyse")

    effects, error_dof, error_ss = _fit_sums_of_squares(levels, y, kept)
    error_variance = error_ss / error_dof if error_dof > 0 else float("nan")
    rows: dict[str, dict[str, float]] = {}
    for factor in kept:
        dof, ss = effects[factor]
        ms = ss / dof
        f_value = ms / error_variance if error_dof > 0 else float("nan")
        p_value = float(stats.f.sf(f_value, dof, error_dof)) if error_dof > 0 else float("nan")
        rows[factor] = {
            "dof": dof,
            "SS": ss,
            "MS": ms,
            "F": f_value,
            "p": p_value,
            "percent": 100.0 * ss / total_ss,
            "pure_percent": 100.0 * (ss - dof * error_variance) / total_ss,
        }
    factor_dof = sum(effects[f][0] for f in kept)
    rows[_ERROR] = {
        "dof": error_dof,
        "SS": error_ss,
        "MS": error_variance,
        "F": float("nan"),
        "p": float("nan"),
        "percent": 100.0 * error_ss / total_ss,
        "pure_percent": 100.0 * (error_ss + error_variance * factor_dof) / total_ss,
    }
    rows[_TOTAL] = {
        "dof": len(y) - 1,
        "SS": total_ss,
        "MS": float("nan"),
        "F": float("nan"),
        "p": float("nan"),
        "percent": 100.0,
        "pure_percent": 100.0,
    }
    table = pd.DataFrame.from_dict(rows, orient="index")[_ANOVA_COLUMNS]
    table["dof"] = table["dof"].astype(int)
    return AnovaResult(
        table=table,
        pooled=tuple(f for f in factors if f in pooled),
        error_dof=error_dof,
        error_variance=error_variance,
        grand_mean=grand_mean,
    )


# --------------------------------------------------------------------------------------------
# Prediction
# --------------------------------------------------------------------------------------------


@dataclass(frozen=True)
class Prediction:
    """Predicted value at chosen levels with Taguchi confidence half-widths.

    Attributes
    ----------
    mean : float
        ``m + sum(m_level - m)`` over the selected factors.
    ci_mean : float
        Half-width of the confidence interval of the mean, ``sqrt(F(alpha; 1, fe) Ve / n_eff)``.
    ci_confirmation : float
        Half-width for the mean of ``r`` confirmation runs,
        ``sqrt(F(alpha; 1, fe) Ve (1/n_eff + 1/r))``.
    n_eff : float
        Effective number of replications ``N / (1 + sum of the selected factors' dof)``.
    levels : dict of str to int
        The 0-based levels of the selected factors the prediction is at.
    """

    mean: float
    ci_mean: float
    ci_confirmation: float
    n_eff: float
    levels: dict[str, int]


def predict(
    levels: pd.DataFrame,
    values: pd.Series,
    at: Mapping[str, int],
    anova_result: AnovaResult | None = None,
    factors: Sequence[str] | None = None,
    alpha: float = 0.05,
    confirmation_runs: int = 1,
) -> Prediction:
    """Predict the value at chosen factor levels (additive model) with confidence half-widths.

    Parameters
    ----------
    levels : pandas.DataFrame
        One row per run, one column per factor, 0-based level indices.
    values : pandas.Series
        One value per run (mean or SN ratio).
    at : mapping of str to int
        0-based level of every selected factor (other keys are ignored), e.g. from
        :func:`optimal_levels`.
    anova_result : AnovaResult, optional
        Gives ``Ve`` and ``fe``. By default ``anova(levels, values, pool=<factors not
        selected>)``, i.e. the unselected factors form the error.
    factors : sequence of str, optional
        Factors in the prediction; by default the unpooled factors of ``anova_result`` (all
        factors when ``anova_result`` is None).
    alpha : float
        Significance level of the intervals.
    confirmation_runs : int
        Number ``r`` of confirmation runs whose mean the confirmation interval covers.

    Returns
    -------
    Prediction

    Raises
    ------
    AnalysisError
        An unknown factor or level, a missing level in ``at``, or 0 error dof.
    """
    checked, y = _check_inputs(levels, values)
    checked = checked.set_axis([str(f) for f in checked.columns], axis=1)
    all_factors = list(checked.columns)
    if factors is None:
        selected = all_factors if anova_result is None else list(anova_result.table.index[:-2])
    else:
        selected = [str(f) for f in factors]
    unknown = [f for f in selected if f not in all_factors]
    if unknown:
        raise AnalysisError(f"factors {unknown} are not factors of levels ({all_factors})")
    missing = [f for f in selected if f not in at]
    if missing:
        raise AnalysisError(f"no level given in `at` for factors {missing}")
    if anova_result is None:
        anova_result = anova(checked, y, pool=[f for f in all_factors if f not in selected])
    if anova_result.error_dof <= 0:
        raise AnalysisError(
            "prediction intervals need error dof > 0: pool small effects, "
            "e.g. anova(..., pool=[...])"
        )
    if not 0.0 < alpha < 1.0:
        raise AnalysisError(f"alpha must be in (0, 1), got {alpha}")
    if confirmation_runs < 1:
        raise AnalysisError(f"confirmation_runs must be >= 1, got {confirmation_runs}")

    grand_mean = float(y.mean())
    mean = grand_mean
    factor_dof = 0
    for factor in selected:
        level = int(at[factor])
        at_level = checked[factor] == level
        if not at_level.any():
            raise AnalysisError(f"factor {factor!r} has no run at level index {level}")
        mean += float(y[at_level].mean()) - grand_mean
        factor_dof += checked[factor].nunique() - 1
    n_eff = len(y) / (1 + factor_dof)
    f_critical = float(stats.f.ppf(1.0 - alpha, 1, anova_result.error_dof))
    ve = anova_result.error_variance
    return Prediction(
        mean=mean,
        ci_mean=float(np.sqrt(f_critical * ve / n_eff)),
        ci_confirmation=float(np.sqrt(f_critical * ve * (1.0 / n_eff + 1.0 / confirmation_runs))),
        n_eff=n_eff,
        levels={f: int(at[f]) for f in selected},
    )


# --------------------------------------------------------------------------------------------
# Sensitivity across responses
# --------------------------------------------------------------------------------------------


def sensitivity_matrix(tables: Mapping[Any, pd.DataFrame]) -> pd.DataFrame:
    """Share of each factor in the total Delta of each response.

    Parameters
    ----------
    tables : mapping
        Response name (str), or a tuple such as ``(response, speed)``, to its
        :func:`response_table`; all keys plain names or all tuples of one length.

    Returns
    -------
    pandas.DataFrame
        Factors (rows, in order of first appearance) x responses (columns; a MultiIndex for
        tuple keys), each entry ``Delta / sum of the response's Deltas``: every column sums to 1.
        A factor missing from a response's table is NaN there.

    Raises
    ------
    AnalysisError
        No tables, mixed key kinds, or a response whose Deltas are all zero.
    """
    if not tables:
        raise AnalysisError("no response tables")
    keys = list(tables)
    if len({isinstance(k, tuple) and len(k) for k in keys}) > 1:
        raise AnalysisError("response keys must be all plain names or all tuples of one length")
    columns: dict[Any, pd.Series] = {}
    for key, table in tables.items():
        delta = pd.Series(table.loc["Delta"], dtype=float)
        total = float(delta.to_numpy().sum())
        if not total > 0.0:
            raise AnalysisError(f"response {key!r}: all Deltas are zero, no shares to compute")
        columns[key] = delta / total
    factors = list(dict.fromkeys(f for s in columns.values() for f in s.index))
    matrix = pd.DataFrame({key: s.reindex(factors) for key, s in columns.items()})
    if isinstance(keys[0], tuple):
        matrix.columns = pd.MultiIndex.from_tuples(keys)
    return matrix
