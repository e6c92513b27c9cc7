"""The simulated work cell's table and tray, written once: where the robot service builds them
(robot.settings.LayoutSettings) and where the planner's default scene models them
(planner.params.SceneParams). Base frame, metres; docs/robot.md has the placement."""

from __future__ import annotations

TABLE_TOP_Z = -0.25
TABLE_THICKNESS = 0.05
TRAY_CENTRE_XY = (0.60, -0.35)
TRAY_SIZE_XY = (0.30, 0.40)  # outer size; its 40 cm side along y
TRAY_FLOOR_THICKNESS = 0.01
TRAY_WALL_HEIGHT = 0.05  # above the tray floor's top
TRAY_WALL_THICKNESS = 0.01
