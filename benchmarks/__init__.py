"""Benchmarks: speed and memory, run by hand or by ``make bench`` (never by the tests)."""
