"""The ground floor: what every layer may use and that knows no mechanics.

Owns the one bad-input exception (:mod:`.errors`), self-documenting settings fields
(:mod:`.options`), checks of array arguments (:mod:`.arguments`) and Ctrl-C inside solver
calls (:mod:`.interrupts`). May import nothing of ancf_opt.
"""
