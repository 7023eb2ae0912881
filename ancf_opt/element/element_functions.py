"""CasADi element functions of one elastic model: the elastic forces Q_k = dU/de
(Eq. 18), the exact tangent, the linearized stresses and the energy (Eq. 17), built
symbolically once per elastic model from its strain groups; and, built only when an
inverse solve asks for second derivatives, the Hessian of lambda . Q_k."""
from __future__ import annotations

from dataclasses import dataclass
from functools import lru_cache

import casadi as ca

from .elastic import PROPERTY_NAMES, ElasticModel


def _symmetric_hessian(f: ca.SX, x: ca.SX) -> ca.SX:
    """d^2 f / dx^2 from the lower triangle of the gradient's Jacobian, mirrored: the upper
    triangle costs nothing (ca.hessian builds both, about 12 % more instructions)."""
    lower = ca.tril(ca.jacobian(ca.gradient(f, x), x))
    return lower + ca.tril(lower, False).T


@dataclass(frozen=True)
class ElementFunctions:
    """CasADi element functions of one elastic model (apply ``.map(n)`` over elements).

    tangent(e, e0, props, sigma) -> (Q_k (24), K (24 x 24)), K = sum_g A^T [J^T C_g J +
    d^2(sigma_g . f_g)/dq^2] A with J = df_g/dq: the exact tangent stiffness when
    sigma = C (s - s_0);
    stress(e, e0, props, de) -> C (s - s_0 + B de), the linearized stresses (n_s,);
    elastic_forces(e, e0, props) -> Q_k = dU/de (24,) (Eq. 18);
    energy(e, e0, props) -> U [J] (Eq. 17).
    """

    tangent: ca.Function
    stress: ca.Function
    elastic_forces: ca.Function
    energy: ca.Function

    @staticmethod
    @lru_cache(maxsize=None)
    def build(elastic: ElasticModel) -> "ElementFunctions":
        """Built once per elastic model (models are frozen, hence hashable)."""
        size = elastic.coordinates_per_element
        e = ca.SX.sym("e", size)
        e0 = ca.SX.sym("e0", size)
        props = ca.SX.sym("props", len(PROPERTY_NAMES))
        de = ca.SX.sym("de", size)
        groups = elastic.strain_groups(e0, props)
        point_functions: dict[str, ca.Function] = {}
        sigmas, forces, stiffness, stresses, energy = [], 0, 0, [], 0
        for group in groups:
            a, f = group.kinematics, group.strains
            if f.name() not in point_functions:
                q = ca.SX.sym("q", f.size1_in(0))
                q0 = ca.SX.sym("q0", f.size1_in(0))
                sg = ca.SX.sym("sigma", f.size1_out(0))
                s = f(q, q0, props)
                point_functions[f.name()] = ca.Function(
                    f.name() + "_derivatives", [q, q0, props, sg],
                    [s, ca.jacobian(s, q), _symmetric_hessian(ca.dot(sg, s), q)])
            sigma = ca.SX.sym("sigma", f.size1_out(0))
            q0 = a @ e0
            s, jac, hess = point_functions[f.name()](a @ e, q0, props, sigma)
            ds = s - f(q0, q0, props)
            c_ds = group.weight @ ds
            # Chain through A last: the pointwise tangent in q is n_q x n_q, A is sparse.
            forces += a.T @ (jac.T @ c_ds)
            # K is symmetric: only its lower triangle is computed, the rest mirrored below.
            stiffness += ca.tril(a.T @ (jac.T @ group.weight @ jac + hess) @ a)
            stresses.append(c_ds + group.weight @ (jac @ (a @ de)))
            energy += 0.5 * ca.dot(ds, c_ds)
            sigmas.append(sigma)
        sigma = ca.vertcat(*sigmas)
        stiffness = ca.densify(stiffness + ca.tril(stiffness, False).T)
        # Subexpressions that the chained derivatives repeat are computed once: 22.0k ->
        # 20.9k instructions in the structural tangent.
        forces, stiffness = ca.cse([forces, stiffness])
        return ElementFunctions(
            tangent=ca.Function("element_tangent", [e, e0, props, sigma], [forces, stiffness]),
            stress=ca.Function("element_stress", [e, e0, props, de],
                               [ca.cse(ca.vertcat(*stresses))]),
            elastic_forces=ca.Function("elastic_forces", [e, e0, props], [forces]),
            energy=ca.Function("strain_energy", [e, e0, props], [energy]))


@lru_cache(maxsize=None)
def adjoint_hessian(elastic: ElasticModel) -> ca.Function:
    """(e, e0, props, lam) -> d^2 (lam . Q_k(e)) / de^2 (k_e x k_e) [N/m^2 ... per unit
    lam]: the third derivative of the strain energy contracted with an adjoint lam (k_e,),
    the curvature of the equilibrium an exact inverse Hessian needs.

    Per strain group, lam . Q_k = (J v) . C ds with v = A lam, J = ds/dq, so its Hessian in
    q is d^2 (c . J v)/dq^2 + d^2 (w . s)/dq^2 + D^T C J + J^T C D, with c = C ds and
    w = C J v held fixed in the first two terms and D = d(J v)/dq: derivatives in the few
    point quantities q, chained through A last (2.8x the tangent's instructions for the
    structural rod, where the Hessian of lam . Q_k taken directly in e is 8.4x)."""
    size = elastic.coordinates_per_element
    e, e0 = ca.SX.sym("e", size), ca.SX.sym("e0", size)
    props = ca.SX.sym("props", len(PROPERTY_NAMES))
    lam = ca.SX.sym("lam", size)
    point_functions: dict[str, ca.Function] = {}
    hessian = 0
    for group in elastic.strain_groups(e0, props):
        a, f = group.kinematics, group.strains
        n_q, n_s = f.size1_in(0), f.size1_out(0)
        if f.name() not in point_functions:
            q, q0, v = ca.SX.sym("q", n_q), ca.SX.sym("q0", n_q), ca.SX.sym("v", n_q)
            c, w = ca.SX.sym("c", n_s), ca.SX.sym("w", n_s)
            s = f(q, q0, props)
            jac = ca.jacobian(s, q)
            jv = jac @ v
            point_functions[f.name()] = ca.Function(
                f.name() + "_adjoint", [q, q0, props, v, c, w],
                [s, jac, ca.jacobian(jv, q),
                 _symmetric_hessian(ca.dot(c, jv) + ca.dot(w, s), q)])
        point = point_functions[f.name()]
        q0, v = a @ e0, a @ lam
        zeros = ca.SX.zeros(n_s)
        s, jac, _, _ = point(a @ e, q0, props, v, zeros, zeros)
        c = group.weight @ (s - f(q0, q0, props))
        _, _, d, h = point(a @ e, q0, props, v, c, group.weight @ (jac @ v))
        cross = d.T @ group.weight @ jac
        hessian += ca.tril(a.T @ (h + cross + cross.T) @ a)
    hessian = ca.densify(hessian + ca.tril(hessian, False).T)
    return ca.Function("element_adjoint_hessian", [e, e0, props, lam], [ca.cse(hessian)])
