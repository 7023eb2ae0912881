"""Contact in forward statics on three textbook cases of a slender rod (issue 33), each
against an independent solve_bvp reference with the contact's place as an unknown
(ancf_opt/validation/contact_cases.py, ancf_opt/validation/contact.py): a rod pressed
over a knife edge at large deflection (8 N, 4.9x the force at which the fixed
candidates failed; a point contact that rolls along the rod), a rod
clamped lying on a plane and lifted by a tip moment against a tip force (it lies flat up
to a lift-off point), and a rod wrapped over a cylinder by a tip force. L = 0.4 m,
D = 2 mm, E = 100 GPa, structural model; every case at 16, 32 and 64 elements (128: slow), and
turned by 30 deg about the robot's axis with its obstacle."""
import numpy as np
import pytest

from ancf_opt.bench.contact import (ROD, TEXTBOOK, TEXTBOOK_MESHES, textbook_applied_force,
                                    textbook_reference, textbook_scene)
from ancf_opt.scene import build_model, load_cases, parse_scene, scene_solver

from test_contact import clamp_reaction

LENGTH = ROD["length"]


def turn_about_axis(degrees: float) -> np.ndarray:
    """The rotation about the robot's axis (structure x, the unturned body x)."""
    c, s = np.cos(np.radians(degrees)), np.sin(np.radians(degrees))
    return np.array([[1.0, 0.0, 0.0], [0.0, c, -s], [0.0, s, c]])


def solve(name: str, elements: int, turn: np.ndarray = np.eye(3)):
    data = textbook_scene(name, elements, turn)
    # No wall-time budget: on a loaded machine a fine mesh can take minutes, and the
    # iteration budget still ends a solve that does not converge.
    data["solver"]["time_limit_s"] = 3600.0
    scene = parse_scene(data)
    model = build_model(scene)
    result = scene_solver(scene, model).solve(load_cases(scene)[0].loads)
    assert result.converged, f"{name}, {elements} elements: {result.status}"
    return model, result


TIP_BOUNDS = {16: 3e-4, 32: 5e-5, 64: 5e-6, 128: 1e-6}
"""Tip error / L allowed (measured: knife edge at 8 N 2.0e-4, 1.6e-5, 8.0e-7, 4.4e-7;
lift-off 1.1e-4, 3.6e-5, 1.0e-6, 2.3e-7; wrap 7.1e-5, 2.5e-5, 2.6e-6); 1e-4 L at 32
elements is the issue's."""


@pytest.fixture(scope="module")
def references():
    return {name: textbook_reference(name) for name in TEXTBOOK}


MESHES = TEXTBOOK_MESHES[:-1]
"""The default run's meshes; 128 elements: test_the_knife_edge_and_the_lift_off_on_128_
elements (slow) and test_the_wrap_on_128_elements (slow, a known limit)."""


@pytest.fixture(scope="module")
def solutions():
    return {(name, n): solve(name, n) for name in TEXTBOOK for n in MESHES}


def tip_error(name, result, references) -> float:
    """|tip - reference tip| / L."""
    return float(np.linalg.norm(result.nodal_coordinates[-12:-9] - references[name][0])
                 / LENGTH)


def check_contact(name, model, result, references, elements, resultant_bound):
    """The tip within TIP_BOUNDS, complementarity below 1e-10, the smallest gap over the
    whole centre line above -1e-10 L (the projection, apart from the solver), the clamp
    reaction balancing the applied and contact forces to 1e-6 of the applied force, and
    the contact resultant within ``resultant_bound`` of the reference's (relative)."""
    error = tip_error(name, result, references)
    assert error <= TIP_BOUNDS[elements], f"{name}, {elements} elements: tip {error:.3g} L"
    contact = result.contact
    assert contact.complementarity <= 1e-10
    assert contact.smallest_gap >= -1e-10 * LENGTH
    applied = textbook_applied_force(name)
    balance = clamp_reaction(model, result) + applied + contact.resultant
    assert np.linalg.norm(balance) <= 1e-6 * np.linalg.norm(applied)
    force_reference = references[name][1]
    assert np.linalg.norm(contact.resultant - force_reference) \
        <= resultant_bound * np.linalg.norm(force_reference)


@pytest.mark.parametrize("name, resultant_bound", [("knife edge", 1e-3), ("lift-off", 1e-4),
                                                   ("wrap", 1e-3)])
def test_every_case_converges_on_every_mesh_to_the_reference(name, resultant_bound,
                                                             references, solutions):
    """At 16, 32 and 64 elements: converged and :func:`check_contact` (the resultant
    within 1e-3 / 1e-4 / 1e-3; measured on 16-64 elements at most 4.7e-4, 5.5e-5,
    6.1e-4), and an observed order of at least 2 from 32 to 64 elements (measured 4.3,
    5.2, 3.2)."""
    for n in MESHES:
        model, result = solutions[name, n]
        check_contact(name, model, result, references, n, resultant_bound)
    order = np.log2(tip_error(name, solutions[name, 32][1], references)
                    / tip_error(name, solutions[name, 64][1], references))
    assert order >= 2.0, f"{name}: observed order {order:.2f} from 32 to 64 elements"


@pytest.mark.slow
@pytest.mark.parametrize("name, resultant_bound", [("knife edge", 5e-5), ("lift-off", 2e-6)])
def test_the_knife_edge_and_the_lift_off_on_128_elements(name, resultant_bound, references):
    """At 128 elements: converged and :func:`check_contact` (the resultant measured
    1.7e-5 and 4.0e-7 of the reference's; the lift-off's is exactly the tip force), and
    an observed order of at least 2 from 32 to 128 elements (measured 2.6 and 3.6)."""
    model, result = solve(name, 128)
    check_contact(name, model, result, references, 128, resultant_bound)
    _, coarse = solve(name, 32)
    order = np.log2(tip_error(name, coarse, references) / tip_error(name, result, references)) / 2
    assert order >= 2.0, f"{name}: observed order {order:.2f} from 32 to 128 elements"


@pytest.mark.parametrize("name", TEXTBOOK)
def test_every_case_turned_about_the_axis_is_the_turned_answer(name, solutions):
    """Base, loads (in the body frame) and obstacle turned 30 deg about the robot's axis,
    at 32 elements: the turned tip (measured 6e-14 to 4e-12 L) and contact resultant (to
    1.3e-10 of itself)."""
    turn = turn_about_axis(30.0)
    _, straight = solutions[name, 32]
    _, turned = solve(name, 32, turn)
    assert np.linalg.norm(turned.nodal_coordinates[-12:-9]
                          - turn @ straight.nodal_coordinates[-12:-9]) <= 1e-10 * LENGTH
    assert np.linalg.norm(turned.contact.resultant - turn @ straight.contact.resultant) \
        <= 1e-8 * np.linalg.norm(straight.contact.resultant)


@pytest.mark.slow
@pytest.mark.xfail(reason="known limit (docs/contact.md): the wrap on 128 elements converges "
                   "or stalls at load factor 0.9999 depending on round-off (the same scene "
                   "built another way converged at the contact floor, 6.5e-7 L, in 268 "
                   "Newton iterations)", strict=False)
def test_the_wrap_on_128_elements(references):
    _, result = solve("wrap", 128)
    tip, _ = references["wrap"]
    assert np.linalg.norm(result.nodal_coordinates[-12:-9] - tip) <= 1e-6 * LENGTH
