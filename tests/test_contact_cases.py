"""Contact in forward statics on three textbook cases of a slender rod (issue 33), each
against an independent solve_bvp reference with the contact's place as an unknown
(ancf_opt/validation/contact_cases.py, ancf_opt/validation/contact.py): a rod pressed
over a knife edge at large deflection (a point contact that rolls along the rod), a rod
clamped lying on a plane and lifted by a tip moment against a tip force (it lies flat up
to a lift-off point), and a rod wrapped over a cylinder by a tip force. L = 0.4 m,
D = 2 mm, E = 100 GPa, structural model; every case at 16, 32, 64 and 128 elements, and
turned by 30 deg about the robot's axis with its obstacle."""
import numpy as np
import pytest

from ancf_opt.contact import Capsule, ContactSolver, HalfSpace
from ancf_opt.scene import build_model, load_cases, parse_scene
from ancf_opt.validation.contact import cylinder_wrap
from ancf_opt.validation.contact_cases import knife_edge, plane_lift_off

from test_contact import clamp_reaction

LENGTH, DIAMETER, YOUNG = 0.4, 2e-3, 100e9
RADIUS = DIAMETER / 2
EI = YOUNG * np.pi * RADIUS**4 / 4
EA = YOUNG * np.pi * RADIUS**2
MESHES = (16, 32, 64, 128)


def turn_about_axis(degrees: float) -> np.ndarray:
    """The rotation about the robot's axis (structure x, the unturned body x)."""
    c, s = np.cos(np.radians(degrees)), np.sin(np.radians(degrees))
    return np.array([[1.0, 0.0, 0.0], [0.0, c, -s], [0.0, s, c]])


def tip_force(force):
    return {"kind": "force", "node": "tip", "direction": [0, 0, -1], "magnitude": force}


KNIFE_FORCE, KNIFE_CENTRE, KNIFE_RADIUS = 4.0, (0.2, -0.004), 2e-3
LIFT_FORCE, LIFT_MOMENT = 4.0, 0.65
WRAP_FORCE, WRAP_RADIUS, WRAP_X, WRAP_CLEARANCE = 10.0, 0.15, 0.12, 5e-3
WRAP_Z = -(WRAP_RADIUS + RADIUS + WRAP_CLEARANCE)


def obstacles(name: str, turn: np.ndarray):
    """The case's obstacle turned by ``turn`` (3, 3) about the base."""
    if name == "knife edge":
        centre = np.array([KNIFE_CENTRE[0], 0.0, KNIFE_CENTRE[1]])
        return (Capsule(tuple(turn @ (centre - [0, 1, 0])), tuple(turn @ (centre + [0, 1, 0])),
                        KNIFE_RADIUS),)
    if name == "lift-off":
        return (HalfSpace(tuple(turn @ [0.0, 0.0, -RADIUS]), tuple(turn @ [0.0, 0.0, 1.0])),)
    centre = np.array([WRAP_X, 0.0, WRAP_Z])
    return (Capsule(tuple(turn @ (centre - [0, 1, 0])), tuple(turn @ (centre + [0, 1, 0])),
                    WRAP_RADIUS),)


def loads(name: str) -> list:
    if name == "knife edge":
        return [tip_force(KNIFE_FORCE)]
    if name == "lift-off":
        # The couple about -body y curls the end up, away from the plane.
        return [tip_force(LIFT_FORCE), {"kind": "moment", "node": "tip",
                                        "direction": [0, -1, 0], "magnitude": LIFT_MOMENT}]
    return [tip_force(WRAP_FORCE)]


@pytest.fixture(scope="module")
def references():
    """(tip (3,) [m], contact resultant (3,) [N]) of every case, from the references."""
    knife = knife_edge(KNIFE_FORCE, LENGTH, EI, EA, KNIFE_RADIUS + RADIUS, KNIFE_CENTRE)
    lift = plane_lift_off(LIFT_FORCE, LIFT_MOMENT, LENGTH, EI, EA)
    wrap = cylinder_wrap(WRAP_FORCE, LENGTH, EI, EA, WRAP_RADIUS + RADIUS, (WRAP_X, WRAP_Z))
    return {"knife edge": (knife.tip, knife.contact_force),
            "lift-off": (lift.tip, lift.contact_force),
            "wrap": (wrap.tip, wrap.contact_force)}


def solve(name: str, elements: int, turn: np.ndarray = np.eye(3)):
    scene = parse_scene({
        "name": name.replace(" ", "_"),
        "material": {"youngs_modulus": YOUNG, "poissons_ratio": 0.3},
        "geometry": {"length": LENGTH, "outer_diameter": DIAMETER},
        "mesh": {"elements": elements}, "boundary": {"clamp": [1]},
        "base": {"rotation": turn.tolist()}, "elastic": {"model": "structural"},
        "loads": loads(name), "cases": {"parameter": "s", "values": [1.0]},
        "solver": {"compile": True}})
    model = build_model(scene)
    solver = ContactSolver(model, scene.solver, obstacles(name, turn))
    result = solver.solve(load_cases(scene)[0].loads)
    assert result.converged, f"{name}, {elements} elements: {result.status}"
    return scene, model, result


CASES = ("knife edge", "lift-off", "wrap")
TIP_BOUNDS = {16: 1.5e-4, 32: 5e-5, 64: 5e-6, 128: 1e-6}
"""Tip error / L allowed (measured: knife edge 1.1e-4, 6.0e-6, 1.0e-6, 1.0e-7; lift-off
1.1e-4, 3.6e-5, 1.0e-6, 2.3e-7; wrap 7.1e-5, 2.5e-5, 2.6e-6, 6.5e-7)."""


@pytest.fixture(scope="module")
def solutions():
    return {(name, n): solve(name, n) for name in CASES for n in MESHES}


@pytest.mark.parametrize("name", CASES)
def test_every_case_converges_on_every_mesh_to_the_reference(name, references, solutions):
    """At 16, 32, 64 and 128 elements: converged, the tip within TIP_BOUNDS of the
    reference (1e-4 L at 32 elements as the issue asks, and below), an observed order of
    at least 2 from 32 to 128 elements, complementarity below 1e-10, the smallest gap
    over the whole centre line above -1e-10 L (the projection, apart from the solver),
    and the clamp reaction balancing the applied and contact forces to 1e-6 of the
    applied force."""
    tip_reference, _ = references[name]
    errors = []
    for n in MESHES:
        scene, model, result = solutions[name, n]
        error = np.linalg.norm(result.nodal_coordinates[-12:-9] - tip_reference) / LENGTH
        assert error <= TIP_BOUNDS[n], f"{name}, {n} elements: tip {error:.3g} L"
        errors.append(error)
        contact = result.contact
        assert contact.complementarity <= 1e-10
        assert contact.smallest_gap >= -1e-10 * LENGTH
        applied = np.array([0.0, 0.0, -{"knife edge": KNIFE_FORCE, "lift-off": LIFT_FORCE,
                                         "wrap": WRAP_FORCE}[name]])
        balance = clamp_reaction(model, result) + applied + contact.resultant
        assert np.linalg.norm(balance) <= 1e-6 * np.linalg.norm(applied)
    order = np.log2(errors[1] / errors[3]) / 2
    assert order >= 2.0, f"{name}: observed order {order:.2f} from 32 to 128 elements"


@pytest.mark.parametrize("name, bound", [("knife edge", 5e-5), ("lift-off", 2e-6),
                                         ("wrap", 1e-5)])
def test_the_contact_resultant_converges_to_the_references(name, bound, references,
                                                           solutions):
    """The resultant of the contact forces at 128 elements against the reference's,
    relative (measured 7.3e-6, 4.3e-7, 1.1e-6; the lift-off's is exactly the tip force)."""
    _, force_reference = references[name]
    _, _, result = solutions[name, 128]
    assert np.linalg.norm(result.contact.resultant - force_reference) \
        <= bound * np.linalg.norm(force_reference)


@pytest.mark.parametrize("name", CASES)
def test_every_case_turned_about_the_axis_is_the_turned_answer(name, solutions):
    """Base, loads (in the body frame) and obstacle turned 30 deg about the robot's axis,
    at 32 elements: the turned tip (measured 1e-13 to 1e-12 L) and contact resultant."""
    turn = turn_about_axis(30.0)
    _, _, straight = solutions[name, 32]
    _, _, turned = solve(name, 32, turn)
    assert np.linalg.norm(turned.nodal_coordinates[-12:-9]
                          - turn @ straight.nodal_coordinates[-12:-9]) <= 1e-10 * LENGTH
    assert np.linalg.norm(turned.contact.resultant - turn @ straight.contact.resultant) \
        <= 1e-8 * np.linalg.norm(straight.contact.resultant)
