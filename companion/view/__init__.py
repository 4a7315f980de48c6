"""Drawing for people: the IPS overlay on a camera frame."""
