"""Benchmarks (``ancf-opt bench SUITE``): each module writes its tables and figures
under ``results/bench/``; exact references come from :mod:`ancf_opt.validation`."""
