"""flatpilot.trajectory."""
