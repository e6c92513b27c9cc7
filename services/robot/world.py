"""The static world in one pybullet client: ground, table, tray, bin and Baxter.

``build_world`` empties the client (``resetSimulation``) and builds everything again, so a scene
built from a seed starts from the same state every time (pybullet is deterministic for the same
sequence of calls in a fresh world; a reused world carries contact caches from earlier steps).
The static parts are boxes, described once (``static_boxes``) and used both for physics and for
the depth sensors' ray casting, so the two cannot disagree.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import numpy as np
import pybullet as pb

from services.robot.baxter import Baxter
from services.robot.settings import LayoutSettings, PhysicsSettings


@dataclass(frozen=True)
class Box:
    """An axis-aligned box in the base frame (metres)."""

    name: str
    center: tuple[float, float, float]
    half_extents: tuple[float, float, float]


def _open_box(
    name: str,
    center_xy: tuple[float, float],
    size_xy: tuple[float, float],
    floor_bottom_z: float,
    floor_thickness: float,
    wall_height: float,
    wall_thickness: float,
) -> list[Box]:
    """A floor and four walls; walls rise ``wall_height`` above the floor's top."""
    cx, cy = center_xy
    sx, sy = size_xy
    t, h = wall_thickness, wall_height
    z_floor = floor_bottom_z + floor_thickness / 2
    z_wall = floor_bottom_z + floor_thickness + h / 2
    return [
        Box(f"{name}_floor", (cx, cy, z_floor), (sx / 2, sy / 2, floor_thickness / 2)),
        Box(f"{name}_wall_-x", (cx - sx / 2 + t / 2, cy, z_wall), (t / 2, sy / 2, h / 2)),
        Box(f"{name}_wall_+x", (cx + sx / 2 - t / 2, cy, z_wall), (t / 2, sy / 2, h / 2)),
        Box(f"{name}_wall_-y", (cx, cy - sy / 2 + t / 2, z_wall), (sx / 2 - t, t / 2, h / 2)),
        Box(f"{name}_wall_+y", (cx, cy + sy / 2 - t / 2, z_wall), (sx / 2 - t, t / 2, h / 2)),
    ]


def static_boxes(layout: LayoutSettings) -> dict[str, list[Box]]:
    """The table, the tray (on the table) and the bin (on the table), as lists of boxes."""
    tx, ty = layout.table_center_xy
    sx, sy = layout.table_size_xy
    th = layout.table_thickness
    table = [Box("table", (tx, ty, layout.table_top_z - th / 2), (sx / 2, sy / 2, th / 2))]
    tray = _open_box(
        "tray",
        layout.tray_center_xy,
        layout.tray_size_xy,
        layout.table_top_z,
        layout.tray_floor_thickness,
        layout.tray_wall_height,
        layout.tray_wall_thickness,
    )
    bin_ = _open_box(
        "bin",
        layout.bin_center_xy,
        layout.bin_size_xy,
        layout.table_top_z,
        layout.tray_floor_thickness,
        layout.bin_wall_height,
        layout.bin_wall_thickness,
    )
    return {"table": table, "tray": tray, "bin": bin_}


def create_static_body(client: int, boxes: list[Box], friction: float) -> int:
    """One fixed body made of ``boxes`` (a compound of box shapes)."""
    shape = pb.createCollisionShapeArray(
        shapeTypes=[pb.GEOM_BOX] * len(boxes),
        halfExtents=[list(b.half_extents) for b in boxes],
        collisionFramePositions=[list(b.center) for b in boxes],
        physicsClientId=client,
    )
    body = pb.createMultiBody(0.0, shape, physicsClientId=client)
    pb.changeDynamics(body, -1, lateralFriction=friction, physicsClientId=client)
    return body


@dataclass
class WorldBodies:
    robot: Baxter
    ground: int
    table: int
    tray: int
    bin: int


def configure_physics(client: int, physics: PhysicsSettings) -> None:
    pb.setGravity(0.0, 0.0, -physics.gravity_mps2, physicsClientId=client)
    pb.setPhysicsEngineParameter(
        fixedTimeStep=physics.time_step_s,
        numSolverIterations=physics.solver_iterations,
        deterministicOverlappingPairs=1,
        physicsClientId=client,
    )


def build_world(
    client: int, layout: LayoutSettings, physics: PhysicsSettings, cache_dir: Path
) -> WorldBodies:
    """Empty ``client`` and build ground, table, tray, bin and Baxter (no visuals) in it."""
    pb.resetSimulation(physicsClientId=client)
    configure_physics(client, physics)
    ground_shape = pb.createCollisionShape(
        pb.GEOM_PLANE, planeNormal=[0, 0, 1], physicsClientId=client
    )
    ground = pb.createMultiBody(
        0.0, ground_shape, basePosition=[0, 0, layout.ground_z], physicsClientId=client
    )
    pb.changeDynamics(
        ground, -1, lateralFriction=physics.surface_lateral_friction, physicsClientId=client
    )
    boxes = static_boxes(layout)
    friction = physics.surface_lateral_friction
    table = create_static_body(client, boxes["table"], friction)
    tray = create_static_body(client, boxes["tray"], friction)
    bin_ = create_static_body(client, boxes["bin"], friction)
    robot = Baxter(client, cache_dir, visuals=False)
    robot.park_left_arm()
    for link in robot.pads:
        pb.changeDynamics(
            robot.body,
            link,
            lateralFriction=physics.finger_lateral_friction,
            spinningFriction=physics.pad_spinning_friction,
            rollingFriction=physics.rolling_friction,
            physicsClientId=client,
        )
    return WorldBodies(robot=robot, ground=ground, table=table, tray=tray, bin=bin_)


def box_mesh_arrays(boxes: list[Box]) -> tuple[np.ndarray, np.ndarray]:
    """(vertices, faces) of all ``boxes`` as one triangle mesh (for ray casting)."""
    import trimesh

    verts, faces, offset = [], [], 0
    for b in boxes:
        m = trimesh.creation.box(extents=2 * np.asarray(b.half_extents))
        verts.append(np.asarray(m.vertices) + np.asarray(b.center))
        faces.append(np.asarray(m.faces) + offset)
        offset += len(m.vertices)
    return np.concatenate(verts), np.concatenate(faces).astype(np.int32)
