"""Generalized external forces (Eq. 36): the load protocol (:mod:`.base`) and its kinds.

Every load is linear in its parameters, so the model (:mod:`ancf_opt.model`) assembles
Q_ext(p, u) = sum_k B_k(p)^T u_k with u_k the load's parameters (force [N] through S^T
of Eq. 20, moment [N m] through G^T of Eq. 34, gravitational acceleration [m/s^2], a
cable's tension [N] through -dl/dq), and solvers may scale or optimize the u_k. A
cable's path through its guides is :mod:`.routing`. May import :mod:`ancf_opt.core` and
:mod:`ancf_opt.element`.
"""
from __future__ import annotations

import numpy as np

from ..element.rotation import MOMENT_FRAMES, MomentFrame, angular_velocity, \
    velocity_transformation_function
from .base import Batch, Block, ConstantBlock, ElementPoint, Load, Mesh, NotPlanar, \
    TermFunctions, batch_blocks
from .cable import CableLoad, PieceTensions
from .force import PointForce
from .gravity import Gravity, gravity_generalized_forces
from .moment import Moment, SectionMoment
from .section_force import SectionForce

__all__ = ["Batch", "Block", "CableLoad", "PieceTensions", "ConstantBlock", "ElementPoint", "Gravity", "Load", "MOMENT_FRAMES",
           "Mesh", "Moment", "MomentFrame", "NotPlanar", "PointForce", "SectionForce",
           "SectionMoment",
           "TermFunctions", "angular_velocity", "batch_blocks", "gravity_generalized_forces",
           "unit_direction", "velocity_transformation_function"]


def unit_direction(vector) -> np.ndarray:
    """The unit vector (3,) along a load direction or moment axis of any finite size:
    divided by its largest component first, so that |v| cannot overflow (a plain norm
    does above ~1e154). ValueError for a zero or non-finite vector."""
    v = np.asarray(vector, dtype=float)
    if v.shape != (3,) or not np.all(np.isfinite(v)):
        raise ValueError(f"expected three finite numbers, got {vector!r}")
    largest = np.max(np.abs(v))
    if largest == 0:
        raise ValueError("must not be zero")
    v = v / largest
    return v / np.linalg.norm(v)


