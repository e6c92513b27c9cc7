"""Pictures of the scene: pybullet's ER_TINY_RENDERER in a client of its own, and PNG bytes.

The physics world carries no visual shapes (Baxter without ``<visual>`` loads in 0.04 s
instead of 1.3 s). The first render builds a mirror world in a second DIRECT client: Baxter
with its DAE visuals, the table, tray and bin, and each object's mesh as a visual-only body;
every render copies the joint states and object poses into it. Nothing there collides or
steps, so rendering never changes the physics.
"""

from __future__ import annotations

import struct
import zlib
from pathlib import Path

import numpy as np
import pybullet as pb

from services.robot.baxter import Baxter
from services.robot.scene import SceneObject, body_pose
from services.robot.world import Box

_PALETTE = np.array(
    [
        [0.90, 0.30, 0.25],
        [0.25, 0.55, 0.90],
        [0.95, 0.75, 0.20],
        [0.35, 0.75, 0.35],
        [0.70, 0.40, 0.80],
        [0.95, 0.55, 0.15],
        [0.30, 0.80, 0.80],
        [0.85, 0.45, 0.60],
        [0.55, 0.55, 0.20],
        [0.50, 0.35, 0.25],
    ]
)
_PARKED = [0.0, 0.0, -50.0]  # out of every view
_STATIC_COLOURS = {
    "table": [0.55, 0.42, 0.30, 1],
    "tray": [0.6, 0.65, 0.7, 1],
    "bin": [0.3, 0.5, 0.35, 1],
}


def encode_png(rgb: np.ndarray) -> bytes:
    """(H, W, 3) uint8 -> PNG bytes (8-bit RGB, no filtering, zlib level 6)."""
    rgb = np.ascontiguousarray(rgb, dtype=np.uint8)
    h, w, _ = rgb.shape
    raw = np.concatenate([np.zeros((h, 1), np.uint8), rgb.reshape(h, w * 3)], axis=1).tobytes()

    def chunk(tag: bytes, data: bytes) -> bytes:
        return struct.pack(">I", len(data)) + tag + data + struct.pack(">I", zlib.crc32(tag + data))

    ihdr = struct.pack(">IIBBBBB", w, h, 8, 2, 0, 0, 0)
    return (
        b"\x89PNG\r\n\x1a\n"
        + chunk(b"IHDR", ihdr)
        + chunk(b"IDAT", zlib.compress(raw, 6))
        + chunk(b"IEND", b"")
    )


class RenderWorld:
    """The visual mirror of one simulation (see module doc)."""

    def __init__(self, cache_dir: Path, boxes: dict[str, list[Box]]) -> None:
        self.client = pb.connect(pb.DIRECT)
        self.robot = Baxter(self.client, cache_dir, visuals=True)
        for group, parts in boxes.items():
            for b in parts:
                vs = pb.createVisualShape(
                    pb.GEOM_BOX,
                    halfExtents=list(b.half_extents),
                    rgbaColor=_STATIC_COLOURS.get(group, [0.7, 0.7, 0.7, 1]),
                    physicsClientId=self.client,
                )
                pb.createMultiBody(
                    0.0, -1, vs, basePosition=list(b.center), physicsClientId=self.client
                )
        # Visual bodies are made once per object name and reused by later scenes: pybullet
        # keeps a removed body's visual data, so making them anew for every scene grew the
        # robot service by ~40 MB a scene (found by benchmarks.soak). Unused ones are parked.
        self._pool: dict[str, list[int]] = {}  # object name -> its visual bodies
        self._assigned: dict[int, int] = {}  # object id -> body, in the current scene
        self._generation = -1

    def close(self) -> None:
        if self.client >= 0:
            pb.disconnect(self.client)
            self.client = -1

    def _park(self, body: int) -> None:
        pb.resetBasePositionAndOrientation(body, _PARKED, [0, 0, 0, 1], physicsClientId=self.client)

    def _body_for(self, obj: SceneObject) -> int:
        bodies = self._pool.setdefault(obj.name, [])
        taken = set(self._assigned.values())
        free = [b for b in bodies if b not in taken]
        if free:
            body = free[0]
        else:
            vs = pb.createVisualShape(
                pb.GEOM_MESH,
                vertices=obj.model.vertices.tolist(),
                indices=obj.model.faces.reshape(-1).tolist(),
                physicsClientId=self.client,
            )
            body = pb.createMultiBody(0.0, -1, vs, physicsClientId=self.client)
            bodies.append(body)
        colour = [*_PALETTE[obj.object_id % len(_PALETTE)], 1.0]
        pb.changeVisualShape(body, -1, rgbaColor=colour, physicsClientId=self.client)
        return body

    def sync(
        self, generation: int, physics_client: int, robot: Baxter, objects: list[SceneObject]
    ) -> None:
        """Copy joint states and object poses from the physics world."""
        for j in robot.movable:
            q = pb.getJointState(robot.body, j, physicsClientId=physics_client)[0]
            pb.resetJointState(self.robot.body, j, q, physicsClientId=self.client)
        if generation != self._generation:
            for body in self._assigned.values():
                self._park(body)
            self._assigned.clear()
            self._generation = generation
        for obj in objects:
            if obj.removed:
                if obj.object_id in self._assigned:
                    self._park(self._assigned.pop(obj.object_id))
                continue
            if obj.object_id not in self._assigned:
                self._assigned[obj.object_id] = self._body_for(obj)
            p, q = body_pose(physics_client, obj.body)
            pb.resetBasePositionAndOrientation(
                self._assigned[obj.object_id], p.tolist(), q.tolist(), physicsClientId=self.client
            )

    def render(
        self, eye: np.ndarray, target: np.ndarray, width: int, height: int, vfov_deg: float
    ) -> np.ndarray:
        """(H, W, 3) uint8 colour image from ``eye`` looking at ``target`` (z up)."""
        forward = np.asarray(target, dtype=np.float64) - np.asarray(eye, dtype=np.float64)
        up = [0, 0, 1] if abs(forward[2]) < 0.99 * np.linalg.norm(forward) else [1, 0, 0]
        view = pb.computeViewMatrix(list(map(float, eye)), list(map(float, target)), up)
        proj = pb.computeProjectionMatrixFOV(vfov_deg, width / height, 0.05, 5.0)
        img = pb.getCameraImage(
            width,
            height,
            view,
            proj,
            renderer=pb.ER_TINY_RENDERER,
            lightDirection=[0.4, -0.3, 1.0],
            shadow=0,
            physicsClientId=self.client,
        )
        rgba = np.reshape(np.asarray(img[2], dtype=np.uint8), (height, width, 4))
        return rgba[:, :, :3]
