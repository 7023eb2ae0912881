"""Exact and independent reference solutions for validation (no ANCF code involved).

All are planar cantilevers along the body x axis, bending in the body x-z plane by a
positive rotation about the body y axis (tangent t(s) = (cos phi, 0, -sin phi)).
"""
from __future__ import annotations

import casadi as ca
import numpy as np
from scipy.integrate import solve_bvp


def chain_of_arcs_tip(curvatures: np.ndarray, segment_lengths: np.ndarray) -> np.ndarray:
    """Tip (3,) [m] of a chain of circular arcs, curvature [1/m] per segment [m].

    The exact shape of an inextensible Kirchhoff rod under a pure tip moment M is such a
    chain with curvature M / (E I) in every segment (zero axial force, no stretch).
    """
    tip = np.zeros(3)
    phi = 0.0
    for kappa, length in zip(curvatures, segment_lengths):
        if abs(kappa) < 1e-14:
            dx, dz = length * np.cos(phi), -length * np.sin(phi)
        else:
            dx = (np.sin(phi + kappa * length) - np.sin(phi)) / kappa
            dz = (np.cos(phi + kappa * length) - np.cos(phi)) / kappa
        tip += (dx, 0.0, dz)
        phi += kappa * length
    return tip


def circular_arc_tip(curvature: float, length: float) -> np.ndarray:
    """Tip (3,) [m] of the rolling-up solution: one arc of curvature M / (E I)."""
    return chain_of_arcs_tip(np.array([curvature]), np.array([length]))


def director_rod_arc_tip(moment: float, youngs_modulus: float, poissons_ratio: float,
                         outer_radius: float, inner_radius: float, length: float,
                         axial_strain: str = "stretch", section_stretch: bool = True
                         ) -> tuple[np.ndarray, np.ndarray]:
    """Tip (3,) [m] of the rolling-up of a director rod, the limit that a continuum
    element with a linear cross-section field tends to under refinement in pure
    bending, and its state [s, k, a, b].

    Kinematics: r = r_c + y a n2 + z b n3 with the unit section frame (n2, n3) turning
    with the centre line (plane sections, no shear), centre-line stretch s, curvature k
    per reference length (the frame's rotation rate) and director stretches a, b (the
    section's uniform transverse stretches). A fibre at z has stretch s - b k z. Energy
    per reference length: the axial part int E eps^2 / 2 dA with eps = s - b k z - 1
    (``axial_strain = "stretch"``, the fibre_stretch remedy) or the Green-Lagrange
    ((s - b k z)^2 - 1) / 2 (split_axial), plus the transverse part A/2 [(lam + 2 mu)
    (e_a^2 + e_b^2) + 2 lam e_a e_b], e_a = (a^2 - 1) / 2, e_b = (b^2 - 1) / 2 (the
    split's elasticity without the axial row). Equilibrium under the end moment M: the
    stationary point of W - M k, by Newton's method on the exact gradient (CasADi AD of
    the closed-form section integrals, int z^n dA, n <= 4). ``section_stretch = False``
    holds a = b = 1 (rigid sections): with the stretch measure that is the linear rod
    (k = M / EI, s = 1, the exact arc), with Green-Lagrange the rod of St. Venant-
    Kirchhoff fibres. The arc has curvature k / s per arc length and length s L.
    """
    e, nu = youngs_modulus, poissons_ratio
    area = np.pi * (outer_radius**2 - inner_radius**2)
    second = np.pi * (outer_radius**4 - inner_radius**4) / 4
    fourth = np.pi * (outer_radius**6 - inner_radius**6) / 8
    lam = e * nu / ((1 + nu) * (1 - 2 * nu))
    mu = e / (2 * (1 + nu))
    x = ca.SX.sym("x", 4)
    s, k, a, b = x[0], x[1], x[2], x[3]
    lever = b * k
    if axial_strain == "stretch":
        axial = e / 2 * ((s - 1)**2 * area + lever**2 * second)
    elif axial_strain == "green_lagrange":
        c = s**2 - 1   # 2 e_xx = c - 2 s (b k) z + (b k)^2 z^2; odd moments vanish
        axial = e / 8 * (c**2 * area + (4 * s**2 + 2 * c) * lever**2 * second
                         + lever**4 * fourth)
    else:
        raise ValueError(f"axial_strain: stretch or green_lagrange, got {axial_strain!r}")
    e_a, e_b = (a**2 - 1) / 2, (b**2 - 1) / 2
    transverse = area / 2 * ((lam + 2 * mu) * (e_a**2 + e_b**2) + 2 * lam * e_a * e_b)
    free = [0, 1, 2, 3] if section_stretch else [0, 1]
    potential = axial + transverse - moment * k
    gradient = ca.gradient(potential, x)[free]
    function = ca.Function("director_rod", [x], [gradient, ca.jacobian(gradient, x)[:, free]])
    state = np.array([1.0, moment / (e * second), 1.0, 1.0])
    for _ in range(100):
        g, h = (np.array(v) for v in function(state))
        step = np.linalg.solve(h, g.ravel())
        state[free] -= step
        if np.max(np.abs(step)) <= 1e-15 * np.max(np.abs(state)):
            break
    return circular_arc_tip(state[1] / state[0], state[0] * length), state


def director_rod_chain_tip(moment: float, youngs_modulus: float, poissons_ratio: float,
                           outer_radii: np.ndarray, inner_radii: np.ndarray,
                           segment_lengths: np.ndarray, axial_strain: str = "stretch"
                           ) -> np.ndarray:
    """Tip (3,) [m] of a stepped director rod under the end moment [N m]: every segment
    carries the same moment and no force, so each is the arc of
    :func:`director_rod_arc_tip` for its section (curvature k / s per arc length, length
    s l); the junctions between sections, one element long in a mesh, vanish under
    refinement. Radii and lengths [m] per segment."""
    curvatures, lengths = [], []
    for outer, inner, length in zip(outer_radii, inner_radii, segment_lengths):
        _, (stretch, curvature, _, _) = director_rod_arc_tip(
            moment, youngs_modulus, poissons_ratio, outer, inner, length, axial_strain)
        curvatures.append(curvature / stretch)
        lengths.append(stretch * length)
    return chain_of_arcs_tip(np.array(curvatures), np.array(lengths))


def elastica_tip_force(force: float, length: float, bending_stiffness: float,
                       axial_stiffness: float | None = None,
                       shear_stiffness: float | None = None) -> np.ndarray:
    """Tip (3,) [m] of a cantilever under a dead tip force ``force`` [N] along -z.

    Solves the (extensible when axial_stiffness EA [N] is given, shearable when
    shear_stiffness GA [N] is: Reissner's planar rod) elastica in the section angle phi:
    EI phi'' = -F x', x' = (1 + eps) cos phi + gamma sin phi, z' = -(1 + eps) sin phi
    + gamma cos phi, with the section's axial and shear strains eps = F sin phi / EA and
    gamma = -F cos phi / GA, phi(0) = 0, x(0) = z(0) = 0, phi'(L) = 0, by scipy's
    collocation BVP solver to a relative tolerance of 1e-10, continued in the load from
    F = EI / L^2 in doublings.
    """
    s = np.linspace(0.0, length, 201)
    guess = None
    # Continuation in the load from the small-deflection regime: beyond alpha ~ 10 the
    # collocation solver needs a start near the large-deflection shape.
    start = min(abs(force), bending_stiffness / length**2)
    steps = max(1, int(np.ceil(np.log2(abs(force) / start)))) if start > 0 else 1
    for level in np.geomspace(start, abs(force), steps + 1)[1:] if steps > 1 else [force]:
        solution = _elastica(np.sign(force) * level if force else 0.0, length,
                             bending_stiffness, axial_stiffness, shear_stiffness, s, guess)
        guess = solution.sol(s)
    end = solution.sol(length)
    return np.array([end[2], 0.0, end[3]])


def _elastica(force, length, bending_stiffness, axial_stiffness, shear_stiffness, s, guess):
    f_ei = force / bending_stiffness

    def rhs(s, y):
        phi, kappa = y[0], y[1]
        lam = 1.0 if axial_stiffness is None else 1.0 + force * np.sin(phi) / axial_stiffness
        gamma = 0.0 if shear_stiffness is None else -force * np.cos(phi) / shear_stiffness
        dx = lam * np.cos(phi) + gamma * np.sin(phi)
        dz = -lam * np.sin(phi) + gamma * np.cos(phi)
        return np.vstack([kappa, -f_ei * dx, dx, dz])

    def bc(ya, yb):
        return np.array([ya[0], ya[2], ya[3], yb[1]])

    if guess is None:
        # Small-deflection shape as the first guess: phi = F/(EI) (L s - s^2 / 2).
        phi = f_ei * (length * s - s**2 / 2)
        guess = np.vstack([phi, f_ei * (length - s), s,
                           -f_ei * (length * s**2 / 2 - s**3 / 6)])
    solution = solve_bvp(rhs, bc, s, guess, tol=1e-10, max_nodes=200000)
    if not solution.success:
        raise RuntimeError(f"elastica BVP did not converge: {solution.message}")
    return solution


def elastica_follower_tip_force(force: float, length: float, bending_stiffness: float,
                                axial_stiffness: float | None = None) -> np.ndarray:
    """Tip (3,) [m] of a cantilever along +x under a tip force ``force`` [N] that follows
    the tip section: along -n3, n3 the section's normal in the x-z plane (-z before it
    bends), so it stays normal to the tip's tangent.

    The (extensible when EA [N] is given) elastica in the section angle phi, with the
    tip angle phi_L an unknown parameter: the force is F = -P (sin phi_L, cos phi_L) in
    (x, z), the same in every section; EI phi'' = F_z x' - F_x z', x' = lam cos phi, z' =
    -lam sin phi, lam = 1 + (F_x cos phi - F_z sin phi) / EA; phi(0) = x(0) = z(0) = 0,
    phi'(L) = 0, phi(L) = phi_L; scipy's collocation BVP solver to a relative tolerance
    of 1e-10, continued in the load from EI / L^2 in doublings. Written for the
    follower-force test, independent of the ANCF code.
    """
    s = np.linspace(0.0, length, 201)
    guess, tip_angle = None, 0.0
    start = min(abs(force), bending_stiffness / length**2)
    steps = max(1, int(np.ceil(np.log2(abs(force) / start)))) if start > 0 else 1
    for level in np.geomspace(start, abs(force), steps + 1)[1:] if steps > 1 else [force]:
        solution = _follower_elastica(np.sign(force) * level if force else 0.0, length,
                                      bending_stiffness, axial_stiffness, s, guess,
                                      tip_angle)
        guess, tip_angle = solution.sol(s), float(solution.p[0])
    end = solution.sol(length)
    return np.array([end[2], 0.0, end[3]])


def _follower_elastica(force, length, bending_stiffness, axial_stiffness, s, guess,
                       tip_angle):
    def rhs(s, y, p):
        phi, kappa = y[0], y[1]
        f_x, f_z = -force * np.sin(p[0]), -force * np.cos(p[0])
        lam = 1.0 if axial_stiffness is None else \
            1.0 + (f_x * np.cos(phi) - f_z * np.sin(phi)) / axial_stiffness
        dx, dz = lam * np.cos(phi), -lam * np.sin(phi)
        return np.vstack([kappa, (f_z * dx - f_x * dz) / bending_stiffness, dx, dz])

    def bc(ya, yb, p):
        return np.array([ya[0], ya[2], ya[3], yb[1], yb[0] - p[0]])

    if guess is None:
        f_ei = force / bending_stiffness
        phi = f_ei * (length * s - s**2 / 2)
        guess = np.vstack([phi, f_ei * (length - s), s,
                           -f_ei * (length * s**2 / 2 - s**3 / 6)])
        tip_angle = float(phi[-1])
    solution = solve_bvp(rhs, bc, s, guess, p=[tip_angle], tol=1e-10, max_nodes=200000)
    if not solution.success:
        raise RuntimeError(f"follower elastica BVP did not converge: {solution.message}")
    return solution


def _hat(v: np.ndarray) -> np.ndarray:
    return np.array([[0.0, -v[2], v[1]], [v[2], 0.0, -v[0]], [-v[1], v[0], 0.0]])


def cosserat_tendon_tip(tendons, length: float, axial_stiffness: float,
                        bending_stiffness: float, torsional_stiffness: float,
                        rotation: np.ndarray | None = None) -> np.ndarray:
    """Tip (3,) [m] of a clamped, initially straight, unshearable, extensible Cosserat rod
    actuated by frictionless tendons (Rucker and Webster, IEEE T-RO 27(6), 2011).

    ``tendons``: (tension [N], termination [m], routing) with routing(s) -> (y, z, y', z')
    the tendon's section coordinates [m] and their arc derivatives [-] in the body
    frame (body x along the rod). The rod: p' = R v, R' = R [u]x with v = (1 + eps) e1,
    n = R EA eps e1 + shear reaction, m = R diag(GJ, EI, EI) u, all per reference arc s.

    Rucker and Webster's tendon loads are distributed along the rod and their
    termination loads close the tip; summing them over the distal part [s, L] of rod and
    tendons, only each tendon's tension at the cut remains: the distal free body is in
    equilibrium under the rod's internal force and moment and, per tendon still running,
    the tension T pulling towards the base along the tendon's tangent t_i at its point
    R r_i off the centre line. So n(s) = -sum T t_i and m(s) = -sum T (R r_i) x t_i, with
    R^T t_i = w_i / |w_i|, w_i = v + u x r_i + r_i' (Rucker and Webster's Eq. 9): at each
    s the axial and moment balances are four equations for (eps, u), solved by Newton,
    and the clamp conditions make the rest an initial-value problem, integrated by
    scipy's DOP853 to rtol 1e-11 piecewise between terminations.
    """
    from scipy.integrate import solve_ivp

    stiffness = np.array([torsional_stiffness, bending_stiffness, bending_stiffness])
    e1 = np.array([1.0, 0.0, 0.0])

    def strains(s, active, guess):
        geometry = [(t, np.array([0.0, *route(s)[:2]]), np.array([0.0, *route(s)[2:]]))
                    for t, _, route in active]

        def balance(x):
            eps, u = x[0], x[1:]
            out = np.concatenate([[axial_stiffness * eps], stiffness * u])
            jac = np.diag(np.concatenate([[axial_stiffness], stiffness]))
            for tension, r, r_s in geometry:
                w = (1 + eps) * e1 + np.cross(u, r) + r_s
                size = np.linalg.norm(w)
                t = w / size
                dt_dw = (np.eye(3) - np.outer(t, t)) / size
                dw = np.column_stack([e1, -_hat(r)])          # d w / d(eps, u)
                out[0] += tension * t[0]
                out[1:] += tension * np.cross(r, t)
                jac[0] += tension * (dt_dw @ dw)[0]
                jac[1:] += tension * _hat(r) @ dt_dw @ dw
            return out, jac

        x = guess.copy()
        for _ in range(50):
            f, jac = balance(x)
            dx = np.linalg.solve(jac, -f)
            x += dx
            if np.max(np.abs(dx)) < 1e-15:
                break
        return x

    state_guess = [np.zeros(4)]

    def rhs(s, y, active):
        rot = y[3:].reshape(3, 3)
        x = strains(s, active, state_guess[0])
        state_guess[0] = x
        return np.concatenate([rot @ ((1 + x[0]) * e1), (rot @ _hat(x[1:])).ravel()])

    y = np.concatenate([np.zeros(3), (np.eye(3) if rotation is None else rotation).ravel()])
    stops = sorted({float(t[1]) for t in tendons} | {length})
    s0 = 0.0
    for s1 in stops:
        active = [t for t in tendons if t[1] >= s1 - 1e-12]
        solution = solve_ivp(rhs, (s0, s1), y, method="DOP853", rtol=1e-11, atol=1e-13,
                             args=(active,))
        if not solution.success:
            raise RuntimeError(f"Cosserat tendon IVP: {solution.message}")
        y, s0 = solution.y[:, -1], s1
    return y[:3]
