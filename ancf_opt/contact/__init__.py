"""Frictionless contact with rigid obstacles (issue 25): obstacles as signed distances
(:mod:`.obstacles`), the candidate points that carry the constraints
(:mod:`.candidates`), forward statics with contact (:mod:`.statics`, its Newton step
:mod:`.step`, the contact state :mod:`.state`) and its derivatives
(:mod:`.derivatives`), and the stability of an equilibrium with or without contact
(:mod:`.stability`). May import :mod:`ancf_opt.core`, :mod:`ancf_opt.element`,
:mod:`ancf_opt.model` and :mod:`ancf_opt.statics`."""
from .candidates import ContactPoints, default_candidates, element_minima
from .obstacles import OBSTACLE_KINDS, Box, Capsule, Distance, HalfSpace, Obstacle, Sphere
from .state import ContactResult, ContactState, contact_of
from .statics import ContactSolver, forward_solver

__all__ = ["OBSTACLE_KINDS", "Box", "Capsule", "ContactPoints", "ContactResult",
           "ContactSolver", "ContactState", "Distance", "HalfSpace", "Obstacle", "Sphere",
           "contact_of", "default_candidates", "element_minima", "forward_solver"]
