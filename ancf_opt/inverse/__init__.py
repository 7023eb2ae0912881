"""Inverse statics: the cable moments (Sections 5, 6.3) or cable tensions that put the
robot's tip on a target.

The problem (:mod:`.problem`: actuation, bounds, settings) is kept apart from the solvers
(:mod:`.solver`, which dispatches to the reduced-space method of :mod:`.reduced` and to
the full-space NLP and ISM of :mod:`.nlp`); results are the records of :mod:`.result`.
"""
from .problem import (METHODS, ActuatorBounds, Actuation, CableActuation, InverseProblem,
                      InverseSettings, Method, Weights)
from .result import InverseResult, NlpState, Outcome
from .solver import InverseSolver

__all__ = ["METHODS", "ActuatorBounds", "Actuation", "CableActuation", "InverseProblem", "InverseResult",
           "InverseSettings", "InverseSolver", "Method", "NlpState", "Outcome", "Weights"]
