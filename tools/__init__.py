"""Redline's tools, installed as ``redline-*`` commands: flight-log plots, videos and metrics,
random-track runs, the test recordings; the benchmarks are in :mod:`bench`."""
