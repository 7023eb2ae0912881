"""An independent reference for tendons through spacer discs: the subsegment Cosserat rod
of Rao, Peyron, Lilge and Burgner-Kahrs ("How to model tendon-driven continuum robots
and benchmark modelling performance", Frontiers in Robotics and AI 2021), written here
from its description, with no ANCF code.

The backbone is a clamped, initially straight, unshearable, extensible Kirchhoff rod
(body x along it, constitutive law m = R diag(GJ, EI, EI) u, n . R e1 = EA eps); the
tendons run straight between holes in rigid discs at arc positions s_k, each ending at a
disc. Cutting robot and tendons at s between two discs, the distal free body carries,
per tendon still running, only the tension T pulling along its span towards the hole
P_k of the proximal disc: its internal force and moment are n(s) = -sum T e and
m(s) = -sum T (P_{k+1} - r(s)) x e, e = (P_{k+1} - P_k) / |P_{k+1} - P_k| (the disc
forces of the subsegment model, summed over the distal discs). Given the holes, the rod is
an initial-value problem (scipy's DOP853, rtol 1e-12, span by span); the holes
P_k = r(s_k) + R(s_k) (0, y, z) are then found as the fixed point of that map, with
Anderson mixing (the configuration converges to 1e-13 m).
"""
from __future__ import annotations

import numpy as np
from scipy.integrate import solve_ivp


def _hat(v: np.ndarray) -> np.ndarray:
    return np.array([[0.0, -v[2], v[1]], [v[2], 0.0, -v[0]], [-v[1], v[0], 0.0]])


def subsegment_tendon_tip(tendons, discs, axial_stiffness: float, bending_stiffness: float,
                          torsional_stiffness: float, tolerance: float = 1e-13,
                          max_iterations: int = 500) -> np.ndarray:
    """Tip position (3,) [m] of the robot, base at the origin, body axes the structure
    axes. ``tendons``: (tension [N], termination [m] (a disc's arc position), (y, z) [m]
    its hole in every disc's section, from body y towards body z); ``discs``: the disc arc
    positions [m], increasing, the last at the robot's tip (:func:`subsegment_tendon_solution`)."""
    poses, _ = subsegment_tendon_solution(tendons, discs, axial_stiffness, bending_stiffness,
                                          torsional_stiffness, tolerance, max_iterations)
    return poses[-1][0]


def subsegment_tendon_solution(tendons, discs, axial_stiffness: float,
                               bending_stiffness: float, torsional_stiffness: float,
                               tolerance: float = 1e-13, max_iterations: int = 500):
    """The robot of :func:`subsegment_tendon_tip` solved: (poses, holes), poses the
    (position (3,) [m], rotation (3, 3)) at the base and every disc, holes[i][k] (3,) [m]
    tendon i's hole at station k (k = 0: its place in the base section)."""
    discs = np.asarray(discs, dtype=float)
    stiffness = np.array([torsional_stiffness, bending_stiffness, bending_stiffness])
    e1 = np.array([1.0, 0.0, 0.0])
    holes_local = [np.array([0.0, y, z]) for _, _, (y, z) in tendons]
    stations = np.concatenate([[0.0], discs])

    def integrate(holes):
        """The rod (positions and rotations at every station) for given hole positions
        holes[i][k] (3,) of tendon i at station k (k = 0: the base)."""
        y = np.concatenate([np.zeros(3), np.eye(3).ravel()])
        poses = [(y[:3].copy(), np.eye(3))]
        for k in range(len(discs)):
            running = [(tension, holes[i][k], holes[i][k + 1])
                       for i, (tension, end, _) in enumerate(tendons)
                       if end >= stations[k + 1] - 1e-12]
            spans = [(t, b, (b - a) / np.linalg.norm(b - a)) for t, a, b in running]
            force = -sum((t * e for t, _, e in spans), np.zeros(3))

            def rhs(s, state):
                r, rot = state[:3], state[3:].reshape(3, 3)
                moment = -sum((t * np.cross(b - r, e) for t, b, e in spans), np.zeros(3))
                u = rot.T @ moment / stiffness
                eps = (rot @ e1) @ force / axial_stiffness
                return np.concatenate([rot @ ((1 + eps) * e1), (rot @ _hat(u)).ravel()])

            solution = solve_ivp(rhs, (stations[k], stations[k + 1]), y, method="DOP853",
                                 rtol=1e-12, atol=1e-15)
            if not solution.success:
                raise RuntimeError(f"subsegment rod IVP: {solution.message}")
            y = solution.y[:, -1]
            poses.append((y[:3].copy(), y[3:].reshape(3, 3).copy()))
        return poses

    def holes_of(poses):
        return [[r + rot @ local for r, rot in poses] for local in holes_local]

    holes = holes_of([(s * e1, np.eye(3)) for s in stations])
    history: list[tuple[np.ndarray, np.ndarray]] = []
    for _ in range(max_iterations):
        poses = integrate(holes)
        new = holes_of(poses)
        x, g = np.ravel(holes), np.ravel(new)
        residual = g - x
        if np.max(np.abs(residual)) <= tolerance:
            return poses, new
        history.append((x, residual))
        history = history[-8:]
        x_next = _anderson(history) if len(history) > 1 else g
        holes = [list(h) for h in x_next.reshape(len(tendons), len(stations), 3)]
    raise RuntimeError("subsegment rod: the hole positions did not converge")


def _anderson(history: list[tuple[np.ndarray, np.ndarray]]) -> np.ndarray:
    """The Anderson-mixed next iterate of the fixed point x = x + f(x) from the last
    iterates and their residuals."""
    xs = np.array([x for x, _ in history])
    fs = np.array([f for _, f in history])
    df, dx = np.diff(fs, axis=0), np.diff(xs, axis=0)
    gamma = np.linalg.lstsq(df.T, fs[-1], rcond=None)[0]
    return xs[-1] + fs[-1] - (dx + df).T @ gamma


RAO_EXAMPLE = ((4.0, 0.2, 90.0), (2.0, 0.4, -30.0))
"""Rao et al.'s example on their benchmark robot: (tension [N], termination [m], angle
[deg] from body y towards body z) of the two tendons pulled."""
RAO_ROBOT = {"youngs_modulus": 54e9, "poissons_ratio": 0.3, "backbone_radius": 0.7e-3,
             "tendon_offset": 0.01, "length": 0.4, "discs": 20}
"""Their robot: a NiTi backbone [Pa, -, m], tendons 10 mm out, two 0.2 m segments of 10
discs each."""


def rao_stiffness() -> tuple[float, float, float]:
    """(EA [N], EI [N m^2], GJ [N m^2]) of the benchmark robot's backbone."""
    r, young = RAO_ROBOT["backbone_radius"], RAO_ROBOT["youngs_modulus"]
    area, inertia = np.pi * r**2, np.pi * r**4 / 4
    return young * area, young * inertia, young / (2 * (1 + RAO_ROBOT["poissons_ratio"])) \
        * 2 * inertia


def rao_holes(turn: float = 0.0) -> list:
    """The example's tendons for :func:`subsegment_tendon_tip`, turned by ``turn`` [deg]
    about the robot's axis."""
    r = RAO_ROBOT["tendon_offset"]
    return [(t, end, (r * np.cos(np.radians(a + turn)), r * np.sin(np.radians(a + turn))))
            for t, end, a in RAO_EXAMPLE]


def rao_scene(elements: int, disc_count: int, turn: float = 0.0) -> dict:
    """The benchmark robot as a scene (base at the origin along structure X) on
    ``elements`` elements with ``disc_count`` equal disc spans (a multiple of which every
    element ends on), the example's tendons turned by ``turn`` [deg] about the axis."""
    length = RAO_ROBOT["length"]
    discs = [round(length * k / disc_count, 12) for k in range(1, disc_count + 1)]
    return {"material": {"youngs_modulus": RAO_ROBOT["youngs_modulus"],
                         "poissons_ratio": RAO_ROBOT["poissons_ratio"]},
            "geometry": {"length": length, "outer_diameter": 2 * RAO_ROBOT["backbone_radius"]},
            "mesh": {"elements": elements}, "discs": {"at": discs, "radius": 0.012},
            "solver": {"compile": True, "step_tolerance": 1e-12, "residual_tolerance": 1e-11},
            "cables": [{"offset": RAO_ROBOT["tendon_offset"], "angle": angle + turn,
                        "guides": "discs", "termination": 1 + round(end / length * elements),
                        "tension": tension} for tension, end, angle in RAO_EXAMPLE]}


def rao_channel_tip() -> np.ndarray:
    """Tip (3,) [m] of the benchmark robot with the example's tendons in continuous
    channels (the discs' limit): the Rucker-Webster model of :mod:`.references`."""
    from .references import cosserat_tendon_tip
    routes = [(t, end, (lambda y, z: lambda s: (y, z, 0.0, 0.0))(*hole))
              for t, end, hole in rao_holes()]
    return cosserat_tendon_tip(routes, RAO_ROBOT["length"], *rao_stiffness())
