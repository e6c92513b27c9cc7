"""planner service."""
