"""The short track the end-to-end flights and the camera bridge's tests fly over."""

from __future__ import annotations

# The shortest track that still proves the mission: two 0.6 m strips with a right-angle corner,
# then the 0.20 m marker. The line starts 2 cm ahead of the vehicle so that none of it lies
# behind the take-off point (a first VTP seen behind would lock the sector backwards).
SHORT_TRACK_CSV = """\
# kind,north_m,east_m,width_m
strip_start,0.02,0.00,0.10
strip_end,0.60,0.00,0.10
strip_start,0.60,-0.05,0.10
strip_end,0.60,0.60,0.10
marker,0.60,0.75,0.20
"""
SHORT_TRACK_MARKER_NE = (0.60, 0.75)
