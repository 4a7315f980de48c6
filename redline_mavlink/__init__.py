"""MAVLink pieces the companion and the simulator both need and may not take from each other
(docs/design.md, "Dependency rules"): MAVLink 2 signing and which listening addresses are
wildcards. It imports neither package."""
