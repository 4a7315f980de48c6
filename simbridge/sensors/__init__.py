"""The simulated sensors: the body-fixed downward camera."""
