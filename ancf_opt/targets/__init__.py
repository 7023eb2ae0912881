"""Target shapes for inverse statics (Section 5): B-spline curves (:mod:`.bspline`) and
the shape a tip target asks for (:mod:`.shape`). Pure geometry: may import
:mod:`ancf_opt.core` only.
"""
