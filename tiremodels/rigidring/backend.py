"""One set of math functions over NumPy arrays or CasADi symbols.

The rigid-ring equations are written once, against an :class:`Ops` namespace, and evaluated either
symbolically (CasADi SX: the model's integrators, derivatives, code generation) or numerically
(NumPy: the scipy baseline of ``benchmarks/rigid_ring.py`` and independent checks). Keeping a
single source of the equations is what makes that comparison fair.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

import casadi as ca
import numpy as np

__all__ = ["CASADI", "NUMPY", "Ops"]

Fn = Callable[..., Any]


@dataclass(frozen=True)
class Ops:
    """Math functions of one backend (element-wise where the backend is)."""

    name: str
    sin: Fn
    cos: Fn
    tan: Fn
    atan: Fn
    atan2: Fn
    exp: Fn
    log: Fn
    sqrt: Fn
    tanh: Fn
    abs: Fn
    sign: Fn
    fmax: Fn
    fmin: Fn
    if_else: Fn
    power: Fn


NUMPY = Ops(
    name="numpy",
    sin=np.sin,
    cos=np.cos,
    tan=np.tan,
    atan=np.arctan,
    atan2=np.arctan2,
    exp=np.exp,
    log=np.log,
    sqrt=np.sqrt,
    tanh=np.tanh,
    abs=np.abs,
    sign=np.sign,
    fmax=np.maximum,
    fmin=np.minimum,
    if_else=np.where,
    power=np.power,
)

CASADI = Ops(
    name="casadi",
    sin=ca.sin,
    cos=ca.cos,
    tan=ca.tan,
    atan=ca.atan,
    atan2=ca.atan2,
    exp=ca.exp,
    log=ca.log,
    sqrt=ca.sqrt,
    tanh=ca.tanh,
    abs=ca.fabs,
    sign=ca.sign,
    fmax=ca.fmax,
    fmin=ca.fmin,
    if_else=ca.if_else,
    power=ca.power,
)
