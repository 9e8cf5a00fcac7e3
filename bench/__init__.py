"""Benchmarks (not tests): `make bench` runs them and writes bench/results/<machine>.{md,json}."""
