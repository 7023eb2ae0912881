"""The discretized robot: a mesh of elements, its boundary conditions and loads, and the
back ends that evaluate it.

Owns :class:`.beam.BeamModel` (numbers: reference coordinates, element properties, what
is held, the loads), the dof map e = held + W p and the tangent's band (:mod:`.dofs`),
the loads as batches of terms (:mod:`.load_terms`), how element functions are evaluated
(:mod:`.evaluation`, compiled by :mod:`.codegen`), the back ends that assemble residual
and tangent from them (:mod:`.assembly`, numeric; :mod:`.symbolic`, CasADi), the planar
element (:mod:`.planar`), strains at material points (:mod:`.strain`) and the drawn
paths of cables and discs (:mod:`.drawing`). The back ends take the dof map, the load
terms and the evaluated functions as data, not the model. May import
:mod:`ancf_opt.core`, :mod:`ancf_opt.element` and :mod:`ancf_opt.loads`.
"""
from .beam import BeamModel, Load, centre_line_at

__all__ = ["BeamModel", "Load", "centre_line_at"]
