"""The non-pneumatic tire (X-Tweel UTV class): geometry, mesh, static press and steady rolling."""

from tiremodels.npt.geometry import NPT_MESH_DENSITIES as NPT_MESH_DENSITIES
from tiremodels.npt.geometry import NPTGeometry as NPTGeometry
from tiremodels.npt.geometry import NPTMesh as NPTMesh
from tiremodels.npt.geometry import NPTMeshDensity as NPTMeshDensity
from tiremodels.npt.geometry import build_npt_mesh as build_npt_mesh
from tiremodels.npt.model import NPTTire as NPTTire
from tiremodels.npt.model import default_npt_parameters as default_npt_parameters
from tiremodels.npt.rolling import RollingSettings as RollingSettings
