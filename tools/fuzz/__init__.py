"""redline-fuzz: hostile input into every receive path, seeded, counted (README, "Fuzzing")."""
