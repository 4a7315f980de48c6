"""The simulated autopilot: modes, arming, take-off, landing, failsafes, and what it reports."""
