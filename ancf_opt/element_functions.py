"""CasADi element functions of one elastic model: the elastic forces Q_k = dU/de
(Eq. 18), the exact tangent, the linearized stresses and the energy (Eq. 17), built
symbolically once per elastic model from its strain groups."""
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
