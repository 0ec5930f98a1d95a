"""MEM hyper-reduction of the FE tire: snapshots, basis, element sampling, reduced model."""

from tiremodels.mor.basis import ReducedBasis as ReducedBasis
from tiremodels.mor.basis import mass_orthonormal_basis as mass_orthonormal_basis
from tiremodels.mor.ecsw import SamplingError as SamplingError
from tiremodels.mor.ecsw import SamplingMethod as SamplingMethod
from tiremodels.mor.ecsw import SamplingResult as SamplingResult
from tiremodels.mor.ecsw import ecsw_lp as ecsw_lp
from tiremodels.mor.ecsw import ecsw_nnls as ecsw_nnls
from tiremodels.mor.ecsw import tangent_training_matrix as tangent_training_matrix
from tiremodels.mor.ecsw import training_matrix as training_matrix
from tiremodels.mor.model import ReducedFETire as ReducedFETire
from tiremodels.mor.model import ReductionMismatchError as ReductionMismatchError
from tiremodels.mor.reduced import ReducedSystem as ReducedSystem
from tiremodels.mor.reduced import Reduction as Reduction
from tiremodels.mor.reductor import ReductionSettings as ReductionSettings
from tiremodels.mor.reductor import reduce_fe_tire as reduce_fe_tire
from tiremodels.mor.reductor import train_reduction as train_reduction
from tiremodels.mor.snapshots import SnapshotPlan as SnapshotPlan
from tiremodels.mor.snapshots import Snapshots as Snapshots
from tiremodels.mor.snapshots import compute_snapshots as compute_snapshots
from tiremodels.mor.snapshots import configuration_positions as configuration_positions
