"""Frictionless contact with rigid obstacles (issue 25): obstacles as signed distances
(:mod:`.obstacles`), the candidate points that carry the constraints
(:mod:`.candidates`) and forward statics with contact (:mod:`.statics`)."""
from .candidates import ContactPoints, default_candidates, element_minima
from .obstacles import OBSTACLE_KINDS, Box, Capsule, Distance, HalfSpace, Obstacle, Sphere
from .statics import ContactResult, ContactSolver, ContactState, contact_of, forward_solver

__all__ = ["OBSTACLE_KINDS", "Box", "Capsule", "ContactPoints", "ContactResult",
           "ContactSolver", "ContactState", "Distance", "HalfSpace", "Obstacle", "Sphere",
           "contact_of", "default_candidates", "element_minima", "forward_solver"]
