"""Stability of an equilibrium (issue 34): whether the potential has a minimum there.

An equilibrium Q(p) = 0 of a conservative system is stable where the tangent K = dQ/dp
(the Hessian of the potential) is positive definite on the free coordinates; with
contacts that carry a force, on the motions that keep them closed (the null space of
their gaps' Jacobian J_A), with the contact forces' share of the tangent K~ = K - sum
lambda_k H_k (a curved obstacle turns its normals). The number reported is the smallest
eigenvalue of the symmetric part of D K D / (EI / L^3), D = 1 on positions and 1 / L on
gradients (every entry then in N/m), L the robot's length, EI its largest bending
stiffness: dimensionless, small and positive for a slender cantilever's softest bending
mode, negative where the equilibrium is unstable.

Loads that follow the section (section-frame forces, the moments of G) are not
conservative, and K is not symmetric: the symmetric part's smallest eigenvalue being
positive is then sufficient for static stability (no divergence) but not necessary,
and nothing here speaks to flutter. Cables enter as T l(q), conservative at fixed
tension: a case commanded by length is reported at its solved tensions (a
tension-controlled motor's stability; holding the lengths can only stiffen it).
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy.linalg import eig_banded

from ..model.beam import BeamModel
from ..statics.banded import ROUND_OFF, single_threaded, symmetric_upper
from ..statics.forward import ForwardResult
from .derivatives import held_smallest_eigenvalue
from .state import contact_of


@dataclass(frozen=True)
class Stability:
    """The stability of one equilibrium: ``smallest_eigenvalue`` [-] (as the module says),
    ``kind`` "stable", "unstable" or "neutral" (within round-off of 0), ``held`` the
    contacts held (their motions excluded)."""

    smallest_eigenvalue: float
    kind: str
    held: int

    @property
    def stable(self) -> bool:
        return self.kind == "stable"


def scaling(model: BeamModel) -> tuple[np.ndarray, float]:
    """(D (n_free,), EI / L^3 [N/m]) of the scaled tangent (D is the forward solver's
    residual weight, with which it tests each load step's tangent)."""
    length = float(np.sum(model.properties[:, 0]))
    d = np.where(model.free_position_mask, 1.0, 1.0 / length)
    return d, float(np.max(model.bending_stiffness)) / length**3


def equilibrium_stability(model: BeamModel, result: ForwardResult) -> Stability | None:
    """The stability of a converged equilibrium (None where it did not converge), from
    the tangent with the true stresses at its free coordinates and loads; where contacts
    carry a force, held (a dense eigenproblem on their null space)."""
    if not result.converged:
        return None
    p, u = result.free_coordinates, result.loads
    d, unit = scaling(model)
    contact = contact_of(result)
    held = 0
    if contact is not None and contact.active.any():
        smallest, size, held = held_smallest_eigenvalue(
            model, contact.obstacles, contact.points, p, u, contact.forces.ravel(), d, unit)
    else:
        _, band = model.residual_and_tangent(p, u, model.stresses(result.nodal_coordinates))
        upper = symmetric_upper(band, model.half_bandwidth, d) / unit
        with single_threaded():
            smallest = float(eig_banded(upper, eigvals_only=True, select="i",
                                        select_range=(0, 0))[0])
        size = float(np.max(np.abs(upper)))
    if abs(smallest) <= ROUND_OFF * size:
        kind = "neutral"
    else:
        kind = "stable" if smallest > 0 else "unstable"
    return Stability(smallest, kind, held)
