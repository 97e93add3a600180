"""flatpilot.control."""
