"""Lockstep flight on simulated time: the runner, the competition's metrics, plots."""
