"""The symbolic residual of a model: R(p, u) = Q_k(p) - Q_ext(p, u) on the free
coordinates as one CasADi MX Function, built from the same element and load functions
the numeric back ends evaluate (for CasADi's rootfinder and the full-space NLP)."""
from __future__ import annotations

import casadi as ca
import numpy as np

from ..element.element_functions import ElementFunctions
from .dofs import Discretization
from .load_terms import LoadTerms


def residual_function(mesh: Discretization, functions: ElementFunctions,
                      load_terms: LoadTerms) -> ca.Function:
    """R(p, u) (MX Function, inputs p (n_free,), u (n_load_parameters,)) of the elements
    of ``mesh`` (their ``functions``) under ``load_terms``."""
    p = ca.MX.sym("p", mesh.n_free)
    u = ca.MX.sym("u", load_terms.n_parameters)
    n_coords = mesh.n_coords
    w = mesh.free_map.matrix()
    e = ca.DM(mesh.free_map.held) + w @ p
    gather = _selection(mesh.element_dofs.ravel(), n_coords).T
    ee = ca.reshape(gather @ e, mesh.coordinates_per_element, mesh.n_elements)
    qk = functions.elastic_forces.map(mesh.n_elements)(
        ee, ca.DM(mesh.element_reference), ca.DM(mesh.properties.T))
    r = gather.T @ ca.vec(qk) - ca.DM(load_terms.constant) @ u
    for batch in load_terms.batches:
        n, k = batch.dofs.shape
        pick = _selection(batch.dofs.ravel(), n_coords).T
        # Column j: block j's parameters (CasADi reshapes column-major).
        parameters = ca.reshape(u[batch.slots.ravel().tolist()], batch.slots.shape[1], n)
        rb = batch.functions.residual.map(n)(ca.reshape(pick @ e, k, n),
                                             ca.DM(batch.geometry.T), parameters)
        r += pick.T @ ca.vec(rb)
    return ca.Function("residual", [p, u], [w.T @ r], ["p", "u"], ["Q"])


def _selection(rows: np.ndarray, n_rows: int) -> ca.DM:
    """Sparse 0/1 matrix (n_rows, len(rows)) putting entry k of a vector at row rows[k]."""
    rows = np.asarray(rows, dtype=int)
    return ca.DM.triplet(rows.tolist(), list(range(rows.size)), ca.DM.ones(rows.size),
                         n_rows, rows.size)
