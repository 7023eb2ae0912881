"""The stability of equilibria (issue 34) against Euler's column and the elastica's
post-buckled shape (closed forms), a column under its own weight (Greenhill's critical
load), and a contact that holds."""
import numpy as np
import pytest
from scipy.optimize import brentq
from scipy.special import ellipe, ellipk

from ancf_opt.statics.banded import dense_tangent, positive_definite, symmetric_upper
from ancf_opt.contact import ContactSolver, Sphere
from ancf_opt.statics.forward import ForwardSolver
from ancf_opt.scene import build_model, load_cases, parse_scene
from ancf_opt.contact.stability import equilibrium_stability

from conftest import DIAMETER, LENGTH, YOUNG, scene_dict

RADIUS = DIAMETER / 2
EI = YOUNG * np.pi * RADIUS**4 / 4
EULER = np.pi**2 * EI / (4 * LENGTH**2)
"""Euler's critical tip load of a clamped-free column [N]."""


def column(elements: int = 16, lateral: float = 0.0, **changes):
    """(model, solver, loads) of the shipped rod along +x clamped at x = 0 with a tip
    force along -x (magnitude 1 N, scaled by the loads vector) and a lateral one along z."""
    scene = parse_scene(scene_dict(
        mesh={"elements": elements},
        loads=[{"kind": "force", "node": "tip", "direction": [-1, 0, 0], "magnitude": 1.0},
               {"kind": "force", "node": "tip", "direction": [0, 0, 1], "magnitude": 1.0}],
        cases={"parameter": "s", "values": [1.0]}, **changes))
    model = build_model(scene)
    return model, ForwardSolver(model, scene.solver), scene


def axial(p: float, lateral: float = 0.0) -> np.ndarray:
    return np.array([-p, 0.0, 0.0, 0.0, 0.0, lateral])


def test_a_straight_column_loses_stability_at_eulers_load():
    """The smallest scaled eigenvalue of the straight column is linear in the load and
    crosses zero at pi^2 EI / (4 L^2) (16 elements: measured 4e-4 above it)."""
    model, solver, _ = column()
    values = {}
    for factor in (0.98, 1.02):
        result = solver.solve(axial(factor * EULER))
        assert result.converged
        assert np.max(np.abs(result.nodal_coordinates[2::12])) < 1e-12   # still straight
        values[factor] = equilibrium_stability(model, result)
    assert values[0.98].kind == "stable" and values[1.02].kind == "unstable"
    critical = 0.98 + 0.04 * values[0.98].smallest_eigenvalue / (
        values[0.98].smallest_eigenvalue - values[1.02].smallest_eigenvalue)
    assert critical == pytest.approx(1.0, abs=2e-3)


def test_the_load_path_says_where_it_became_unstable():
    """Three times Euler's load, straight: the first load step (1.5x) is already past
    it, and the path and the equilibrium say so; below it nothing is flagged."""
    model, solver, _ = column()
    above = solver.solve(axial(3 * EULER))
    assert above.converged and above.unstable_at == pytest.approx(0.5)
    assert equilibrium_stability(model, above).kind == "unstable"
    below = solver.solve(axial(0.9 * EULER))
    assert below.converged and below.unstable_at is None


def elastica_tip(load: float) -> tuple[float, float]:
    """(axial, lateral) tip position [m] of the inextensible clamped-free elastica under
    an axial tip load ``load`` [N] above Euler's: K(k^2) = L sqrt(P / EI), the tip
    x = (2 E(k^2) - K(k^2)) / lambda, y = 2 k / lambda."""
    lam = np.sqrt(load / EI)
    k = brentq(lambda k: ellipk(k * k) - LENGTH * lam, 1e-9, 1 - 1e-12)
    return (2 * ellipe(k * k) - ellipk(k * k)) / lam, 2 * k / lam


def test_the_post_buckled_column_is_stable_and_on_the_elastica():
    """1.5x Euler's load: pushed sideways (by 0.3 of the load) and released, the column
    settles on the buckled branch, stable, with its tip on the inextensible elastica's
    (measured 1.3e-4 L on 32 elements; the axial strain is 6e-4); held straight it is
    unstable."""
    model, solver, _ = column(32)
    load = 1.5 * EULER
    pushed = solver.solve(axial(load, 0.3 * load))
    released = solver.solve(axial(load), initial=pushed)
    assert released.converged, released.status
    x_ref, z_ref = elastica_tip(load)
    tip = released.nodal_coordinates[-12:-9]
    assert abs(tip[2]) > 0.3 * LENGTH   # buckled, not straight
    assert tip[0] == pytest.approx(x_ref, abs=5e-4 * LENGTH)
    assert abs(tip[2]) == pytest.approx(z_ref, abs=5e-4 * LENGTH)
    assert equilibrium_stability(model, released).kind == "stable"
    straight = solver.solve(axial(load))
    assert np.max(np.abs(straight.nodal_coordinates[2::12])) < 1e-12
    assert equilibrium_stability(model, straight).kind == "unstable"


def test_a_column_upright_under_its_own_weight_buckles_at_greenhills_load():
    """Greenhill: a clamped-free column under its own weight q [N/m] buckles at
    q L^3 / EI = 7.837. Upright and straight: stable at 0.9 of it, unstable at 1.1."""
    density = 1200.0
    mass_per_length = density * np.pi * RADIUS**2
    critical_g = 7.837 * EI / (mass_per_length * LENGTH**3)
    kinds = []
    for factor in (0.9, 1.1):
        scene = parse_scene(scene_dict(
            mesh={"elements": 16},
            loads=[{"kind": "gravity", "direction": [-1, 0, 0],
                    "magnitude": factor * critical_g}],
            cases={"parameter": "s", "values": [1.0]}))
        model = build_model(scene)
        result = ForwardSolver(model, scene.solver).solve(load_cases(scene)[0].loads)
        assert result.converged
        kinds.append(equilibrium_stability(model, result).kind)
    assert kinds == ["stable", "unstable"]


@pytest.mark.parametrize("at, gap", [(0.5, 0.5), (0.02, 0.2), (0.5, 0.1)],
                         ids=["far: the plain path", "near the clamp: the contact path",
                              "near mid-column: the contact path stops"])
def test_a_load_path_among_obstacles_says_where_it_became_unstable(at, gap):
    """Three times Euler's load beside a ball at ``at`` L along the column and ``gap`` L
    from it, never touched. Far from it the plain solver's path (its flag was dropped by
    the contact solver); near the clamp the contact iteration's, whose steps past Euler's
    load have an indefinite tangent and no held contact; near mid-column the contact
    iteration cannot follow the unstable branch and stops at Euler's load, saying so.
    Below Euler's load nothing is flagged."""
    model, _, scene = column(8)
    ball = 0.02 * LENGTH
    solver = ContactSolver(model, scene.solver, (Sphere(
        (at * LENGTH, 0.0, RADIUS + gap * LENGTH + ball), ball),))
    above = solver.solve(axial(3 * EULER))
    if gap < 0.2:
        assert not above.converged and above.load_factor == pytest.approx(1 / 3, abs=1e-3)
        assert "lost its stability: the load path passes a fold or a bifurcation" in \
            above.status
    else:
        assert above.converged and not above.contact.active.any()
        assert above.unstable_at is not None and above.unstable_at <= 0.5 + 1e-12
        assert equilibrium_stability(model, above).kind == "unstable"
    below = solver.solve(axial(0.9 * EULER))
    assert below.converged and below.unstable_at is None


def test_a_held_contact_stiffens_the_equilibrium():
    """A ball propping the tip of a cantilever bent onto it: the contact is held, the
    equilibrium stable, and stiffer on the motions that keep it closed than the free
    cantilever."""
    model, solver, scene = column(8)
    ball = 1e-3
    props = ContactSolver(model, scene.solver, (Sphere((LENGTH, 0.0, -(RADIUS + ball)),
                                                       ball),))
    pressed = props.solve(np.array([0.0, 0.0, 0.0, 0.0, 0.0, -1e-3]))
    assert pressed.converged and pressed.contact.active.any()
    held = equilibrium_stability(model, pressed)
    free = equilibrium_stability(model, solver.solve(np.zeros(6)))
    assert held.kind == "stable" and held.held >= 1
    assert held.smallest_eigenvalue > free.smallest_eigenvalue


def test_the_stability_of_a_turned_column_is_the_columns():
    """The base (and with it the body-frame loads) turned by 50 deg about an oblique
    axis: the same smallest eigenvalue to 1e-9 of itself, below and above Euler's load
    (the turned scene is solved on the 3D element, the unturned one on the planar)."""
    axis = np.array([1.0, 2.0, 2.0]) / 3.0
    angle = np.radians(50.0)
    cross = np.array([[0, -axis[2], axis[1]], [axis[2], 0, -axis[0]], [-axis[1], axis[0], 0]])
    turn = np.eye(3) + np.sin(angle) * cross + (1 - np.cos(angle)) * cross @ cross
    plain_model, plain, _ = column()
    turned_model, turned, _ = column(base={"rotation": turn.tolist()})
    assert plain.planar and not turned.planar
    for factor in (0.5, 1.5):
        loads = axial(factor * EULER)
        # The loads vector holds the forces in the structure frame: turned with the base.
        turned_loads = (loads.reshape(-1, 3) @ turn.T).ravel()
        values = [equilibrium_stability(m, s.solve(u)).smallest_eigenvalue
                  for m, s, u in ((plain_model, plain, loads),
                                  (turned_model, turned, turned_loads))]
        assert values[1] == pytest.approx(values[0], rel=1e-9)


def test_the_banded_null_space_test_agrees_with_the_dense_eigenproblem():
    """positive_definite_on: a band with negative directions, held by rows within the
    band. Where every negative direction is held (the null-space eigenvalue positive) it
    says True; where one is free, False; a row wider than the band is left out, which
    frees its direction again (False: the dense test decides)."""
    from ancf_opt.statics.banded import positive_definite_on
    n, b = 30, 4
    rng = np.random.default_rng(2)
    dense = np.diag(rng.uniform(1.0, 2.0, n))
    for k in range(n - 1):
        dense[k, k + 1] = dense[k + 1, k] = 0.1
    dense[10, 10] = dense[20, 20] = -0.5       # two unstable directions
    band = np.zeros((3 * b + 1, n))
    rows, cols = np.nonzero(dense)
    band[2 * b + rows - cols, cols] = dense[rows, cols]
    d = rng.uniform(0.5, 2.0, n)

    def row(*at):
        r = np.zeros(n)
        r[list(at)] = rng.uniform(0.5, 1.0, len(at))
        return r

    def on_null_space(c):
        _, singular, vt = np.linalg.svd(c * d)
        null = vt[int(np.sum(singular > 1e-12)):].T
        scaled = d[:, None] * dense * d
        return np.linalg.eigvalsh(null.T @ scaled @ null)[0]

    held = np.array([row(10), row(20)])
    assert on_null_space(held) > 0 and positive_definite_on(band, b, d, held)
    one = held[:1]
    assert on_null_space(one) < 0 and not positive_definite_on(band, b, d, one)
    wide = np.array([row(10, 16), row(16), row(20)])   # 10 to 16: wider than the band
    assert on_null_space(wide) > 0 and not positive_definite_on(band, b, d, wide)
    assert not positive_definite_on(band, b, d, np.zeros((0, n)))   # nothing held


def test_the_symmetric_band_is_the_dense_symmetric_part_and_its_definiteness():
    """symmetric_upper against the dense D (A + A^T) / 2 D of a random non-symmetric band,
    and positive_definite against its smallest eigenvalue, either sign."""
    n, b = 40, 5
    rng = np.random.default_rng(1)
    band = rng.standard_normal((3 * b + 1, n))
    dense = dense_tangent(band, b)
    band = np.zeros_like(band)
    rows, cols = np.nonzero(dense)
    band[2 * b + rows - cols, cols] = dense[rows, cols]
    d = rng.uniform(0.5, 2.0, n)
    symmetric = d[:, None] * 0.5 * (dense + dense.T) * d
    upper = symmetric_upper(band, b, d)
    for offset in range(b + 1):
        assert np.allclose(upper[b - offset, offset:],
                           np.diagonal(symmetric, offset), atol=1e-15)
    for shift in (-1.0, 1.0):
        smallest = np.linalg.eigvalsh(0.5 * (dense + dense.T))[0]
        moved = band.copy()
        moved[2 * b] += shift * abs(smallest) * 2 - smallest   # the diagonal
        expected = np.linalg.eigvalsh(0.5 * (dense + dense.T) + (
            shift * abs(smallest) * 2 - smallest) * np.eye(n))[0] > 0
        assert positive_definite(moved, b, d) == expected


def test_a_held_contact_inside_an_element_is_the_constrained_generalized_eigenproblem():
    """A ball under element 7 of 16 (xi = 0.8, a rolling contact whose rows reach the
    nodes' gradients) pressed by a tip force: the reported eigenvalue is min p^T K p /
    p^T D^-2 p over the motions p that keep the contact closed, solved here apart from
    the module as scipy's generalized symmetric eigenproblem on an unscaled null space."""
    from scipy.linalg import eigh, null_space
    from ancf_opt.contact.gaps import linearized_gaps
    from ancf_opt.contact.rolling import add_contact_tangent, follow
    from ancf_opt.contact.stability import scaling

    model, _, scene = column(16)
    ball = 2e-3
    props = ContactSolver(model, scene.solver,
                          (Sphere((0.17, 0.0, -(RADIUS + ball)), ball),))
    result = props.solve(np.array([0.0, 0.0, 0.0, 0.0, 0.0, -1e-3]))
    assert result.converged and result.contact.active.any()
    reported = equilibrium_stability(model, result)
    p, u = result.free_coordinates, result.loads
    _, band = model.residual_and_tangent(p, u, model.stresses(result.nodal_coordinates))
    contact = result.contact
    following = follow(model, contact.points, contact.obstacles, p, contact.forces.ravel())
    constraints = linearized_gaps(contact.obstacles, following.points, p)
    add_contact_tangent(band, model.half_bandwidth, following, constraints)
    jacobian = constraints.jacobian[following.forces > 0]
    assert np.any(jacobian[:, ~model.free_position_mask] != 0)   # gradients in the rows
    tangent = dense_tangent(band, model.half_bandwidth)
    d, unit = scaling(model)
    z = null_space(jacobian)
    smallest = eigh(z.T @ (0.5 * (tangent + tangent.T)) @ z, z.T @ (z / d[:, None] ** 2),
                    eigvals_only=True)[0] / unit
    assert reported.held >= 1 and reported.kind == "stable"
    assert reported.smallest_eigenvalue == pytest.approx(smallest, rel=1e-8)
