"""Exact and independent references (arcs, chains of arcs, the elastica) and the
paper's robots, for the tests and the benchmarks; the solvers never import them."""
