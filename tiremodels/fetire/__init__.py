"""The pneumatic FE tire built on :mod:`tiremodels.fe` (fidelity ``"fe"``).

``parameters`` derives the model's lengths and material constants from ``TireProperties``,
``mesh`` builds the wheel-plane tire and cavity meshes, ``system`` assembles and solves the
discrete equations (static, steady rolling, road runs) and ``model`` wraps them as the
:class:`FETire` of the common :class:`~tiremodels.model.TireModel` contract. Theory:
``docs/theory/fe.md``.
"""

from tiremodels.fetire.mesh import MESH_DENSITIES, MeshDensity, TireMesh, build_tire_mesh
from tiremodels.fetire.model import FETire, UnsupportedRigSettingError
from tiremodels.fetire.parameters import PARAMETER_UNITS, CrossSection, default_parameters
from tiremodels.fetire.system import FETireOptions, LoadedState, TireSystem

__all__ = [
    "MESH_DENSITIES",
    "PARAMETER_UNITS",
    "CrossSection",
    "FETire",
    "FETireOptions",
    "LoadedState",
    "MeshDensity",
    "TireMesh",
    "TireSystem",
    "UnsupportedRigSettingError",
    "build_tire_mesh",
    "default_parameters",
]
