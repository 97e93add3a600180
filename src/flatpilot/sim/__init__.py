"""flatpilot.sim."""
