"""Design of experiments over any TireModel: arrays, designs, Taguchi analysis, the runner."""

from tiremodels.doe.analysis import (
    AnalysisError,
    AnovaResult,
    Prediction,
    anova,
    optimal_levels,
    predict,
    response_table,
    sensitivity_matrix,
    sn_ratio,
    sn_ratios,
)
from tiremodels.doe.arrays import (
    available_arrays,
    canonical_array_name,
    column_levels,
    full_factorial,
    is_pairwise_balanced,
    orthogonal_array,
)
from tiremodels.doe.design import (
    Design,
    Factor,
    LevelValue,
    NoiseFactor,
    Run,
    make_design,
    safe_identifier,
)
from tiremodels.doe.runner import RunRecord, RunStore, Task, run_tasks

__all__ = [
    "AnalysisError",
    "AnovaResult",
    "Design",
    "Factor",
    "LevelValue",
    "NoiseFactor",
    "Prediction",
    "Run",
    "RunRecord",
    "RunStore",
    "Task",
    "anova",
    "available_arrays",
    "canonical_array_name",
    "column_levels",
    "full_factorial",
    "is_pairwise_balanced",
    "make_design",
    "optimal_levels",
    "orthogonal_array",
    "predict",
    "response_table",
    "run_tasks",
    "safe_identifier",
    "sensitivity_matrix",
    "sn_ratio",
    "sn_ratios",
]
