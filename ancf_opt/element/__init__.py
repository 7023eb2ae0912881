"""One ANCF beam element and its elastic models (Sections 2-4 of the paper).

Owns the element's kinematics (shape functions, position field, gradients and directors,
Eqs. 1-4: :mod:`.kinematics`), the rotation a moment works on (G of Eq. 56:
:mod:`.rotation`), the structural and continuum elastic models (:mod:`.elastic`), their
integrals over a cross section (:mod:`.section_integral`), cross sections and materials,
and the symbolic element functions built from a model (:mod:`.element_functions`).
May import :mod:`ancf_opt.core` only; knows no mesh, no load and no solver.
"""
