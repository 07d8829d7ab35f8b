"""Monolithic references and benchmarks (imported by tests and the benchmark command)."""
