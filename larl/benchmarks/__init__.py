"""Benchmarks behind ``make bench``: each prints ratios against a baseline measured in the same
run, absolute figures, and the machine, and writes its table under ``eval/results/``."""
