"""Specifications of the FE solvers: Newton, load stepping, eigenmodes, generalized-alpha."""

from __future__ import annotations

import math
from collections.abc import Callable

import numpy as np
import pytest
import scipy.sparse as sp
from numpy.typing import NDArray

from tiremodels.fe import solvers
from tiremodels.fe.errors import InadmissibleStateError
from tiremodels.fe.solvers import (
    ConvergenceError,
    GeneralizedAlpha,
    eigenmodes,
    gyroscopic_modes,
    integrate,
    load_stepping,
    newton,
)

Vector = NDArray[np.float64]


def convergence_orders(history: tuple[float, ...]) -> Vector:
    """Estimated orders log(r_k+1 / r_k) / log(r_k / r_k-1) along a residual history."""
    r = np.asarray(history)
    return np.log(r[2:] / r[1:-1]) / np.log(r[1:-1] / r[:-2])


# --------------------------------------------------------------------------------------------
# systems
# --------------------------------------------------------------------------------------------

SPRING_STIFFNESS = np.array([[2.0, -1.0], [-1.0, 1.0]]) * 1e3  # N/m, two springs in series
SPRING_CUBIC = 5e4  # N/m^3
SPRING_LOAD = np.array([0.0, 300.0])  # N


def cubic_springs(u: Vector) -> tuple[Vector, Vector]:
    """Two masses on hardening springs: r = K u + c u^3 - F."""
    residual = SPRING_STIFFNESS @ u + SPRING_CUBIC * u**3 - SPRING_LOAD
    return residual, SPRING_STIFFNESS + np.diag(3.0 * SPRING_CUBIC * u**2)


def hardening_bar(elements: int = 200) -> solvers.ResidualTangent:
    """A clamped 1-D bar, N = EA (eps + 50 eps^3), tip load and distributed load; sparse."""
    length, axial = 1.0, 1e5
    h = length / elements
    i = np.arange(elements)
    rows = np.concatenate([i, i + 1, i, i + 1])
    cols = np.concatenate([i, i + 1, i + 1, i])
    load = np.full(elements + 1, 1e4 * h)
    load[-1] += 2e4

    def system(u: Vector) -> tuple[Vector, sp.csr_matrix]:
        full = np.concatenate([[0.0], u])
        strain = np.diff(full) / h
        force = axial * (strain + 50.0 * strain**3)
        stiffness = axial * (1.0 + 150.0 * strain**2) / h
        internal = np.zeros(elements + 1)
        internal[:-1] -= force
        internal[1:] += force
        values = np.concatenate([stiffness, stiffness, -stiffness, -stiffness])
        tangent = sp.coo_matrix((values, (rows, cols)), shape=(elements + 1,) * 2).tocsr()
        return (internal - load)[1:], tangent[1:, 1:]

    return system


ELASTICA_LINKS = 20


def elastica(theta: Vector, load_factor: float, load: float = 30.0) -> tuple[Vector, sp.csc_matrix]:
    """Cantilever of rigid links and rotational springs under a dead tip load (EI = L = 1).

    theta are the absolute link rotations (rad, positive downwards); the load is P L^2 / EI.
    The tangent ``K_spring + diag(P l sin theta)`` is positive definite for theta in
    [0, pi/2]: no limit point on the loading path, the tip rotation tends to pi/2.
    """
    links = ELASTICA_LINKS
    link = 1.0 / links
    spring = 1.0 / link
    force = load_factor * load
    relative = np.diff(np.concatenate([[0.0], theta]))
    residual = spring * relative
    residual[:-1] -= spring * relative[1:]
    residual -= force * link * np.cos(theta)
    main = np.full(links, 2.0 * spring)
    main[-1] = spring
    off = np.full(links - 1, -spring)
    tangent = sp.diags([main + force * link * np.sin(theta), off, off], [0, 1, -1], format="csc")
    return residual, tangent


# --------------------------------------------------------------------------------------------
# newton
# --------------------------------------------------------------------------------------------


def test_newton_solves_cubic_springs_with_quadratic_convergence() -> None:
    result = newton(cubic_springs, np.zeros(2))
    residual, _ = cubic_springs(result.solution)
    assert result.converged
    assert np.max(np.abs(residual)) <= 1e-8 * 300.0
    assert result.iterations == len(result.history) - 1
    # last two estimated orders (measured 1.92, 1.99)
    assert np.all(convergence_orders(result.history)[-2:] > 1.8)


def test_newton_solves_sparse_nonlinear_bar_of_200_dofs_quadratically() -> None:
    system = hardening_bar(200)
    result = newton(system, np.zeros(200))
    residual, _ = system(result.solution)
    assert np.max(np.abs(residual)) <= 1e-8 * result.history[0]
    assert result.iterations <= 8
    assert np.all(convergence_orders(result.history)[-2:] > 1.8)  # measured 1.97, 2.00
    # the tip force is the total load: the bar is in equilibrium as a whole
    assert np.all(np.diff(result.solution) > 0)


def test_every_lu_ordering_gives_the_same_solution_and_a_bad_one_is_refused() -> None:
    system = hardening_bar(60)
    reference = newton(system, np.zeros(60)).solution
    for ordering in ("COLAMD", "MMD_ATA", "NATURAL"):
        solution = newton(system, np.zeros(60), ordering=ordering).solution
        np.testing.assert_allclose(solution, reference, rtol=1e-9, atol=1e-12)
    with pytest.raises(ValueError, match=r"ordering = 'AMD' must be one of"):
        newton(system, np.zeros(60), ordering="AMD")  # type: ignore[arg-type]


def _with_initial_tangent(
    system: solvers.ResidualTangent, start: Vector
) -> solvers.ResidualTangent:
    """The system with its tangent at ``start`` kept throughout (modified Newton)."""
    _, initial = system(start)

    def kept(u: Vector) -> tuple[Vector, solvers.Matrix]:
        return system(u)[0], initial

    return kept


def test_anderson_acceleration_speeds_up_a_kept_tangent_to_the_same_solution() -> None:
    # modified Newton: the tangent of the unloaded state throughout
    bar = hardening_bar(100)
    cases = [(cubic_springs, np.zeros(2), 2), (bar, np.zeros(100), 4)]
    iterations = []
    for system, start, depth in cases:
        kept = _with_initial_tangent(system, start)
        reference = newton(system, start).solution
        plain = newton(kept, start, max_iterations=200)
        accelerated = newton(kept, start, max_iterations=200, anderson=depth)
        for result in (plain, accelerated):
            np.testing.assert_allclose(result.solution, reference, rtol=1e-6)
        iterations.append((plain.iterations, accelerated.iterations))
    # measured: springs 31 -> 9 (depth 2 >= the 2 dofs: a secant method), bar 21 -> 17
    assert iterations[0][1] < iterations[0][0] / 2
    assert iterations[1][1] < iterations[1][0]
    with pytest.raises(ValueError, match=r"anderson = -1 must be an integer >= 0"):
        newton(cubic_springs, np.zeros(2), anderson=-1)


def test_newton_keeps_fixed_dofs_at_their_start_values() -> None:
    start = np.array([0.0, 0.004])
    result = newton(cubic_springs, start, fixed=[1])
    assert result.solution[1] == 0.004
    residual, _ = cubic_springs(result.solution)
    assert abs(residual[0]) <= 1e-8 * 300.0  # the free equation balances
    assert abs(residual[1]) > 1.0  # the fixed one carries the reaction


def test_newton_raises_with_history_when_the_load_exceeds_the_limit_load() -> None:
    # a spring whose force saturates at 1 N under a 2 N load has no equilibrium
    def saturating(u: Vector) -> tuple[Vector, Vector]:
        with np.errstate(over="ignore"):
            return np.tanh(u) - 2.0, np.diag(1.0 / np.cosh(u) ** 2)

    with pytest.raises(ConvergenceError) as caught:
        newton(saturating, np.zeros(1), step=0.75)
    error = caught.value
    assert error.step == 0.75
    assert error.iteration >= 1
    assert len(error.history) >= 1
    assert error.history[0] == pytest.approx(2.0)
    assert "0.75" in str(error)
    assert "2.000e+00" in str(error)


def test_newton_raises_on_a_nan_residual() -> None:
    def broken(u: Vector) -> tuple[Vector, Vector]:
        return np.full(2, np.nan), np.eye(2)

    with pytest.raises(ConvergenceError, match="non-finite"):
        newton(broken, np.zeros(2))


def test_newton_without_line_search_raises_when_a_step_gives_nan() -> None:
    # log-type response: undefined (NaN) for u <= -1; the full first step lands there
    def logarithmic(u: Vector) -> tuple[Vector, Vector]:
        with np.errstate(invalid="ignore", divide="ignore"):
            return np.log1p(u) + 3.0 * u + 5.0, np.diag(1.0 / (1.0 + u) + 3.0)

    with pytest.raises(ConvergenceError, match="non-finite"):
        newton(logarithmic, np.zeros(1), line_search=False)
    assert newton(logarithmic, np.zeros(1)).converged  # backtracking recovers


# --------------------------------------------------------------------------------------------
# load stepping
# --------------------------------------------------------------------------------------------


def test_newton_alone_fails_on_the_strongly_bent_elastica() -> None:
    with pytest.raises(ConvergenceError):
        newton(lambda theta: elastica(theta, 1.0), np.zeros(ELASTICA_LINKS))


def test_load_stepping_reaches_the_strongly_bent_elastica() -> None:
    theta = load_stepping(elastica, np.zeros(ELASTICA_LINKS), steps=10)
    residual, _ = elastica(theta, 1.0)
    assert np.max(np.abs(residual)) < 1e-7
    assert 1.5 < theta[-1] < math.pi / 2  # tip rotation close to the pi/2 limit
    assert np.all(np.diff(theta) >= 0)  # the loading-path branch: no wound-up links
    reference = load_stepping(elastica, np.zeros(ELASTICA_LINKS), steps=100)
    assert np.max(np.abs(theta - reference)) < 1e-8


def test_load_stepping_cuts_back_a_single_increment_that_fails(
    caplog: pytest.LogCaptureFixture,
) -> None:
    # steps=1 first tries the full load in one Newton solve (which fails, see above)
    with caplog.at_level("INFO", logger="tiremodels.fe.solvers"):
        theta = load_stepping(elastica, np.zeros(ELASTICA_LINKS), steps=1)
    assert "increment -> 0.5" in caplog.text
    residual, _ = elastica(theta, 1.0)
    assert np.max(np.abs(residual)) < 1e-7


def test_load_stepping_raises_below_min_step() -> None:
    with pytest.raises(ConvergenceError, match="below min_step") as caught:
        load_stepping(elastica, np.zeros(ELASTICA_LINKS), steps=1, min_step=0.6)
    assert caught.value.step == 0.0


# --------------------------------------------------------------------------------------------
# eigenmodes
# --------------------------------------------------------------------------------------------


def axial_bar(
    elements: int, length: float = 2.0, modulus: float = 2.1e11, density: float = 7850.0
) -> tuple[sp.csr_matrix, sp.csr_matrix, float]:
    """Stiffness (N/m) and consistent mass (kg) of a linear-element bar, area 1e-4 m^2."""
    area = 1e-4
    h = length / elements
    k_e = modulus * area / h * np.array([[1.0, -1.0], [-1.0, 1.0]])
    m_e = density * area * h / 6.0 * np.array([[2.0, 1.0], [1.0, 2.0]])
    rows = (np.arange(elements)[:, None] + np.array([0, 0, 1, 1])).ravel()
    cols = (np.arange(elements)[:, None] + np.array([0, 1, 0, 1])).ravel()
    shape = (elements + 1, elements + 1)
    stiffness = sp.coo_matrix((np.tile(k_e.ravel(), elements), (rows, cols)), shape).tocsr()
    mass = sp.coo_matrix((np.tile(m_e.ravel(), elements), (rows, cols)), shape).tocsr()
    return stiffness, mass, math.sqrt(modulus / density)


def test_eigenmodes_of_fixed_fixed_bar_converge_to_n_pi_c_over_l() -> None:
    stiffness, mass, wave_speed = axial_bar(200)
    frequencies, modes = eigenmodes(stiffness, mass, 3, fixed=[0, 200])
    exact = np.arange(1, 4) * wave_speed / (2.0 * 2.0)  # n pi c / L rad/s -> n c / 2L Hz
    error = frequencies / exact - 1.0
    assert np.all(np.abs(error) < 0.01)  # measured 1.0e-5, 4.1e-5, 9.3e-5
    assert np.all(error > 0)  # consistent mass: upper bounds
    coarse, _ = eigenmodes(*axial_bar(100)[:2], 3, fixed=[0, 100])
    assert (coarse / exact - 1.0) / error == pytest.approx(4.0, rel=0.01)  # second order
    assert np.allclose(modes[[0, -1]], 0.0)


def test_eigenmodes_are_mass_normalised() -> None:
    stiffness, mass, _ = axial_bar(200)
    _, modes = eigenmodes(stiffness, mass, 3, fixed=[0, 200])
    assert np.allclose(modes.T @ (mass @ modes), np.eye(3), atol=1e-10)


def test_eigenmodes_dense_and_sparse_paths_agree(monkeypatch: pytest.MonkeyPatch) -> None:
    stiffness, mass, _ = axial_bar(60)
    dense_f, dense_modes = eigenmodes(stiffness, mass, 5, fixed=[0, 60])
    monkeypatch.setattr(solvers, "DENSE_EIGEN_LIMIT", 10)
    sparse_f, sparse_modes = eigenmodes(stiffness, mass, 5, fixed=[0, 60])
    assert np.allclose(sparse_f, dense_f, rtol=1e-10)
    assert np.allclose(sparse_modes, dense_modes, atol=1e-8 * np.abs(dense_modes).max())


def test_eigenmodes_with_a_shift_return_the_modes_nearest_it() -> None:
    stiffness, mass, wave_speed = axial_bar(200)
    mode = wave_speed / 4.0  # n c / 2 L, Hz per mode number (L = 2 m)
    shift = (2.0 * math.pi * 9.6 * mode) ** 2  # between modes 9 and 10, nearer 10
    frequencies, _ = eigenmodes(stiffness, mass, 2, fixed=[0, 200], shift=shift)
    assert np.allclose(frequencies / mode, [9.0, 10.0], rtol=3e-3)  # discretisation 1.0e-3


# --------------------------------------------------------------------------------------------
# gyroscopic modes
# --------------------------------------------------------------------------------------------

MASS, STIFFNESS, SPIN = 2.0, 800.0, 3.0  # kg, N/m, rad/s; omega_0 = 20 rad/s
SKEW = np.array([[0.0, -1.0], [1.0, 0.0]])


def test_gyroscopic_modes_split_into_omega0_plus_minus_spin() -> None:
    # rotating frame of an isotropic oscillator: the centrifugal softening -m Omega^2 is part
    # of K (as the ALE convective stiffness is); the whirl pair is then omega_0 -/+ Omega
    omega0 = math.sqrt(STIFFNESS / MASS)
    stiffness = (STIFFNESS - MASS * SPIN**2) * np.eye(2)
    gyroscopic = 2.0 * MASS * SPIN * SKEW
    frequencies, modes = gyroscopic_modes(stiffness, gyroscopic, MASS * np.eye(2), 2)
    expected = np.array([omega0 - SPIN, omega0 + SPIN]) / (2.0 * math.pi)
    assert np.allclose(frequencies, expected, rtol=1e-8, atol=0)
    assert np.allclose(np.einsum("ij,ij->j", modes.conj(), MASS * modes).real, 1.0)
    # circular whirl: the two components are a quarter period apart
    assert np.allclose(np.abs(modes[0]), np.abs(modes[1]))


def test_gyroscopic_modes_without_softening_follow_the_quadratic_roots() -> None:
    # K = k I: lambda = i (+/- Omega +/- sqrt(omega_0^2 + Omega^2))
    omega0 = math.sqrt(STIFFNESS / MASS)
    frequencies, _ = gyroscopic_modes(
        STIFFNESS * np.eye(2), 2.0 * MASS * SPIN * SKEW, MASS * np.eye(2), 2
    )
    root = math.hypot(omega0, SPIN)
    expected = np.array([root - SPIN, root + SPIN]) / (2.0 * math.pi)
    assert np.allclose(frequencies, expected, rtol=1e-8, atol=0)


def test_gyroscopic_modes_sparse_shift_invert_finds_the_pairs_near_the_shift() -> None:
    blocks = 300
    omega0 = np.linspace(10.0, 100.0, blocks)
    mass = sp.identity(2 * blocks, format="csr") * MASS
    stiffness = sp.diags(np.repeat(MASS * (omega0**2 - SPIN**2), 2), format="csr")
    gyroscopic = sp.kron(sp.identity(blocks), 2.0 * MASS * SPIN * SKEW, format="csr")
    shift = 50.0  # rad/s
    frequencies, modes = gyroscopic_modes(stiffness, gyroscopic, mass, 6, shift=shift)
    every = np.concatenate([omega0 - SPIN, omega0 + SPIN])
    expected = np.sort(every[np.argsort(np.abs(every - shift))[:6]]) / (2.0 * math.pi)
    assert np.allclose(frequencies, expected, rtol=1e-8, atol=0)
    assert modes.shape == (2 * blocks, 6)


# --------------------------------------------------------------------------------------------
# generalized-alpha
# --------------------------------------------------------------------------------------------

OMEGA = 2.0 * math.pi  # rad/s, 1 Hz linear oscillator (m = 1 kg)
CUBIC = 50.0  # N/m^3


def linear_spring(u: Vector) -> tuple[Vector, Vector]:
    return OMEGA**2 * u, np.array([[OMEGA**2]])


def cubic_spring(u: Vector) -> tuple[Vector, Vector]:
    return OMEGA**2 * u + CUBIC * u**3, np.array([[OMEGA**2 + 3.0 * CUBIC * u[0] ** 2]])


def no_load(size: int) -> Callable[[float], Vector]:
    return lambda time: np.zeros(size)


def oscillate(
    internal: solvers.ResidualTangent, steps: int, duration: float, rho: float = 1.0
) -> solvers.TimeHistory:
    times = np.linspace(0.0, duration, steps + 1)
    return integrate(
        np.eye(1), None, internal, no_load(1), [1.0], [0.0], times, scheme=GeneralizedAlpha(rho)
    )


def test_generalized_alpha_parameters_follow_chung_hulbert() -> None:
    assert GeneralizedAlpha(1.0).parameters() == pytest.approx((0.5, 0.5, 0.25, 0.5))
    alpha_m, alpha_f, beta, gamma = GeneralizedAlpha(0.5).parameters()
    assert (alpha_m, alpha_f) == pytest.approx((0.0, 1.0 / 3.0))
    assert gamma == pytest.approx(0.5 - alpha_m + alpha_f)
    assert beta == pytest.approx(0.25 * (1.0 - alpha_m + alpha_f) ** 2)
    with pytest.raises(ValueError, match=r"spectral_radius = 1\.5"):
        GeneralizedAlpha(1.5)


def test_generalized_alpha_conserves_energy_of_undamped_linear_oscillator() -> None:
    history = oscillate(linear_spring, 1000, 20.0)
    u, v = history.displacement[:, 0], history.velocity[:, 0]
    energy = 0.5 * v**2 + 0.5 * OMEGA**2 * u**2
    assert np.max(np.abs(energy / energy[0] - 1.0)) < 1e-6  # measured 3e-15


def test_generalized_alpha_energy_of_cubic_oscillator_is_bounded_without_drift() -> None:
    # measured: max |E/E0 - 1| = 2.79e-3 over 1000 steps (50 steps per linear period,
    # c u0^2 / k = 1.27) and the same 2.79e-3 over 5000; / 4 per halved step (O(h^2))
    def energy_error(steps: int, duration: float) -> Vector:
        history = oscillate(cubic_spring, steps, duration)
        u, v = history.displacement[:, 0], history.velocity[:, 0]
        energy = 0.5 * v**2 + 0.5 * OMEGA**2 * u**2 + 0.25 * CUBIC * u**4
        return np.abs(energy / energy[0] - 1.0)

    short = energy_error(1000, 20.0)
    assert short.max() < 3e-3
    long = energy_error(5000, 100.0)
    assert long[4000:].max() < 1.01 * short.max()  # no secular drift
    assert short.max() / energy_error(2000, 20.0).max() == pytest.approx(4.0, rel=0.05)


@pytest.mark.parametrize("rho", [1.0, 0.5, 0.0])
def test_generalized_alpha_is_second_order_accurate(rho: float) -> None:
    errors = []
    for steps in (40, 80, 160):
        history = oscillate(linear_spring, steps, 1.0, rho)
        exact_u, exact_v = math.cos(OMEGA), -OMEGA * math.sin(OMEGA)
        u, v = history.displacement[-1, 0], history.velocity[-1, 0]
        errors.append(abs(u - exact_u) + abs(v - exact_v) / OMEGA)
    ratios = np.array(errors[:-1]) / np.array(errors[1:])
    assert np.allclose(ratios, 4.0, rtol=0.05)  # measured 4.01-4.09


def test_generalized_alpha_nonlinear_error_is_second_order() -> None:
    reference = oscillate(cubic_spring, 4000, 1.0).displacement[-1, 0]
    errors = [
        abs(oscillate(cubic_spring, n, 1.0).displacement[-1, 0] - reference) for n in (50, 100)
    ]
    assert errors[0] / errors[1] == pytest.approx(4.0, rel=0.1)


def modal_amplitudes(history: solvers.TimeHistory, shapes: Vector, omegas: Vector) -> Vector:
    q = history.displacement @ shapes
    rate = history.velocity @ shapes
    return np.sqrt(q**2 + (rate / omegas) ** 2)


@pytest.mark.parametrize(("rho", "stiff_kept"), [(0.5, False), (1.0, True)])
def test_generalized_alpha_damps_the_stiff_mode_and_keeps_the_soft_one(
    rho: float, stiff_kept: bool
) -> None:
    omegas = 2.0 * math.pi * np.array([1.0, 1000.0])  # rad/s; h omega_stiff = 63
    angle = 0.3
    shapes = np.array([[math.cos(angle), -math.sin(angle)], [math.sin(angle), math.cos(angle)]])
    stiffness = shapes @ np.diag(omegas**2) @ shapes.T  # coupled in physical coordinates
    u0 = shapes @ np.array([1.0, 1e-3])
    history = integrate(
        np.eye(2), None, lambda u: (stiffness @ u, stiffness), no_load(2), u0, np.zeros(2),
        np.linspace(0.0, 2.0, 201), scheme=GeneralizedAlpha(rho),
    )  # fmt: skip
    amplitude = modal_amplitudes(history, shapes, omegas)
    relative = amplitude[-1] / amplitude[0]
    assert abs(relative[0] - 1.0) < 0.01  # measured 5.7e-5 (rho 0.5), 0 (rho 1)
    if stiff_kept:
        assert relative[1] == pytest.approx(1.0, abs=1e-9)
    else:
        assert relative[1] < 1e-6  # measured 4.6e-15


def test_generalized_alpha_gyroscopic_term_does_no_work() -> None:
    stiffness = (STIFFNESS - MASS * SPIN**2) * np.eye(2)
    history = integrate(
        MASS * np.eye(2), None, lambda u: (stiffness @ u, stiffness), no_load(2),
        [0.01, 0.0], [0.0, 0.2], np.linspace(0.0, 5.0, 1001),
        gyroscopic=2.0 * MASS * SPIN * SKEW,
    )  # fmt: skip
    u, v = history.displacement, history.velocity
    energy = 0.5 * MASS * (v**2).sum(axis=1) + 0.5 * np.einsum("ti,ij,tj->t", u, stiffness, u)
    assert np.max(np.abs(energy / energy[0] - 1.0)) < 1e-10


def test_integrate_sparse_bar_keeps_fixed_ends_and_follows_its_first_mode() -> None:
    stiffness, mass, _ = axial_bar(40)
    frequencies, modes = eigenmodes(stiffness, mass, 1, fixed=[0, 40])
    period = 1.0 / frequencies[0]
    times = np.linspace(0.0, period, 401)
    history = integrate(
        mass, sp.csr_matrix((41, 41)), lambda u: (stiffness @ u, stiffness), no_load(41),
        1e-4 * modes[:, 0], np.zeros(41), times, fixed=[0, 40],
    )  # fmt: skip
    assert np.all(history.displacement[:, [0, 40]] == 0.0)
    # after one period of the discrete first mode the bar is back (O(h^2) period error)
    assert np.allclose(
        history.displacement[-1], 1e-4 * modes[:, 0], atol=1e-4 * 2e-3 * np.abs(modes).max()
    )
    assert np.all(history.iterations[1:] == 1)  # linear: one Newton iteration per step


def _step_starts(
    reject_first_start: bool = False,
) -> tuple[list[list[float]], solvers.TimeHistory]:
    """Per step, the start displacements Newton evaluates first, for the cubic oscillator.

    With ``reject_first_start`` the first start of every step but the first is inadmissible.
    """
    times = np.linspace(0.0, 0.5, 51)
    starts: list[list[float]] = []
    waiting = [False]  # the next evaluation is a start

    def internal(u: Vector) -> tuple[Vector, Vector]:
        if waiting[0]:
            waiting[0] = False
            starts[-1].append(float(u[0]))
            if reject_first_start and len(starts) > 1 and len(starts[-1]) == 1:
                waiting[0] = True  # the next evaluation is the fallback start
                raise InadmissibleStateError("a test's rejected start")
        return cubic_spring(u)

    def before_next_step(index: int, time: float, u: Vector, v: Vector, a: Vector) -> None:
        starts.append([])
        waiting[0] = True

    history = integrate(
        np.eye(1), None, internal, no_load(1), [1.0], [0.0], times, callback=before_next_step
    )
    starts.pop()  # the callback of the last step opened one more
    return starts, history


def test_each_step_starts_from_the_last_steps_mean_velocity() -> None:
    starts, history = _step_starts()
    _, alpha_f, _, _ = GeneralizedAlpha().parameters()
    u, v = history.displacement[:, 0], history.velocity[:, 0]
    h = float(np.diff(history.times)[0])
    assert all(len(step) == 1 for step in starts)
    # Newton's first evaluation is at the alpha-weighted displacement of its start
    expected = [(1.0 - alpha_f) * (u[0] + h * v[0]) + alpha_f * u[0]]  # first step: u_0 + h v_0
    for n in range(1, u.size - 1):
        start = u[n] + (u[n] - u[n - 1])  # u_n + h s_n with s_n = (u_n - u_{n-1}) / h
        expected.append((1.0 - alpha_f) * start + alpha_f * u[n])
    assert np.allclose([step[0] for step in starts], expected, rtol=0.0, atol=1e-12)
    # the trapezoidal rule makes s_n the mean of the last two velocities
    assert np.allclose((u[2:] - u[1:-1]) / h, 0.5 * (v[2:] + v[1:-1]), atol=1e-12)


def test_an_inadmissible_mean_velocity_start_falls_back_to_constant_velocity() -> None:
    _, reference = _step_starts()
    starts, history = _step_starts(reject_first_start=True)
    _, alpha_f, _, _ = GeneralizedAlpha().parameters()
    u, v = history.displacement[:, 0], history.velocity[:, 0]
    h = float(np.diff(history.times)[0])
    assert len(starts[0]) == 1 and all(len(step) == 2 for step in starts[1:])
    # the second start of each step is u_n + h v_n
    expected = [(1.0 - alpha_f) * (u[n] + h * v[n]) + alpha_f * u[n] for n in range(1, u.size - 1)]
    assert np.allclose([step[1] for step in starts[1:]], expected, rtol=0.0, atol=1e-12)
    # the converged steps do not depend on the start
    assert np.allclose(history.displacement, reference.displacement, rtol=0.0, atol=1e-7)


def _alpha_calls(
    reject: Callable[[float, int], bool], max_cutbacks: int = 0
) -> tuple[list[tuple[float, float]], solvers.TimeHistory]:
    """Every ``(time, u)`` the integrator evaluates the cubic oscillator at, in order.

    ``reject(time, calls_at_that_time)`` makes the state force NaN there (a failed start).
    """
    times = np.linspace(0.0, 0.5, 51)
    calls: list[tuple[float, float]] = []

    def no_force(u: Vector, v: Vector, time: float) -> tuple[Vector, Vector, None]:
        seen = sum(1 for t, _ in calls if abs(t - time) < 1e-12)
        calls.append((time, float(u[0])))
        force = np.full(1, math.nan) if reject(time, seen) else np.zeros(1)
        return force, np.zeros((1, 1)), None

    history = integrate(
        np.eye(1), None, cubic_spring, no_load(1), [1.0], [0.0], times, state_force=no_force,
        max_cutbacks=max_cutbacks,
    )  # fmt: skip
    return calls, history


def _at(calls: list[tuple[float, float]], time: float) -> list[float]:
    return [u for t, u in calls if abs(t - time) < 1e-12]


def test_a_step_that_fails_from_the_mean_velocity_is_solved_from_constant_velocity() -> None:
    _, alpha_f, _, _ = GeneralizedAlpha().parameters()
    h = 0.01
    weighted = 0.02 + (1.0 - alpha_f) * h  # the third step's alpha-weighted time
    calls, history = _alpha_calls(lambda time, seen: abs(time - weighted) < 1e-12 and seen == 0)
    u, v = history.displacement[:, 0], history.velocity[:, 0]
    first, second = _at(calls, weighted)[:2]
    assert first == pytest.approx((1.0 - alpha_f) * (2 * u[2] - u[1]) + alpha_f * u[2], abs=1e-12)
    # no cutback was allowed: the step was solved at full length from u_2 + h v_2
    assert second == pytest.approx((1.0 - alpha_f) * (u[2] + h * v[2]) + alpha_f * u[2], abs=1e-12)
    _, reference = _alpha_calls(lambda time, seen: False)
    assert np.allclose(history.displacement, reference.displacement, rtol=0.0, atol=1e-7)


def test_a_halved_steps_halves_start_from_their_own_mean_velocities() -> None:
    _, alpha_f, _, _ = GeneralizedAlpha().parameters()
    h = 0.01
    weighted = 0.02 + (1.0 - alpha_f) * h  # the third step fails from every start: halved
    calls, history = _alpha_calls(lambda time, _: abs(time - weighted) < 1e-12, max_cutbacks=1)
    u = history.displacement[:, 0]
    first_half = _at(calls, 0.02 + (1.0 - alpha_f) * 0.5 * h)
    second_half = _at(calls, 0.025 + (1.0 - alpha_f) * 0.5 * h)
    # the first half from u_2 + (h / 2) s_2 with the last step's s_2 = (u_2 - u_1) / h
    assert first_half[0] == pytest.approx(
        (1.0 - alpha_f) * (u[2] + 0.5 * (u[2] - u[1])) + alpha_f * u[2], abs=1e-12
    )
    # the second from u_m + (h / 2) s_m with the first half's s_m = (u_m - u_2) / (h / 2)
    middle = (first_half[-1] - alpha_f * u[2]) / (1.0 - alpha_f)  # its converged evaluation
    assert second_half[0] == pytest.approx(
        (1.0 - alpha_f) * (2.0 * middle - u[2]) + alpha_f * middle, abs=1e-12
    )


def test_held_dofs_moving_at_constant_speed_keep_zero_acceleration_exactly() -> None:
    times = np.linspace(0.0, 0.2, 41)
    history = integrate(
        np.eye(2), None, cubic_springs, lambda time: SPRING_LOAD, [0.0, 0.01], [0.3, 0.0],
        times, fixed=[0],
    )  # fmt: skip
    np.testing.assert_array_equal(history.acceleration[:, 0], 0.0)
    np.testing.assert_allclose(history.displacement[:, 0], 0.3 * times, rtol=0.0, atol=1e-15)
    assert np.ptp(history.displacement[:, 1]) > 1e-3  # the free mass moves


def test_a_state_force_acts_like_the_same_internal_force() -> None:
    # the cubic spring once as internal force, once as a (u, v, t) state force with a damper
    times = np.linspace(0.0, 2.0, 201)
    zero = no_load(1)

    def nothing(u: Vector) -> tuple[Vector, Vector]:
        return np.zeros(1), np.zeros((1, 1))

    def spring_and_damper(u: Vector, v: Vector, t: float) -> tuple[Vector, Vector, Vector]:
        force, tangent = cubic_spring(u)
        return force + 0.3 * v, tangent, np.array([[0.3]])

    reference = integrate(
        np.eye(1), 0.3 * np.eye(1), cubic_spring, zero, [1.0], [0.0], times,
        scheme=GeneralizedAlpha(0.8),
    )  # fmt: skip
    history = integrate(
        np.eye(1), None, nothing, zero, [1.0], [0.0], times, scheme=GeneralizedAlpha(0.8),
        state_force=spring_and_damper,
    )  # fmt: skip
    assert np.allclose(history.displacement, reference.displacement, atol=1e-10)


def test_cutbacks_halve_a_step_that_newton_cannot_take() -> None:
    times = np.array([0.0, 1.0])  # one long step of a stiff cubic spring

    def stiff(u: Vector) -> tuple[Vector, Vector]:
        return 400.0 * u**3 + u, np.diag(1200.0 * u**2 + 1.0)

    with pytest.raises(ConvergenceError):
        integrate(np.eye(1), None, stiff, no_load(1), [1.0], [0.0], times, max_iterations=4)
    history = integrate(
        np.eye(1), None, stiff, no_load(1), [1.0], [0.0], times, max_iterations=4,
        max_cutbacks=6,
    )  # fmt: skip
    assert history.iterations[1] > 4  # spent over several sub-steps
    assert np.isfinite(history.displacement[-1]).all()


def test_a_step_that_fails_with_a_reused_tangent_is_retried_with_a_new_one() -> None:
    times = np.linspace(0.0, 0.05, 6)

    def stiff(u: Vector) -> tuple[Vector, Vector]:
        return 1e4 * u + 1e6 * u**3, np.diag(1e4 + 3e6 * u**2)

    class Reused:
        """The stiff spring's residual with a tangent kept from its first evaluation."""

        def __init__(self, scale: float) -> None:
            self.scale, self.tangent, self.refreshes, self.steps = scale, None, 0, 0

        def __call__(self, u: Vector) -> tuple[Vector, Vector]:
            residual, tangent = stiff(u)
            if self.tangent is None:
                self.tangent = self.scale * tangent
            return residual, self.tangent

        def accepted(self, iterations: int) -> None:
            self.steps += 1

        def refresh(self) -> bool:
            retry = self.scale != 1.0
            self.tangent, self.scale = None, 1.0  # exact from here on
            self.refreshes += 1
            return retry

    # kept with the wrong sign, the correction goes uphill and the line search fails
    hopeless = Reused(-100.0)
    with pytest.raises(ConvergenceError):
        integrate(np.eye(1), None, hopeless, no_load(1), [0.01], [0.0], times, max_iterations=8)
    assert hopeless.refreshes == 0
    refreshed = Reused(-100.0)
    history = integrate(
        np.eye(1), None, refreshed, no_load(1), [0.01], [0.0], times, max_iterations=8,
        tangent_reuse=refreshed,
    )  # fmt: skip
    assert refreshed.refreshes == 1
    assert refreshed.steps == times.size - 1  # told of every accepted step
    exact = integrate(np.eye(1), None, stiff, no_load(1), [0.01], [0.0], times)
    np.testing.assert_allclose(history.displacement, exact.displacement, rtol=1e-6, atol=1e-9)


def test_callback_sees_every_step_and_store_false_keeps_two_rows() -> None:
    seen: list[tuple[int, float]] = []
    times = np.linspace(0.0, 1.0, 11)
    history = integrate(
        np.eye(1), None, linear_spring, no_load(1), [1.0], [0.0], times, store=False,
        callback=lambda i, t, u, v, a: seen.append((i, t)),
    )  # fmt: skip
    assert [i for i, _ in seen] == list(range(11))
    assert history.displacement.shape == (2, 1)
    full = integrate(np.eye(1), None, linear_spring, no_load(1), [1.0], [0.0], times)
    assert np.allclose(history.displacement[-1], full.displacement[-1])
