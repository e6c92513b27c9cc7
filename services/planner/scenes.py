"""Synthetic, seeded tray scenes for the planner's tests and benchmark (no simulator needed).

Boxes of graspable widths stand in the tray of docs/robot.md; the cloud samples the tray floor
and the boxes' tops and sides; grasps are GPD-convention hands on the boxes: top-down (approach
-z) and tilted or side approaches, closing across a 3-7 cm side, with the pads' centre 1.5 cm
below the top (top-down) or at mid-height (side).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from services.planner.inputs import GraspBatch
from services.planner.params import PlannerParams, SceneParams


@dataclass(frozen=True)
class SceneBox:
    centre: np.ndarray  # (3,) base frame
    yaw: float
    size: np.ndarray  # (3,) along its own x, y, z

    @property
    def rotation(self) -> np.ndarray:
        c, s = np.cos(self.yaw), np.sin(self.yaw)
        return np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])


@dataclass(frozen=True)
class TrayScene:
    points: np.ndarray  # (P, 3)
    boxes: list[SceneBox]
    scene: SceneParams


def tray_scene(
    num_points: int = 30_000, num_boxes: int = 8, seed: int = 0, scene: SceneParams | None = None
) -> TrayScene:
    rng = np.random.default_rng(seed)
    scene = scene or SceneParams()
    floor_z = scene.table_top_z + scene.tray_floor
    cx, cy = scene.tray_centre_xy
    sx, sy = scene.tray_size_xy
    boxes: list[SceneBox] = []
    tries = 0
    while len(boxes) < num_boxes and tries < 1000:
        tries += 1
        size = np.array(
            [rng.uniform(0.03, 0.065), rng.uniform(0.04, 0.09), rng.uniform(0.04, 0.12)]
        )
        xy = np.array([cx, cy]) + rng.uniform(-0.5, 0.5, 2) * (np.array([sx, sy]) - 0.12)
        if any(np.linalg.norm(xy - b.centre[:2]) < 0.11 for b in boxes):
            continue
        boxes.append(
            SceneBox(np.array([*xy, floor_z + 0.5 * size[2]]), rng.uniform(-np.pi, np.pi), size)
        )
    # points: a third on the floor, the rest on the boxes' tops and sides
    n_floor = num_points // 3
    floor = np.c_[
        rng.uniform(cx - 0.5 * sx, cx + 0.5 * sx, n_floor),
        rng.uniform(cy - 0.5 * sy, cy + 0.5 * sy, n_floor),
        np.full(n_floor, floor_z),
    ]
    per = (num_points - n_floor) // max(1, len(boxes))
    parts = [floor]
    for b in boxes:
        u = rng.uniform(-0.5, 0.5, (per, 3)) * b.size
        face = rng.integers(0, 5, per)  # 0: top, 1-4: sides
        u[face == 0, 2] = 0.5 * b.size[2]
        u[face == 1, 0] = 0.5 * b.size[0]
        u[face == 2, 0] = -0.5 * b.size[0]
        u[face == 3, 1] = 0.5 * b.size[1]
        u[face == 4, 1] = -0.5 * b.size[1]
        parts.append(u @ b.rotation.T + b.centre)
    pts = np.concatenate(parts)
    pts += rng.normal(0.0, 0.001, pts.shape)
    return TrayScene(pts, boxes, scene)


def hand_rotation(approach: np.ndarray, binormal: np.ndarray) -> np.ndarray:
    """GPD rotation [approach, binormal, approach x binormal] (binormal orthogonalized)."""
    a = approach / np.linalg.norm(approach)
    b = binormal - (binormal @ a) * a
    b /= np.linalg.norm(b)
    return np.stack([a, b, np.cross(a, b)], axis=1)


def box_grasps(
    scene: TrayScene,
    count: int,
    seed: int = 0,
    pad_depth: float = PlannerParams.pad_depth,
    tilt_max: float = 0.8,
) -> GraspBatch:
    """``count`` grasps on the scene's boxes: about half top-down, the rest tilted up to
    ``tilt_max`` rad about the closing direction, with small position jitter."""
    rng = np.random.default_rng(seed)
    pos, rots, widths = [], [], []
    for i in range(count):
        b = scene.boxes[i % len(scene.boxes)]
        r = b.rotation
        # close across x (3-6.5 cm), or across y where that side fits the gripper too
        across_y = b.size[1] <= 0.065 and rng.random() < 0.5
        close = r[:, 1] if across_y else r[:, 0]
        width = float(b.size[1] if across_y else b.size[0])
        tilt = 0.0 if rng.random() < 0.5 else rng.uniform(-tilt_max, tilt_max)
        # approach: straight down, tilted about the closing direction
        down = np.array([0.0, 0.0, -1.0])
        side = np.cross(close, down)
        approach = np.cos(tilt) * down + np.sin(tilt) * side
        top = b.centre + np.array([0.0, 0.0, 0.5 * b.size[2]])
        centre = top - np.array([0.0, 0.0, 0.015]) + rng.normal(0.0, 0.003, 3)
        rot = hand_rotation(approach, close)
        pos.append(centre - pad_depth * rot[:, 0])
        rots.append(rot)
        widths.append(width)
    return GraspBatch(np.array(pos), np.array(rots), np.array(widths), rng.uniform(0, 1, count))
