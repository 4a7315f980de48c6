"""Faults injected on purpose: a lossy, late, duplicating, reordering, corrupting MAVLink link
(the framing it respects is in docs/mavlink.md)."""
