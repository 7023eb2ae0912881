"""Forward statics without contact: the equilibrium Q(p, u) = 0 of a model for given
loads, and what follows from it.

Owns the forward solver and its records (:mod:`.forward`: Newton with load stepping, the
planar fast path, CasADi's rootfinder), its settings (:mod:`.settings`), the load path's
step control (:mod:`.load_path`), cables commanded by length (:mod:`.length_control`),
the first and second derivatives of an equilibrium with respect to the loads
(:mod:`.curvature`) and the banded linear algebra they share (:mod:`.banded`). May
import :mod:`ancf_opt.core`, :mod:`ancf_opt.element`, :mod:`ancf_opt.loads` and
:mod:`ancf_opt.model`.
"""
