"""The rigid-ring fidelity: a 2-D SWIFT-type rigid ring with tandem elliptical cam enveloping.

``RigidRingTire`` registers itself with the contract test suite when this package is imported.
"""

from tiremodels.rigidring.model import RigidRingTire, Simulation, SolverOptions

__all__ = ["RigidRingTire", "Simulation", "SolverOptions"]
