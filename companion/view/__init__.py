"""What people see: the IPS overlay on a camera frame (``overlay``), and a flight live in a
browser or in Foxglove (``live``, ``server``, ``foxglove``, ``views``; docs/design.md, "Live
views")."""
