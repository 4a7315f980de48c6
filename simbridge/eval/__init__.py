"""The scoreboard: presets flown over a corpus of tracks and conditions (docs/design.md,
"Scoreboard")."""
