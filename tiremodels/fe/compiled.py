"""Compiled element residuals: the nonlinear kernels once more, as CasADi expressions.

A hyper-reduced model evaluates a few hundred sampled elements many thousand times; at that size
the NumPy kernels of :mod:`tiremodels.fe.elements` cost mostly their per-call overhead. This
module writes the *residuals* of the same kernels as CasADi ``SX`` expressions of one element,
maps them over a fixed selection of elements of several groups and evaluates the whole selection
in one call, either as C code compiled here (``cc -O2``, loaded with :func:`casadi.external`) or,
without a C compiler, in CasADi's virtual machine. Tangents stay with the NumPy kernels.

The forms are the ones of :mod:`tiremodels.fe.elements` (``docs/theory/fe_core.md``):

- ``solid``: the element energy ``Pi_e = sum_g W(Fbar_g) dV_g`` (variational F-bar or the plain
  displacement element), the residual its gradient by algorithmic differentiation, for the
  :class:`~tiremodels.fe.materials.NeoHookean`, :class:`~tiremodels.fe.materials.MooneyRivlin`
  and :class:`~tiremodels.fe.materials.SaintVenantKirchhoff` laws;
- ``truss``: ``N / L [-d, d]`` with ``N = EA (E + prestrain)``;
- ``pressure``: the follower load ``-p t / 2 R90 (x2 - x1)`` on both nodes;
- ``membrane``: the chord force ``N d / c [-t, t]`` with the arc half angle from a fixed number
  of the same safeguarded Newton steps as :func:`~tiremodels.fe.elements._arc_half_angle`.

Springs are linear and other materials have no symbolic form: :func:`compilable` says which
groups this module covers. States outside a kernel's domain (``det F <= 0``, a taut membrane)
raise :class:`~tiremodels.fe.errors.InadmissibleStateError` as the NumPy kernels do.
"""

from __future__ import annotations

import atexit
import hashlib
import logging
import os
import shutil
import subprocess
import tempfile
from collections.abc import Mapping
from dataclasses import dataclass
from pathlib import Path
from typing import Any, cast

import casadi as ca
import numpy as np
from numpy.typing import NDArray

from tiremodels.fe.assembly import Assembler, ElementGroup
from tiremodels.fe.elements import GAUSS_WEIGHTS, TAUT_CHORD_RATIO, quad4_reference
from tiremodels.fe.errors import InadmissibleStateError
from tiremodels.fe.materials import MooneyRivlin, NeoHookean, SaintVenantKirchhoff

__all__ = ["CompiledResiduals", "compilable"]

logger = logging.getLogger(__name__)

FloatArray = NDArray[np.float64]
IntArray = NDArray[np.int64]

#: Newton steps of the membrane's arc half angle (the NumPy kernel stops at 1e-14). From the
#: kernel's start, 4 steps reach round-off (|sin phi / phi - ratio| <= 2.2e-16) at every chord
#: ratio in (1e-9, 0.995), measured on 400 000 ratios; 6 leave a margin. Each step costs as
#: much as the rest of the element, so the count sets the membrane's cost.
MEMBRANE_NEWTON_STEPS = 6

#: Environment variable that turns the C compilation off (``0``): the virtual machine is used.
COMPILE_VARIABLE = "TIREMODELS_COMPILE"


def _material_key(group: ElementGroup) -> str | None:
    # exact types: a subclass may change the law, and would silently get the base energy
    return {
        NeoHookean: "neo_hookean",
        MooneyRivlin: "mooney_rivlin",
        SaintVenantKirchhoff: "saint_venant_kirchhoff",
    }.get(type(group.material))


def compilable(group: ElementGroup) -> bool:
    """Whether :class:`CompiledResiduals` has a symbolic form of this group's kernel."""
    if group.kind in ("truss", "pressure", "membrane"):
        return True
    return group.kind == "solid" and _material_key(group) is not None


# ---------------------------------------------------------------------------------------------
# symbolic element kernels: (u_e, parameters) -> (residual, checks)
# ---------------------------------------------------------------------------------------------


def _strain_energy(key: str, F: list[list[Any]], constants: Any) -> Any:
    """Energy density ``W(F)`` [J/m^3] of a plane-strain law (as :mod:`tiremodels.fe.materials`)."""
    J = F[0][0] * F[1][1] - F[0][1] * F[1][0]
    t = F[0][0] ** 2 + F[0][1] ** 2 + F[1][0] ** 2 + F[1][1] ** 2
    if key == "neo_hookean":
        mu, K = constants[0], constants[1]
        return 0.5 * mu * (J ** (-2.0 / 3.0) * (t + 1.0) - 3.0) + 0.5 * K * (J - 1.0) ** 2
    if key == "mooney_rivlin":
        c10, c01, K = constants[0], constants[1], constants[2]
        j23 = J ** (-2.0 / 3.0)
        return (
            c10 * (j23 * (t + 1.0) - 3.0)
            + c01 * (j23 * j23 * t + 1.0 / j23 - 3.0)
            + 0.5 * K * (J - 1.0) ** 2
        )
    lam, mu = constants[0], constants[1]
    return lam / 8.0 * (t - 2.0) ** 2 + mu / 4.0 * (t * t - 2.0 * J * J - 2.0 * t + 2.0)


_MATERIAL_CONSTANTS = {"neo_hookean": 2, "mooney_rivlin": 3, "saint_venant_kirchhoff": 2}


def _solid_function(key: str, formulation: str) -> ca.Function:
    """One quad: ``u (8)``, ``[B (32), B0 (8), dV (4), material]``; residual and ``min J``."""
    u = ca.SX.sym("u", 8)
    n_constants = _MATERIAL_CONSTANTS[key]
    p = ca.SX.sym("p", 44 + n_constants)
    B, B0, dV, constants = p[0:32], p[32:40], p[40:44], p[44:]

    def gradient(grad: Any) -> list[list[Any]]:
        return [
            [
                (1.0 if i == j else 0.0) + sum(u[2 * a + i] * grad[2 * a + j] for a in range(4))
                for j in range(2)
            ]
            for i in range(2)
        ]

    def det(F: list[list[Any]]) -> Any:
        return F[0][0] * F[1][1] - F[0][1] * F[1][0]

    energy: Any = 0.0
    checks = []
    F0 = gradient(B0)
    J0 = det(F0)
    if formulation == "fbar":
        checks.append(J0)
    for g in range(4):
        F = gradient(B[8 * g : 8 * g + 8])
        J = det(F)
        checks.append(J)
        if formulation == "fbar":
            alpha = ca.sqrt(J0 / J)
            F = [[alpha * F[i][j] for j in range(2)] for i in range(2)]
        energy = energy + _strain_energy(key, F, constants) * dV[g]
    smallest = checks[0]
    for value in checks[1:]:
        smallest = ca.fmin(smallest, value)
    return ca.Function(f"solid_{key}_{formulation}", [u, p], [ca.gradient(energy, u), smallest])


def _truss_function() -> ca.Function:
    """One truss: ``u (4)``, ``[ref (2), L^2, EA, prestrain]``; residual (no check)."""
    u = ca.SX.sym("u", 4)
    p = ca.SX.sym("p", 5)
    d = ca.vertcat(p[0] + u[2] - u[0], p[1] + u[3] - u[1])
    L2 = p[2]
    strain = (ca.dot(d, d) - L2) / (2.0 * L2) + p[4]
    force = p[3] * strain
    residual = force / ca.sqrt(L2) * ca.vertcat(-d, d)
    return ca.Function("truss", [u, p], [residual, ca.SX(1.0)])


def _pressure_function() -> ca.Function:
    """One loaded segment: ``u (4)``, ``[X (4), p t / 2]``; residual (no check)."""
    u = ca.SX.sym("u", 4)
    p = ca.SX.sym("p", 5)
    tx = p[2] + u[2] - p[0] - u[0]
    tz = p[3] + u[3] - p[1] - u[1]
    force = ca.vertcat(-tz, tx) * p[4]
    return ca.Function("pressure", [u, p], [-ca.vertcat(force, force), ca.SX(1.0)])


def _membrane_function() -> ca.Function:
    """One sidewall strip: ``u (4)``, ``[X (4), p, l, depth, a]``; residual and its margins."""
    u = ca.SX.sym("u", 4)
    p = ca.SX.sym("p", 8)
    vx = p[2] + u[2] - p[0] - u[0]
    vz = p[3] + u[3] - p[1] - u[1]
    pressure, length, width, a = p[4], p[5], p[6], p[7]
    d = ca.sqrt(vx * vx + vz * vz)
    c = ca.sqrt(d * d + a * a)
    ratio = c / length
    # the start and the safeguarded steps of tiremodels.fe.elements._arc_half_angle
    phi = ca.if_else(ratio > 0.5, ca.sqrt(6.0 * ca.fmax(1.0 - ratio, 0.0)), np.pi * (1.0 - ratio))
    phi = ca.fmin(ca.fmax(phi, 1e-6), np.pi - 1e-9)
    for _ in range(MEMBRANE_NEWTON_STEPS):
        s, co = ca.sin(phi), ca.cos(phi)
        step = (s / phi - ratio) / ((phi * co - s) / phi**2)
        phi = ca.fmin(ca.fmax(phi - step, 0.5 * phi), 0.5 * (phi + np.pi))
    rho = length / (2.0 * phi)
    force = pressure * width * rho * ca.cos(phi)
    scale = force / c  # along = N d / c * t = N / c * (x2 - x1)
    along = ca.vertcat(scale * vx, scale * vz)
    margins = ca.vertcat(TAUT_CHORD_RATIO - ratio, d)  # both > 0 in the kernel's domain
    return ca.Function("membrane", [u, p], [ca.vertcat(-along, along), margins])


# ---------------------------------------------------------------------------------------------
# per-element parameters of a group
# ---------------------------------------------------------------------------------------------


def _per_element(value: Any, selected: IntArray) -> FloatArray:
    array = np.asarray(value, dtype=np.float64)
    if array.ndim == 0:
        return np.full(selected.size, float(array))
    return np.asarray(array[selected], dtype=np.float64)


def _parameters(assembler: Assembler, name: str, selected: IntArray) -> FloatArray:
    """Parameter columns (n_params, n_selected) of one group's selected elements."""
    group = assembler.groups[name]
    coords = assembler._coords[name][selected]
    n = selected.size
    if group.kind == "solid":
        reference = quad4_reference(coords)
        dV = reference.det * GAUSS_WEIGHTS[None, :] * group.thickness
        material = group.material
        if isinstance(material, NeoHookean):
            constants = [material.shear_modulus, material.bulk_modulus]
        elif isinstance(material, MooneyRivlin):
            constants = [material.c10, material.c01, material.bulk_modulus]
        else:
            assert isinstance(material, SaintVenantKirchhoff)
            constants = [material.lame_lambda, material.shear_modulus]
        columns = [
            reference.gradients.reshape(n, 32),
            reference.centre.reshape(n, 8),
            dV,
            np.tile(constants, (n, 1)),
        ]
        return np.ascontiguousarray(np.concatenate(columns, axis=1).T)
    if group.kind == "truss":
        assert group.axial_stiffness is not None
        ref = coords[:, 1] - coords[:, 0]
        columns = [
            ref,
            np.einsum("ei,ei->e", ref, ref)[:, None],
            _per_element(group.axial_stiffness, selected)[:, None],
            _per_element(group.prestrain, selected)[:, None],
        ]
        return np.ascontiguousarray(np.concatenate(columns, axis=1).T)
    assert group.pressure is not None
    X = coords.reshape(n, 4)
    pressure = _per_element(group.pressure, selected)
    if group.kind == "pressure":
        scale = 0.5 * pressure * group.thickness
        return np.ascontiguousarray(np.concatenate([X, scale[:, None]], axis=1).T)
    assert group.arc_length is not None and group.depth is not None
    columns = [
        X,
        pressure[:, None],
        _per_element(group.arc_length, selected)[:, None],
        _per_element(group.depth, selected)[:, None],
        _per_element(group.offset, selected)[:, None],
    ]
    return np.ascontiguousarray(np.concatenate(columns, axis=1).T)


def _element_function(group: ElementGroup) -> ca.Function:
    if group.kind == "solid":
        key = _material_key(group)
        assert key is not None
        return _solid_function(key, group.formulation)
    return {"truss": _truss_function, "pressure": _pressure_function}.get(
        group.kind, _membrane_function
    )()


# ---------------------------------------------------------------------------------------------
# compilation
# ---------------------------------------------------------------------------------------------

_BUILD_DIRECTORY: Path | None = None
_COMPILED: dict[str, ca.Function] = {}
_FAILED: set[str] = set()  # structures whose compilation failed in this process: not retried
_LIBRARIES: dict[str, Path] = {}  # the shared library of every compiled structure


def _remove(directory: Path, owner: int) -> None:
    if os.getpid() == owner:  # not from a forked worker that inherited the exit handler
        shutil.rmtree(directory, ignore_errors=True)


def _build_directory() -> Path:
    global _BUILD_DIRECTORY
    if _BUILD_DIRECTORY is None or not _BUILD_DIRECTORY.is_dir():
        _BUILD_DIRECTORY = Path(tempfile.mkdtemp(prefix="tiremodels-kernels-"))
        atexit.register(_remove, _BUILD_DIRECTORY, os.getpid())
    return _BUILD_DIRECTORY


def _compiler() -> str | None:
    if os.environ.get(COMPILE_VARIABLE, "1") == "0":
        return None
    for candidate in (os.environ.get("CC"), "cc", "gcc", "clang"):
        if candidate and shutil.which(candidate):
            return candidate
    return None


def _compile(function: ca.Function) -> ca.Function | None:
    """``function`` as C compiled into a shared library (None when that is not possible).

    The library is named after ``function`` (a hash of the selection's structure) and the
    process, kept in a temporary folder removed at exit, and reused by later selections of the
    same structure in the process (a DOE's runs, whose parameters are inputs).
    """
    name = function.name()
    if name in _COMPILED:
        return _COMPILED[name]
    compiler = _compiler()
    if compiler is None or name in _FAILED:
        return None
    directory = _build_directory()
    stem = f"{name}_{os.getpid()}"  # forked workers share the folder: files of their own
    source = directory / f"{stem}.c"
    library = directory / f"{stem}.so"
    try:
        generator = ca.CodeGenerator(f"{stem}.c", {"with_header": False})
        generator.add(function)
        generator.generate(str(directory) + os.sep)
        partial = directory / f".{stem}.partial.so"
        subprocess.run(
            [compiler, "-O2", "-fPIC", "-shared", str(source), "-o", str(partial), "-lm"],
            check=True,
            capture_output=True,
            timeout=300,
        )
        os.replace(partial, library)
        compiled = ca.external(name, str(library))
    except (subprocess.SubprocessError, OSError, RuntimeError) as error:
        logger.info("compiled kernels unavailable (%s): CasADi's virtual machine is used", error)
        _FAILED.add(name)
        return None
    _COMPILED[name] = compiled
    _LIBRARIES[name] = library
    return compiled


@dataclass(frozen=True, eq=False)
class CEntry:
    """Where a compiled selection's C function is, and the sizes a caller must allocate.

    Attributes
    ----------
    library : Path
        The shared library.
    symbol : str
        The function's name in it.
    n_arg, n_res, n_iw, n_w : int
        Lengths of the ``arg`` and ``res`` pointer arrays and of the integer and real work
        arrays.
    parameters : ndarray
        The second input, the element parameters (kept alive with the entry).
    n_rows, n_checks : int
        Lengths of the first input and output, and of the second output.
    """

    library: Path
    symbol: str
    n_arg: int
    n_res: int
    n_iw: int
    n_w: int
    parameters: FloatArray
    n_rows: int
    n_checks: int


@dataclass(frozen=True)
class _Slice:
    name: str
    kind: str
    checks: slice  # this group's entries of the check vector


class CompiledResiduals:
    """Residuals of a fixed selection of elements of several groups, in one compiled call.

    Parameters
    ----------
    assembler : Assembler
        The element groups (their current parameters are read here; a changed group needs a new
        object, the compiled code is reused).
    selection : Mapping[str, ndarray]
        Element indices per group, in the order the residual rows are wanted; every group must
        be :func:`compilable`.
    compile : bool, optional
        Compile to C when a C compiler is found (default); False evaluates in CasADi's virtual
        machine. The environment variable ``TIREMODELS_COMPILE=0`` turns compiling off as well.

    Attributes
    ----------
    dofs : ndarray of int, shape (n_rows,)
        Global dof of every residual row: the selected elements' dofs, group after group.
    backend : str
        ``"C"`` or ``"CasADi virtual machine"``.
    """

    def __init__(
        self, assembler: Assembler, selection: Mapping[str, IntArray], *, compile: bool = True
    ) -> None:
        blocks: list[tuple[int, int, int, ca.Function]] = []
        slices: list[_Slice] = []
        parameters: list[FloatArray] = []
        dofs: list[IntArray] = []
        signature: list[str] = []
        row = check = 0
        for name, elements in selection.items():
            group = assembler.groups[name]
            if not compilable(group):
                raise ValueError(f"group {name!r} ({group.kind}) has no compiled kernel")
            selected = np.asarray(elements, dtype=np.int64)
            if selected.size == 0:
                continue
            element = _element_function(group)
            n_dof, n_check = element.size1_in(0), element.size1_out(1)
            params = _parameters(assembler, name, selected)
            parameters.append(params.T.ravel())  # element after element
            dofs.append(assembler._dofs[name][selected].ravel())
            blocks.append((n_dof, selected.size, params.shape[0], element))
            checks = slice(check, check + n_check * selected.size)
            slices.append(_Slice(name, group.kind, checks))
            signature.append(f"{element.name()}x{selected.size}")
            row += n_dof * selected.size
            check += n_check * selected.size
        self.dofs: IntArray = np.asarray(
            np.concatenate(dofs) if dofs else np.zeros(0), dtype=np.int64
        )
        self._parameters = np.ascontiguousarray(
            np.concatenate(parameters) if parameters else np.zeros(0)
        )
        self._slices = tuple(slices)
        key = "|".join(signature)
        name = f"tiremodels_{hashlib.sha1(key.encode()).hexdigest()[:16]}"
        u = ca.MX.sym("u", row)
        p = ca.MX.sym("p", self._parameters.size)
        residuals, checked = [], []
        offset_u = offset_p = 0
        for n_dof, count, n_param, element in blocks:
            block_u = ca.reshape(u[offset_u : offset_u + n_dof * count], n_dof, count)
            block_p = ca.reshape(p[offset_p : offset_p + n_param * count], n_param, count)
            residual, check_values = element.map(count, "serial")(block_u, block_p)
            residuals.append(ca.vec(residual))
            checked.append(ca.vec(check_values))
            offset_u += n_dof * count
            offset_p += n_param * count
        function = ca.Function(name, [u, p], [ca.vertcat(*residuals), ca.vertcat(*checked)])
        compiled = _compile(function) if compile else None
        self.backend = "C" if compiled is not None else "CasADi virtual machine"
        self._function = compiled if compiled is not None else function
        self._library = _LIBRARIES.get(name) if compiled is not None else None
        # zero-copy evaluation: CasADi reads and writes these arrays in place (a call with
        # NumPy arguments would convert the parameters, thousands of values, every time)
        self._u = np.zeros(row)
        self._residual = np.zeros(row)
        self._checks = np.zeros(check)
        buffer, self._evaluate = self._function.buffer()
        self._buffer: Any = cast(Any, buffer)  # its stub asks for a size the binding refuses
        for index, array in enumerate((self._u, self._parameters)):
            self._buffer.set_arg(index, memoryview(cast(Any, array)))
        for index, array in enumerate((self._residual, self._checks)):
            self._buffer.set_res(index, memoryview(cast(Any, array)))

    def c_entry(self) -> CEntry | None:
        """The compiled C function of the selection, for a caller outside Python.

        Its calling convention is CasADi's generated one, ``int f(const double** arg,
        double** res, long long* iw, double* w, int mem)``, with ``arg = (u_rows, parameters)``
        and ``res = (residuals, checks)`` (the layout of :meth:`__call__`). None on CasADi's
        virtual machine.
        """
        if self._library is None:
            return None
        function = self._function
        return CEntry(
            self._library,
            function.name(),
            int(function.sz_arg()),
            int(function.sz_res()),
            int(function.sz_iw()),
            int(function.sz_w()),
            self._parameters,
            self.n_rows,
            self._checks.size,
        )

    @property
    def n_rows(self) -> int:
        """Number of residual rows (element dofs over the selection)."""
        return int(self.dofs.size)

    def __call__(self, u_rows: FloatArray) -> FloatArray:
        """Element residuals [N] at the element displacements ``u_rows = u[dofs]`` [m].

        Raises
        ------
        InadmissibleStateError
            If an element is inverted or a membrane strip is pulled taut.
        """
        np.copyto(self._u, u_rows)
        self._evaluate()
        # every check is a margin, > 0 inside the domain; NaN (a non-finite state) passes, as
        # in the NumPy kernels: the residual is then non-finite and Newton backtracks on that
        if np.any(self._checks <= 0.0):
            for part in self._slices:
                self._check(part, self._checks[part.checks])
        return self._residual.copy()

    @staticmethod
    def _check(part: _Slice, values: FloatArray) -> None:
        if part.kind == "solid":
            if np.any(values <= 0.0):
                bad = int(np.argmin(np.where(np.isnan(values), np.inf, values)))
                raise InadmissibleStateError(
                    f"det F must be > 0 at every Gauss point and element centre (group "
                    f"{part.name!r}, sampled element {bad})"
                )
        elif part.kind == "membrane":
            ratio, d = TAUT_CHORD_RATIO - values[0::2], values[1::2]
            if np.any(ratio >= TAUT_CHORD_RATIO) or np.any(d <= 0.0):
                bad = int(np.argmax(np.where(np.isnan(ratio), -np.inf, ratio)))
                raise InadmissibleStateError(
                    f"inflated membrane element (group {part.name!r}, sampled element {bad}): "
                    f"the chord is {ratio[bad]:.4f} of its arc length (must stay below "
                    f"{TAUT_CHORD_RATIO}: an inextensible sidewall cannot be pulled straight)"
                )
