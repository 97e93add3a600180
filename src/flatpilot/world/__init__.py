"""flatpilot.world."""
