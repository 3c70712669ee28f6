"""Benchmarks: `python -m vlv.bench NAME` prints figures and, as its last line, one JSON object."""
