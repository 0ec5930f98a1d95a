"""Errors shared by the FE kernels and solvers."""

from __future__ import annotations

__all__ = ["InadmissibleStateError"]


class InadmissibleStateError(ValueError):
    """A kernel was evaluated at a state outside its domain (an inverted element, a sidewall
    membrane pulled straight). Newton's line search treats such a trial like a non-finite
    residual and shortens the step; anywhere else it is an error naming the element."""
