"""flatpilot.tuning."""
