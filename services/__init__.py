"""graspd services: detection, planner and robot, sharing only the schema and services.common."""
