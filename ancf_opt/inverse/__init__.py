"""Inverse statics: the cable moments (Sections 5, 6.3) or cable tensions that put the
robot's tip on a target.

The problem (:mod:`.problem`: actuation, bounds, settings) is kept apart from the solvers
(:mod:`.solver`, which dispatches to Newton with the tip as a constraint, :mod:`.newton`,
the default; the reduced-space least squares of :mod:`.reduced`; the full-space NLP of
:mod:`.full_space` and :mod:`.nlp`; the ISM), all on the equilibrium map of
:mod:`.equilibria`; results are the records of :mod:`.result`, verdicts :mod:`.verdict`.
May import the layers below it: :mod:`ancf_opt.core` up to :mod:`ancf_opt.contact`, and
:mod:`ancf_opt.targets`.
"""
from .problem import (METHODS, WITH_CONTACT, ActuatorBounds, Actuation, CableActuation,
                      InverseProblem, InverseSettings, Method, Weights)
from .result import InverseResult, NlpState, Outcome, SecondStart
from .solver import InverseSolver

__all__ = ["METHODS", "WITH_CONTACT", "ActuatorBounds", "Actuation", "CableActuation",
           "InverseProblem", "InverseResult", "SecondStart", "InverseSettings",
           "InverseSolver", "Method", "NlpState", "Outcome", "Weights"]
