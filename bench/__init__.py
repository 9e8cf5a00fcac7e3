"""Benchmarks (not tests): `make bench` runs them and writes runs/bench/<processor>.{md,json} (`--commit`: bench/results/)."""
