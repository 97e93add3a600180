"""flatpilot.planning."""
