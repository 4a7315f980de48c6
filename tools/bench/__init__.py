"""Benchmarks, installed as ``redline-bench-*`` commands: each prints its figures (``--json``
for one JSON object)."""
