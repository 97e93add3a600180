"""flatpilot.viz."""
