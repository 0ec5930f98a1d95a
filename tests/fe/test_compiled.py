"""The compiled element residuals against the NumPy kernels they restate."""

from __future__ import annotations

import numpy as np
import pytest

from tiremodels.fe import compiled as compiled_module
from tiremodels.fe.assembly import Assembler, ElementGroup
from tiremodels.fe.compiled import CompiledResiduals, compilable
from tiremodels.fe.errors import InadmissibleStateError
from tiremodels.fe.materials import MooneyRivlin, NeoHookean, SaintVenantKirchhoff
from tiremodels.fe.mesh import Mesh

RUBBER = NeoHookean(shear_modulus=1.2e6, bulk_modulus=1.2e9, density=1100.0)


def _strip(n: int = 6) -> Mesh:
    """A strip of ``n`` quads over two node rows, with line blocks along both edges."""
    x = np.linspace(0.0, 0.06, n + 1)
    nodes = np.concatenate([np.stack([x, np.zeros_like(x)], 1), np.stack([x, 0.01 + 0 * x], 1)])
    quads = np.array([[i, i + 1, n + 2 + i, n + 1 + i] for i in range(n)])
    bottom = np.array([[i, i + 1] for i in range(n)])
    top = np.array([[n + 2 + i, n + 1 + i] for i in range(n)])
    spans = np.array([[i, n + 1 + i] for i in range(n + 1)])
    blocks = {"body": quads, "bottom": bottom, "top": top, "spans": spans}
    kinds = {"body": "quad4", "bottom": "line2", "top": "line2", "spans": "line2"}
    return Mesh(nodes, blocks, kinds)


def _groups(material: object, formulation: str = "fbar") -> list[ElementGroup]:
    n_spans = 7
    return [
        ElementGroup("body", "body", "solid", material=material, thickness=0.2,  # type: ignore[arg-type]
                     formulation=formulation),  # type: ignore[arg-type]
        ElementGroup("cords", "bottom", "truss", axial_stiffness=np.linspace(1e5, 2e5, 6),
                     prestrain=1e-3),
        ElementGroup("load", "top", "pressure", pressure=np.linspace(2e5, 3e5, 6), thickness=0.2),
        ElementGroup("wall", "spans", "membrane", pressure=2e5,
                     arc_length=np.linspace(0.0105, 0.014, n_spans), depth=0.05, offset=0.002),
        ElementGroup("springs", "spans", "spring", axial_stiffness=1e4, transverse_stiffness=1e3),
    ]  # fmt: skip


def _state(mesh: Mesh, seed: int = 0) -> np.ndarray:
    rng = np.random.default_rng(seed)
    return 2e-4 * rng.standard_normal(mesh.n_dofs)


def _numpy_rows(
    assembler: Assembler, selection: dict[str, np.ndarray], u: np.ndarray
) -> np.ndarray:
    return np.concatenate(
        [
            assembler.element_arrays(name, u, elements, tangent=False).residual.ravel()
            for name, elements in selection.items()
        ]
    )


@pytest.mark.parametrize(
    ("material", "formulation"),
    [
        (RUBBER, "fbar"),
        (RUBBER, "full"),
        (MooneyRivlin(c10=0.4e6, c01=0.1e6, bulk_modulus=1e9, density=1100.0), "fbar"),
        (SaintVenantKirchhoff(young_modulus=7e10, poisson_ratio=0.33, density=2700.0), "full"),
    ],
)
@pytest.mark.parametrize("compile_to_c", [True, False])
def test_the_compiled_residuals_are_the_numpy_kernels(
    material: object, formulation: str, compile_to_c: bool
) -> None:
    mesh = _strip()
    assembler = Assembler(mesh, _groups(material, formulation))
    selection = {
        "body": np.array([4, 0, 2]),
        "cords": np.array([1, 5]),
        "load": np.arange(6),
        "wall": np.array([6, 3, 0]),
    }
    kernels = CompiledResiduals(assembler, selection, compile=compile_to_c)
    if not compile_to_c:
        assert kernels.backend == "CasADi virtual machine"
    u = _state(mesh)
    expected = _numpy_rows(assembler, selection, u)
    assert kernels.n_rows == expected.size
    np.testing.assert_array_equal(
        kernels.dofs, np.concatenate([assembler._dofs[n][e].ravel() for n, e in selection.items()])
    )
    result = kernels(u[kernels.dofs])
    np.testing.assert_allclose(result, expected, rtol=0, atol=1e-12 * np.abs(expected).max())
    # a second state through the same buffers
    u2 = _state(mesh, seed=1)
    np.testing.assert_allclose(
        kernels(u2[kernels.dofs]),
        _numpy_rows(assembler, selection, u2),
        rtol=0,
        atol=1e-12 * np.abs(expected).max(),
    )


def test_states_outside_the_domain_raise_like_the_numpy_kernels() -> None:
    mesh = _strip()
    assembler = Assembler(mesh, _groups(RUBBER))
    solid = CompiledResiduals(assembler, {"body": np.arange(6)})
    u = np.zeros(mesh.n_dofs)
    u[2 * 8 + 1] = -0.0173  # node 8 (top row) pushed through the bottom: the quads invert
    with pytest.raises(InadmissibleStateError, match="det F"):
        assembler.element_arrays("body", u, tangent=False)
    with pytest.raises(InadmissibleStateError, match="group 'body'"):
        solid(u[solid.dofs])
    # the plain displacement element raises the same error as the F-bar one, in both paths
    full = Assembler(mesh, _groups(RUBBER, "full"))
    plain = CompiledResiduals(full, {"body": np.arange(6)})
    with pytest.raises(InadmissibleStateError, match="det F"):
        full.element_arrays("body", u, tangent=False)
    with pytest.raises(InadmissibleStateError, match="group 'body'"):
        plain(u[plain.dofs])
    # a non-finite state is not called inadmissible: its residual is non-finite, as in NumPy
    nan_state = np.full(mesh.n_dofs, np.nan)
    assert np.isnan(solid(nan_state[solid.dofs])).all()
    wall = CompiledResiduals(assembler, {"wall": np.arange(7)})
    stretched = np.zeros(mesh.n_dofs)
    stretched[1::2][7:] = 0.01  # the top row lifted by 1 cm: every chord near 2 cm > arc length
    with pytest.raises(InadmissibleStateError, match="arc length"):
        wall(stretched[wall.dofs])


@pytest.mark.parametrize("ratio", [0.994, 0.9, 0.5, 0.2, 0.01])
def test_the_membrane_half_angle_converges_from_taut_to_slack(ratio: float) -> None:
    mesh = _strip()
    chord = float(np.hypot(0.01, 0.002))  # the spans are 1 cm long, 2 mm offset out of plane
    groups = _groups(RUBBER)
    groups[3] = ElementGroup(
        "wall", "spans", "membrane", pressure=2e5, arc_length=chord / ratio, depth=0.05,
        offset=0.002,
    )  # fmt: skip
    assembler = Assembler(mesh, groups)
    kernels = CompiledResiduals(assembler, {"wall": np.arange(7)})
    u = np.zeros(mesh.n_dofs)
    expected = _numpy_rows(assembler, {"wall": np.arange(7)}, u)
    np.testing.assert_allclose(kernels(u[kernels.dofs]), expected, rtol=1e-12)


def test_groups_without_a_symbolic_form_are_refused() -> None:
    class Custom:
        density = 1000.0

        def evaluate(self, F):  # type: ignore[no-untyped-def]
            return RUBBER.evaluate(F)

    groups = _groups(Custom())
    assembler = Assembler(_strip(), groups)
    assert not compilable(assembler.groups["body"])
    assert not compilable(assembler.groups["springs"])  # linear: projected exactly, not sampled
    assert compilable(assembler.groups["wall"])
    with pytest.raises(ValueError, match=r"'body' .*no compiled kernel"):
        CompiledResiduals(assembler, {"body": np.arange(3)})


def test_without_a_compiler_the_virtual_machine_is_used(monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.setenv(compiled_module.COMPILE_VARIABLE, "0")
    monkeypatch.setattr(compiled_module, "_COMPILED", {})
    assembler = Assembler(_strip(), _groups(RUBBER))
    kernels = CompiledResiduals(assembler, {"body": np.arange(2), "wall": np.arange(3)})
    assert kernels.backend == "CasADi virtual machine"
    u = _state(assembler.mesh)
    expected = _numpy_rows(assembler, {"body": np.arange(2), "wall": np.arange(3)}, u)
    np.testing.assert_allclose(kernels(u[kernels.dofs]), expected, atol=1e-12 * abs(expected).max())
