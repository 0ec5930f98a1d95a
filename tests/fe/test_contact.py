"""Specifications of the penalty road contact of :mod:`tiremodels.fe.contact`."""

from __future__ import annotations

import dataclasses
import math
from functools import cache
from typing import Any, NamedTuple

import numpy as np
import pytest
import scipy.sparse as sp
from numpy.typing import ArrayLike, NDArray

from tiremodels.fe import solvers
from tiremodels.fe.assembly import Assembler, ElementGroup
from tiremodels.fe.contact import (
    RoadContact,
    contact_length,
    contact_window,
    tributary_lengths,
)
from tiremodels.fe.materials import NeoHookean
from tiremodels.fe.mesh import annulus, rectangle
from tiremodels.road import FlatRoad, TrapezoidCleat

Vector = NDArray[np.float64]


@dataclasses.dataclass(frozen=True)
class WavyRoad:
    """A sloped, curved test road: z = a sin(2 pi s / wavelength) + slope s."""

    amplitude: float = 0.01
    wavelength: float = 0.15
    slope: float = 0.1

    def height(self, x: ArrayLike) -> Vector:
        s = np.asarray(x, dtype=np.float64)
        result: Vector = self.amplitude * np.sin(2 * np.pi * s / self.wavelength) + self.slope * s
        return result

    @property
    def x_range(self) -> tuple[float, float]:
        return (-math.inf, math.inf)

    def describe(self) -> str:
        return "wavy test road"


# --------------------------------------------------------------------------------------------
# 1. consistent tangent
# --------------------------------------------------------------------------------------------


def finite_difference_jacobian(
    contact: RoadContact, u: Vector, X: Vector, time: float, velocity: Vector | None, step: float
) -> Vector:
    jac = np.zeros((u.size, u.size))
    for j in range(u.size):
        du = np.zeros(u.size)
        du[j] = step
        plus = contact.forces(u + du, X, time, velocity).residual
        minus = contact.forces(u - du, X, time, velocity).residual
        jac[:, j] = (plus - minus) / (2 * step)
    return jac


def strip_with_mixed_contact(road: object) -> tuple[Vector, Vector, Vector, NDArray[np.int64]]:
    """A strip of 12 bottom nodes, half penetrating a road and half clear of it."""
    mesh = rectangle(0.12, 0.02, 12, 1)
    X = np.asarray(mesh.nodes)
    rng = np.random.default_rng(3)
    bottom = np.asarray(mesh.node_sets["bottom"])
    u = 1e-4 * rng.standard_normal(mesh.n_dofs)
    assert hasattr(road, "height")
    surface = road.height(X[bottom, 0] + 0.4 * 0.01 + 0.02)
    # alternate penetrations of -2 mm and clearances of +2 mm (none within the FD step of 0)
    target = np.where(np.arange(bottom.size) % 2 == 0, -2e-3, 2e-3)
    u[2 * bottom + 1] = surface + target - X[bottom, 1]
    velocity = 0.02 * rng.standard_normal(mesh.n_dofs)
    return X, u, velocity, bottom


@pytest.mark.parametrize("road", [FlatRoad(0.003), WavyRoad()], ids=["flat", "wavy"])
@pytest.mark.parametrize("friction", [0.0, 0.8], ids=["frictionless", "friction"])
def test_tangent_is_the_finite_difference_jacobian(road: object, friction: float) -> None:
    X, u, velocity, bottom = strip_with_mixed_contact(road)
    contact = RoadContact(
        road=road,  # type: ignore[arg-type]
        nodes=bottom,
        penalty=1e9,
        speed=0.01,
        start=0.02,
        friction=friction,
        slip_regularisation=0.05,
    )
    time = 0.4
    state = contact.forces(u, X, time, velocity)
    assert 0 < state.active.sum() < bottom.size  # both active and inactive nodes
    analytic = state.tangent.toarray()
    numeric = finite_difference_jacobian(contact, u, X, time, velocity, 1e-8)
    error = np.max(np.abs(analytic - numeric)) / np.max(np.abs(analytic))
    assert error < 1e-5
    if road == FlatRoad(0.003) and friction == 0.0:
        assert np.allclose(analytic, analytic.T)
    if friction > 0:
        assert state.velocity_tangent is not None
        dv = 1e-6
        e = np.zeros(u.size)
        e[2 * bottom[0]] = dv
        plus = contact.forces(u, X, time, velocity + e).residual
        minus = contact.forces(u, X, time, velocity - e).residual
        column = state.velocity_tangent.toarray()[:, 2 * bottom[0]]
        assert np.allclose((plus - minus) / (2 * dv), column, rtol=1e-6, atol=1e-6)


def test_force_is_the_gradient_of_the_penalty_energy_on_a_slope() -> None:
    """On a road of slope h' the force on a node points along (-h', 1), vertical part f_n."""
    contact = RoadContact(
        road=WavyRoad(amplitude=0.0, slope=0.2), nodes=[0], penalty=1e6, penalty_kind="per_node"
    )
    state = contact.forces(np.zeros(2), np.array([[0.5, 0.09]]))
    assert state.gaps[0] == pytest.approx(-0.01)
    assert state.normal_forces[0] == pytest.approx(1e4)
    assert state.total_force == pytest.approx([-0.2 * 1e4, 1e4])


# --------------------------------------------------------------------------------------------
# 2. pressed elastic ring
# --------------------------------------------------------------------------------------------

RING_INNER, RING_OUTER = 0.25, 0.3  # m
PRESS = 4e-3  # m
RUBBER = NeoHookean(shear_modulus=1e6, bulk_modulus=5e7, density=1100.0)
PENALTY = 1e10  # Pa/m


class PressedRing(NamedTuple):
    force: float  # F_z of the road on the ring [N]
    imbalance: float  # max |rim reaction + contact force| [N]
    pressure: Vector  # f_n / L_i per window node [Pa per unit thickness]
    x: Vector  # current x of the window nodes [m]
    patch: float  # gap-interpolated patch length [m]
    length: float  # Hertz-equivalent length from the force moments [m]
    spacing: float  # node spacing on the tread [m]


@cache
def pressed_ring(n_theta: int, n_radial: int) -> PressedRing:
    """Press the ring (rigid rim: inner nodes fixed) onto a flat road by PRESS."""
    mesh = annulus(RING_INNER, RING_OUTER, n_theta, n_radial)
    X = np.asarray(mesh.nodes)
    assembler = Assembler(mesh, [ElementGroup("ring", "ring", "solid", material=RUBBER)])
    window = contact_window(X, mesh.node_sets["outer"], (-0.2, 0.2), z_max=-0.1)
    base = RoadContact(
        road=FlatRoad(),
        nodes=window,
        penalty=PENALTY,
        segments=mesh.blocks["outer_surface"],
        road_offset=-RING_OUTER,
    )
    fixed = mesh.dofs(mesh.node_sets["inner"])

    def system(u: Vector, load: float) -> tuple[Vector, sp.csr_matrix]:
        contact = dataclasses.replace(base, road_offset=-RING_OUTER + load * PRESS)
        bulk = assembler.assemble(u)
        state = contact.forces(u, X)
        assert bulk.tangent is not None
        return bulk.residual + state.residual, bulk.tangent + state.tangent

    u = solvers.load_stepping(system, np.zeros(mesh.n_dofs), steps=4, fixed=fixed, tolerance=1e-10)
    contact = dataclasses.replace(base, road_offset=-RING_OUTER + PRESS)
    positions = X + u.reshape(-1, 2)
    state = contact.forces(u, X)
    internal = assembler.assemble(u, tangent=False).residual
    rim = internal[fixed].reshape(-1, 2).sum(axis=0)  # reaction of the rim on the ring [N]
    x_rear, x_front = contact.patch_extent(positions)
    x = positions[window, 0]
    return PressedRing(
        force=float(state.total_force[1]),
        imbalance=float(np.max(np.abs(rim + state.total_force))),
        pressure=state.normal_forces / contact.tributary(X),
        x=x,
        patch=x_front - x_rear,
        length=contact_length(x, state.normal_forces),
        spacing=2 * math.pi * RING_OUTER / n_theta,
    )


MESHES = [(96, 2), (192, 4), (384, 8)]  # uniform refinement, element aspect ~ 1


def test_pressed_ring_contact_force_balances_the_rim_reaction() -> None:
    for mesh in MESHES[:2]:
        ring = pressed_ring(*mesh)
        assert ring.force > 0  # the road pushes the ring up
        assert ring.imbalance < 1e-6 * ring.force
        assert np.all(ring.pressure >= 0.0)


def test_pressed_ring_patch_converges_and_pressure_is_smooth() -> None:
    rings = [pressed_ring(*m) for m in MESHES]
    lengths = np.array([ring.length for ring in rings])
    forces = np.array([ring.force for ring in rings])
    assert np.abs(np.diff(lengths))[1] < 0.5 * np.abs(np.diff(lengths))[0]
    assert np.abs(np.diff(forces))[1] < np.abs(np.diff(forces))[0]
    fine = rings[-1]
    # the active-set edge agrees with the moment length to within the node spacing per side
    assert abs(fine.patch - fine.length) < 2 * fine.spacing
    # about 2 sqrt(2 R delta) for a shallow press
    assert fine.length == pytest.approx(2 * math.sqrt(2 * RING_OUTER * PRESS), rel=0.1)
    loaded = fine.pressure > 0
    p = fine.pressure[loaded]
    peak = int(np.argmax(p))
    # smooth: rising to the peak, falling after it, peak at x = 0, symmetric
    assert np.all(np.diff(p[: peak + 1]) >= 0.0)
    assert np.all(np.diff(p[peak:]) <= 0.0)
    assert abs(fine.x[loaded][peak]) < fine.spacing
    assert np.allclose(p, p[::-1], rtol=1e-4, atol=1e-6 * p[peak])


def test_contact_length_of_an_elliptic_pressure_is_its_width() -> None:
    x = np.linspace(-0.05, 0.05, 2001)
    pressure = np.sqrt(np.maximum(0.05**2 - x**2, 0.0))
    assert contact_length(x + 0.3, pressure) == pytest.approx(0.1, rel=1e-3)
    assert contact_length(x, np.zeros_like(x)) == 0.0


# --------------------------------------------------------------------------------------------
# 3. the road flows through the mesh
# --------------------------------------------------------------------------------------------


def test_gap_over_a_moving_trapezoidal_cleat() -> None:
    cleat = TrapezoidCleat(height=0.01, top_length=0.02, ramp_length=0.01, start=0.5)
    speed, start, offset = 10.0, 0.3, -0.002
    contact = RoadContact(
        road=cleat, nodes=[1], penalty=1e8, speed=speed, start=start, road_offset=offset
    )
    positions = np.array([[0.0, 0.0], [0.012, 0.004]])
    times = np.linspace(0.0, 0.03, 61)
    expected = positions[1, 1] - cleat.height(positions[1, 0] + speed * times + start) - offset
    gaps = np.array([contact.gaps(positions, t)[0] for t in times])
    assert np.array_equal(gaps, expected)
    assert gaps.min() < 0 < gaps.max()  # the cleat passes under the node
    # before and after the cleat the node sees the flat road
    assert gaps[0] == pytest.approx(0.006) and gaps[-1] == pytest.approx(0.006)


# --------------------------------------------------------------------------------------------
# 4. penalty per unit length
# --------------------------------------------------------------------------------------------


@pytest.mark.parametrize("elements", [1, 3, 10, 57])
def test_uniform_penetration_force_is_independent_of_the_node_count(elements: int) -> None:
    length, depth, penalty, thickness = 0.3, 1e-3, 2e9, 0.05
    mesh = rectangle(length, 0.01, elements, 1)
    bottom = np.asarray(mesh.node_sets["bottom"])
    contact = RoadContact(road=FlatRoad(depth), nodes=bottom, penalty=penalty, thickness=thickness)
    state = contact.forces(np.zeros(mesh.n_dofs), mesh.nodes)
    assert state.total_force[1] == pytest.approx(penalty * depth * length * thickness, rel=1e-12)
    assert state.total_force[0] == pytest.approx(0.0, abs=1e-9)
    assert np.all(state.active)


def test_tributary_lengths_from_segments_and_chain_agree_inside() -> None:
    mesh = annulus(0.2, 0.3, 40, 1)
    X = np.asarray(mesh.nodes)
    window = contact_window(X, mesh.node_sets["outer"], (-0.1, 0.1), z_max=0.0)
    assert np.all(np.diff(X[window, 0]) > 0)
    chain = tributary_lengths(X, window)
    segments = tributary_lengths(X, window, mesh.blocks["outer_surface"])
    spacing = 2 * 0.3 * math.sin(math.pi / 40)
    assert np.allclose(segments, spacing)
    assert np.allclose(chain[1:-1], spacing) and np.allclose(chain[[0, -1]], spacing / 2)


def test_invalid_inputs_name_the_field() -> None:
    with pytest.raises(ValueError, match="penalty"):
        RoadContact(road=FlatRoad(), nodes=[0], penalty=-1.0)
    with pytest.raises(ValueError, match="slip_regularisation"):
        RoadContact(road=FlatRoad(), nodes=[0], penalty=1.0, slip_regularisation=0.0)
    with pytest.raises(ValueError, match="penalty_kind"):
        RoadContact(road=FlatRoad(), nodes=[0], penalty=1.0, penalty_kind="pointwise")  # type: ignore[arg-type]
    contact = RoadContact(road=FlatRoad(), nodes=[3], penalty=1.0)
    with pytest.raises(ValueError, match="outside"):
        contact.gaps(np.zeros((2, 2)))


def test_friction_opposes_the_slip_relative_to_the_moving_road() -> None:
    speed, mu = 20.0, 0.9
    contact = RoadContact(
        road=FlatRoad(),
        nodes=[0],
        penalty=1e6,
        penalty_kind="per_node",
        speed=speed,
        friction=mu,
        slip_regularisation=0.01,
    )
    X, u = np.array([[0.0, -0.001]]), np.zeros(2)
    rolling = contact.forces(u, X, velocity=np.array([-speed, 0.0]))  # moves with the road
    assert rolling.friction_forces[0] == pytest.approx(0.0, abs=1e-12)
    sliding = contact.forces(u, X, velocity=np.array([-speed + 1.0, 0.0]))  # slides forward
    assert sliding.normal_forces[0] == pytest.approx(1e3)
    assert sliding.total_force == pytest.approx([-mu * 1e3, 1e3])
    static = contact.forces(u, X)  # no velocity: frictionless (static solves)
    assert static.total_force == pytest.approx([0.0, 1e3])
    assert static.velocity_tangent is None


# --------------------------------------------------------------------------------------------
# 5. normal gap by closest-point projection
# --------------------------------------------------------------------------------------------


@dataclasses.dataclass(frozen=True)
class GaussianBump:
    """A smooth bump: z = height exp(-(s - centre)^2 / (2 width^2))."""

    height_: float = 0.005
    width: float = 0.02
    centre: float = 0.08

    def height(self, x: ArrayLike) -> Vector:
        s = np.asarray(x, dtype=np.float64)
        result: Vector = self.height_ * np.exp(-((s - self.centre) ** 2) / (2 * self.width**2))
        return result

    @property
    def x_range(self) -> tuple[float, float]:
        return (-math.inf, math.inf)

    def describe(self) -> str:
        return "Gaussian test bump"


@dataclasses.dataclass(frozen=True)
class CircularBump:
    """The upper half of a circle: z = sqrt(radius^2 - (s - centre)^2) for |s - centre| < radius."""

    radius: float = 0.05
    centre: float = 0.3

    def height(self, x: ArrayLike) -> Vector:
        s = np.asarray(x, dtype=np.float64)
        result: Vector = np.sqrt(np.maximum(self.radius**2 - (s - self.centre) ** 2, 0.0))
        return result

    @property
    def x_range(self) -> tuple[float, float]:
        return (self.centre - self.radius, self.centre + self.radius)

    def describe(self) -> str:
        return "circular test bump"


def normal_contact(road: object, nodes: ArrayLike, **options: Any) -> RoadContact:
    return RoadContact(road=road, nodes=nodes, gap="normal", **options)  # type: ignore[arg-type]


@pytest.mark.parametrize("road", [WavyRoad(), GaussianBump()], ids=["sine", "bump"])
@pytest.mark.parametrize("friction", [0.0, 0.8], ids=["frictionless", "friction"])
def test_normal_gap_tangent_is_the_finite_difference_jacobian(
    road: object, friction: float
) -> None:
    X, u, velocity, bottom = strip_with_mixed_contact(road)
    contact = normal_contact(
        road,
        bottom,
        penalty=1e9,
        speed=0.01,
        start=0.02,
        friction=friction,
        slip_regularisation=0.05,
    )
    time = 0.4
    state = contact.forces(u, X, time, velocity)
    assert 0 < state.active.sum() < bottom.size
    analytic = state.tangent.toarray()
    numeric = finite_difference_jacobian(contact, u, X, time, velocity, 1e-8)
    assert np.max(np.abs(analytic - numeric)) / np.max(np.abs(analytic)) < 1e-5
    if friction == 0.0:  # the Hessian of the penalty energy
        assert np.allclose(analytic, analytic.T, rtol=0.0, atol=1e-9 * np.max(np.abs(analytic)))
        return
    assert state.velocity_tangent is not None
    node = bottom[np.flatnonzero(state.active)[0]]
    dv = 1e-6
    for dof in (2 * node, 2 * node + 1):  # friction acts along the road tangent: a 2x2 block
        e = np.zeros(u.size)
        e[dof] = dv
        plus = contact.forces(u, X, time, velocity + e).residual
        minus = contact.forces(u, X, time, velocity - e).residual
        column = state.velocity_tangent.toarray()[:, dof]
        assert np.allclose((plus - minus) / (2 * dv), column, rtol=1e-6, atol=1e-6)


def test_normal_gap_force_is_the_gradient_of_the_penalty_energy() -> None:
    X, u, _, bottom = strip_with_mixed_contact(WavyRoad())
    contact = normal_contact(WavyRoad(), bottom, penalty=1e9, speed=0.01, start=0.02)
    time, step = 0.4, 1e-8
    stiffness = contact.node_stiffness(X)

    def energy(v: Vector) -> float:
        gaps = contact.gaps(X + v.reshape(-1, 2), time)
        return 0.5 * float(stiffness @ np.maximum(-gaps, 0.0) ** 2)

    gradient = np.array(
        [(energy(u + step * e) - energy(u - step * e)) / (2 * step) for e in np.eye(u.size)]
    )
    residual = contact.forces(u, X, time).residual
    assert np.allclose(gradient, residual, rtol=1e-6, atol=1e-6 * np.max(np.abs(residual)))


def test_normal_gap_equals_the_vertical_gap_on_a_flat_road() -> None:
    X, u, velocity, bottom = strip_with_mixed_contact(FlatRoad(0.003))
    options: dict[str, Any] = {"penalty": 1e9, "speed": 0.01, "start": 0.02, "friction": 0.8}
    vertical = RoadContact(road=FlatRoad(0.003), nodes=bottom, **options)
    normal = dataclasses.replace(vertical, gap="normal")
    a, b = vertical.forces(u, X, 0.4, velocity), normal.forces(u, X, 0.4, velocity)
    assert np.array_equal(a.gaps, b.gaps)
    assert np.array_equal(a.normal_forces, b.normal_forces)
    assert np.allclose(a.residual, b.residual, rtol=1e-14, atol=0.0)
    assert np.allclose(a.tangent.toarray(), b.tangent.toarray(), rtol=1e-14, atol=0.0)
    assert a.velocity_tangent is not None and b.velocity_tangent is not None
    assert np.allclose(a.velocity_tangent.toarray(), b.velocity_tangent.toarray(), rtol=1e-14)
    assert np.array_equal(vertical.gaps(X + u.reshape(-1, 2)), normal.gaps(X + u.reshape(-1, 2)))


def test_normal_gap_is_the_vertical_gap_times_cos_on_a_constant_slope() -> None:
    slope = 0.3
    road = WavyRoad(amplitude=0.0, slope=slope)
    x = np.linspace(-0.05, 0.05, 11)
    clearance = np.linspace(-4e-3, 4e-3, 11)
    speed, start, offset, time = 2.0, 0.1, -0.01, 0.05
    positions = np.stack([x, road.height(x + speed * time + start) + offset + clearance], axis=1)
    options: dict[str, Any] = {
        "penalty": 1.0,
        "speed": speed,
        "start": start,
        "road_offset": offset,
    }
    vertical = RoadContact(road=road, nodes=np.arange(x.size), **options).gaps(positions, time)
    normal = normal_contact(road, np.arange(x.size), **options).gaps(positions, time)
    assert vertical == pytest.approx(clearance, abs=1e-15)
    assert normal == pytest.approx(vertical / math.sqrt(1 + slope**2), rel=1e-10, abs=1e-15)


def test_normal_gap_is_the_distance_to_a_circular_bump_minus_its_radius() -> None:
    bump = CircularBump(radius=0.05, centre=0.3)
    speed, start, offset, time = 5.0, 0.1, -0.02, 0.03
    centre = np.array([bump.centre - speed * time - start, offset])  # spatial [m]
    angle = np.radians(np.linspace(-50.0, 50.0, 9))
    distance = np.tile([bump.radius - 2e-3, bump.radius + 2e-3], angle.size)  # from the centre
    angle = np.repeat(angle, 2)
    radial = np.stack([np.sin(angle), np.cos(angle)], axis=1)
    positions = centre + distance[:, None] * radial
    contact = normal_contact(
        bump,
        np.arange(angle.size),
        penalty=1e6,
        penalty_kind="per_node",
        speed=speed,
        start=start,
        road_offset=offset,
    )
    gaps = contact.gaps(positions, time)
    assert gaps == pytest.approx(distance - bump.radius, rel=1e-9, abs=1e-12)
    # d2g/dx2 = t t^T / rho (e radial, t normal to it): K = c e e^T + c g t t^T / rho
    state = contact.forces(np.zeros(positions.size), positions, time)
    tangential = np.stack([radial[:, 1], -radial[:, 0]], axis=1)
    f_n = 1e6 * np.maximum(-gaps, 0.0)
    expected = 1e6 * (gaps < 0)[:, None, None] * np.einsum("ni,nj->nij", radial, radial)
    expected -= (f_n / distance)[:, None, None] * np.einsum("ni,nj->nij", tangential, tangential)
    blocks = state.tangent.toarray().reshape(angle.size, 2, angle.size, 2)
    diagonal = blocks[np.arange(angle.size), :, np.arange(angle.size), :]
    assert np.allclose(diagonal, expected, rtol=1e-6, atol=1e-6)
    # the force on the tire pushes it out along the radius (the slope is a central difference)
    assert np.allclose(-state.residual.reshape(-1, 2), f_n[:, None] * radial, rtol=1e-6, atol=1e-6)


def test_normal_gap_contact_force_acts_along_the_road_normal_on_a_slope() -> None:
    slope, depth, penalty, thickness = 0.25, 1e-3, 2e9, 0.05
    road = WavyRoad(amplitude=0.0, slope=slope)
    mesh = rectangle(0.2, 0.01, 20, 1)
    X = np.asarray(mesh.nodes)
    bottom = np.asarray(mesh.node_sets["bottom"])
    u = np.zeros(mesh.n_dofs)
    u[2 * bottom + 1] = road.height(X[bottom, 0]) - depth  # every node 1 mm below the road
    contact = normal_contact(road, bottom, penalty=penalty, thickness=thickness)
    state = contact.forces(u, X)
    normal = np.array([-slope, 1.0]) / math.sqrt(1 + slope**2)
    # f_n = k_p |g| L b with the normal penetration |g| = depth cos(angle)
    expected = penalty * thickness * 0.2 * depth / math.sqrt(1 + slope**2)
    assert state.total_force == pytest.approx(expected * normal, rel=1e-9)
    assert float(state.normal_forces.sum()) == pytest.approx(expected, rel=1e-9)
    # sliding forward over the road: friction along the road tangent, against the slip
    mu, speed = 0.6, 3.0
    sliding = dataclasses.replace(contact, friction=mu, speed=speed, slip_regularisation=1e-3)
    velocity = np.zeros(mesh.n_dofs)
    velocity[0::2] = -speed + 0.5  # 0.5 m/s faster than the road along x
    state = sliding.forces(u, X, velocity=velocity)
    tangent = np.array([1.0, slope]) / math.sqrt(1 + slope**2)
    assert float(state.total_force @ normal) == pytest.approx(expected, rel=1e-9)
    assert float(state.total_force @ tangent) == pytest.approx(-mu * expected, rel=1e-9)
    assert state.friction_forces == pytest.approx(-mu * state.normal_forces, rel=1e-9)


def test_normal_gap_projects_onto_the_corners_of_a_cleat() -> None:
    cleat = TrapezoidCleat(height=0.01, top_length=0.02, ramp_length=0.01, start=0.5)
    foot, top = np.array([0.5, 0.0]), np.array([0.51, 0.01])  # concave and convex corners
    # the fans between the two face normals, where the closest point is the corner itself
    fan = np.radians([10.0, 20.0, 30.0, 40.0])  # from the flat face's normal towards the ramp's
    inside = foot + 1e-3 * np.stack([np.sin(fan), -np.cos(fan)], axis=1)  # penetrating
    outside = top + 1e-3 * np.stack([-np.sin(fan), np.cos(fan)], axis=1)  # clear
    ramp = np.array([[0.505, 0.005 - 1e-3], [0.505, 0.005 + 1e-3]])  # straight 45 degree flank
    positions = np.concatenate([inside, outside, ramp])
    contact = normal_contact(cleat, np.arange(positions.shape[0]), penalty=1.0)
    gaps = contact.gaps(positions)
    assert np.all(np.isfinite(gaps))
    tolerance = contact.slope_step  # the corner is rounded over 2 slope_step
    assert gaps[:4] == pytest.approx(-np.linalg.norm(inside - foot, axis=1), abs=tolerance)
    assert gaps[4:8] == pytest.approx(np.linalg.norm(outside - top, axis=1), abs=tolerance)
    assert gaps[8:] == pytest.approx([-1e-3 / math.sqrt(2), 1e-3 / math.sqrt(2)], rel=1e-9)
    vertical = RoadContact(road=cleat, nodes=np.arange(positions.shape[0]), penalty=1.0)
    assert np.all(np.abs(gaps) <= np.abs(vertical.gaps(positions)) + 1e-15)


def test_invalid_gap_names_the_field() -> None:
    with pytest.raises(ValueError, match="gap"):
        RoadContact(road=FlatRoad(), nodes=[0], penalty=1.0, gap="closest")  # type: ignore[arg-type]


@pytest.mark.parametrize("gap", ["vertical", "normal"])
def test_smoothed_penalty_tangent_is_the_finite_difference_jacobian(gap: str) -> None:
    X, u, velocity, bottom = strip_with_mixed_contact(WavyRoad())
    contact = RoadContact(
        road=WavyRoad(), nodes=bottom, penalty=1e9, speed=0.01, start=0.02, friction=0.6,
        slip_regularisation=0.05, gap=gap, penalty_smoothing=3e-3,  # type: ignore[arg-type]
    )  # fmt: skip
    state = contact.forces(u, X, 0.4, velocity)
    analytic = state.tangent.toarray()
    numeric = finite_difference_jacobian(contact, u, X, 0.4, velocity, 1e-8)
    assert np.max(np.abs(analytic - numeric)) / np.max(np.abs(analytic)) < 1e-5


def test_smoothed_penalty_is_c1_and_offset_by_half_the_smoothing_beyond_it() -> None:
    contact = RoadContact(
        road=FlatRoad(), nodes=[0], penalty=1e9, penalty_kind="per_node", penalty_smoothing=1e-4
    )
    X = np.array([[0.0, 0.0], [0.1, 0.0]])
    depths = np.array([-1e-5, 0.0, 5e-5, 1e-4, 3e-4])
    forces = []
    for depth in depths:
        u = np.zeros(4)
        u[1] = -depth
        forces.append(contact.forces(u, X).normal_forces[0])
    assert forces[0] == 0.0 and forces[1] == 0.0
    assert forces[2] == pytest.approx(1e9 * 5e-5**2 / 2e-4)  # quadratic onset
    assert forces[4] == pytest.approx(1e9 * (3e-4 - 5e-5))  # linear, shifted by s / 2
