"""flatpilot.teams."""
