"""flatpilot.scenario."""
