"""The one place simbridge meets the companion: the companion core as a lockstep pilot."""
