"""Exact and independent references (arcs, chains of arcs, the elastica) and the
paper's robots, for the tests and the benchmarks; the solvers never import them.
The references themselves import nothing of ancf_opt (they are independent of it); the
harnesses beside them may import :mod:`ancf_opt.statics` and :mod:`ancf_opt.scene`."""
