"""Scenes: objects spawned as pybullet bodies, and the paper's pouring protocol.

The protocol (the paper's clutter table): the objects are put into a box above the tray,
shaken, poured and left to settle. Here the box is a 25 cm cube whose floor is 10 cm above the
tray's floor, made of two dynamic bodies held by fixed constraints: the four walls, and the
floor (docs/robot.md, "Pouring": a static body moved by resetting its pose does not push
objects; a dynamic one moved through its constraint does). The objects are dropped in from
non-overlapping spots, the box is shaken on a horizontal circle, the floor is removed (this
kept 50 of 50 objects in the tray over 5 seeds, where tilting kept 42), and once the pile has
fallen the walls are removed too (a container left touching a pile keeps it jittering).
Every random choice comes from one Generator seeded by the scene's seed.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import pybullet as pb

from graspd.schema.transforms import rotations_from_quaternions
from services.robot.object_models import ObjectModel
from services.robot.settings import LayoutSettings, PhysicsSettings, PourSettings


@dataclass
class SceneObject:
    """One object in the world; ``object_id`` is its index in the scene (0, 1, ...)."""

    object_id: int
    name: str
    body: int
    model: ObjectModel
    removed: bool = False  # dropped into the bin (its body is then taken out of the world)


def spawn_object(
    client: int,
    model: ObjectModel,
    hull_file: str,
    position: np.ndarray,
    quaternion: np.ndarray,
    physics: PhysicsSettings,
) -> int:
    """A dynamic body with the model's hulls, mass and inertia at the pose; returns its id."""
    shape = pb.createCollisionShape(pb.GEOM_MESH, fileName=hull_file, physicsClientId=client)
    body = pb.createMultiBody(
        model.mass_kg,
        shape,
        basePosition=[float(v) for v in position],
        baseOrientation=[float(v) for v in quaternion],
        physicsClientId=client,
    )
    pb.changeDynamics(
        body,
        -1,
        lateralFriction=physics.object_lateral_friction,
        spinningFriction=physics.spinning_friction,
        rollingFriction=physics.rolling_friction,
        restitution=physics.restitution,
        localInertiaDiagonal=list(model.inertia_diagonal),
        physicsClientId=client,
    )
    if physics.sleeping:
        pb.changeDynamics(
            body, -1, activationState=pb.ACTIVATION_STATE_ENABLE_SLEEPING, physicsClientId=client
        )
    return body


def random_rotation(rng: np.random.Generator) -> np.ndarray:
    """A uniformly random unit quaternion (x, y, z, w)."""
    q = rng.normal(size=4)
    q /= np.linalg.norm(q)
    return q if q[3] >= 0 else -q


def drop_positions(
    radii: np.ndarray, half_width: float, floor_z: float, gap: float, rng: np.random.Generator
) -> np.ndarray:
    """Centres for spheres of ``radii`` over a square of ``half_width``: each at a random xy
    inside it, as low as it goes without touching the spheres placed before it."""
    centres = np.zeros((len(radii), 3))
    for i, r in enumerate(radii):
        span = max(half_width - r, 0.0)
        xy = rng.uniform(-span, span, size=2)
        z = floor_z + r + gap
        if i:
            d_xy = np.linalg.norm(centres[:i, :2] - xy, axis=1)
            reach = radii[:i] + r + gap
            overlap = d_xy < reach
            # Lowest z above each overlapping sphere: z_j + sqrt(reach^2 - d_xy^2).
            tops = centres[:i, 2] + np.sqrt(np.maximum(reach**2 - d_xy**2, 0.0))
            if overlap.any():
                z = max(z, float(tops[overlap].max()))
        centres[i] = (xy[0], xy[1], z)
    return centres


def _constrained_box(client: int, boxes: list[tuple], mass: float, pivot: np.ndarray) -> tuple:
    """A dynamic compound of (center, half extents) boxes held at ``pivot`` by a constraint."""
    shape = pb.createCollisionShapeArray(
        shapeTypes=[pb.GEOM_BOX] * len(boxes),
        halfExtents=[list(h) for _, h in boxes],
        collisionFramePositions=[list(c) for c, _ in boxes],
        physicsClientId=client,
    )
    body = pb.createMultiBody(mass, shape, basePosition=pivot.tolist(), physicsClientId=client)
    cid = pb.createConstraint(
        body,
        -1,
        -1,
        -1,
        pb.JOINT_FIXED,
        [0, 0, 0],
        [0, 0, 0],
        childFramePosition=pivot.tolist(),
        physicsClientId=client,
    )
    pb.changeConstraint(cid, maxForce=5000.0, physicsClientId=client)
    return body, cid


def moving(client: int, bodies: list[int], speed: float) -> bool:
    """Whether any body moves faster than ``speed`` (m/s; rad/s counted at 0.1 m)."""
    for b in bodies:
        lin, ang = pb.getBaseVelocity(b, physicsClientId=client)
        if np.linalg.norm(lin) > speed or 0.1 * np.linalg.norm(ang) > speed:
            return True
    return False


def pour(
    client: int,
    objects: list[tuple[ObjectModel, str]],
    layout: LayoutSettings,
    pour_settings: PourSettings,
    physics: PhysicsSettings,
    rng: np.random.Generator,
) -> list[int]:
    """Drop ``objects`` (model, hull file) into a box above the tray, shake, pour, settle.

    Returns the bodies in the order given. Steps the simulation ~3-5 s simulated.
    """
    ps = pour_settings
    dt = physics.time_step_s
    inner = ps.box_inner_size
    t = ps.box_wall_thickness
    floor_top = layout.tray_floor_top_z + ps.box_floor_above_tray
    pivot = np.array([*layout.tray_center_xy, floor_top])
    walls = [
        ((-(inner + t) / 2, 0, inner / 2), (t / 2, inner / 2 + t, inner / 2)),
        (((inner + t) / 2, 0, inner / 2), (t / 2, inner / 2 + t, inner / 2)),
        ((0, -(inner + t) / 2, inner / 2), (inner / 2, t / 2, inner / 2)),
        ((0, (inner + t) / 2, inner / 2), (inner / 2, t / 2, inner / 2)),
    ]
    # A thick floor: objects dropped from up high must not tunnel through it in one step.
    floor = [((0, 0, -0.025), (inner / 2, inner / 2, 0.025))]
    wall_body, wall_c = _constrained_box(client, walls, 2.0, pivot)
    floor_body, floor_c = _constrained_box(client, floor, 2.0, pivot)
    pb.setCollisionFilterPair(wall_body, floor_body, -1, -1, 0, physicsClientId=client)

    radii = np.array([float(np.linalg.norm(m.hull_points, axis=1).max()) for m, _ in objects])
    quats = [random_rotation(rng) for _ in objects]
    # Bounding spheres keep the starting poses apart whatever the orientations.
    centres = drop_positions(radii, inner / 2, floor_top, ps.drop_spacing, rng)
    centres[:, :2] += pivot[:2]
    bodies = []
    for (model, hull_file), c, q in zip(objects, centres, quats, strict=True):
        bodies.append(spawn_object(client, model, hull_file, c, q, physics))

    def step(seconds: float, shake: bool = False) -> None:
        n = round(seconds / dt)
        for i in range(n):
            if shake:
                a = 2 * np.pi * ps.shake_frequency_hz * (i + 1) * dt
                offset = ps.shake_amplitude * np.array([np.cos(a) - 1.0, np.sin(a), 0.0])
                for c in (wall_c, floor_c):
                    pb.changeConstraint(
                        c, (pivot + offset).tolist(), maxForce=5000.0, physicsClientId=client
                    )
            pb.stepSimulation(physicsClientId=client)

    step(ps.fill_settle_s)
    step(ps.shake_s, shake=True)
    for c in (wall_c, floor_c):
        pb.changeConstraint(c, pivot.tolist(), maxForce=5000.0, physicsClientId=client)
    step(0.1)
    pb.removeConstraint(floor_c, physicsClientId=client)
    pb.removeBody(floor_body, physicsClientId=client)
    step(ps.pour_s)
    pb.removeConstraint(wall_c, physicsClientId=client)
    pb.removeBody(wall_body, physicsClientId=client)
    settle(client, bodies, ps, physics)
    return bodies


def settle(
    client: int, bodies: list[int], pour_settings: PourSettings, physics: PhysicsSettings
) -> None:
    """Step ``settle_s``, then on while anything moves (up to ``settle_max_s`` more), and put
    the bodies at rest to sleep."""
    ps = pour_settings

    def step(seconds: float) -> None:
        for _ in range(round(seconds / physics.time_step_s)):
            pb.stepSimulation(physicsClientId=client)

    step(ps.settle_s)
    extra = 0.0
    while extra < ps.settle_max_s and moving(client, bodies, ps.rest_speed):
        step(0.25)
        extra += 0.25
    if physics.sleeping:
        # Bodies at rest would fall asleep on their own after 2 s; do it now, so the first
        # grasp does not pay for stepping a pile that does not move. Touching wakes them.
        for b in bodies:
            if not moving(client, [b], ps.rest_speed):
                pb.changeDynamics(
                    b, -1, activationState=pb.ACTIVATION_STATE_SLEEP, physicsClientId=client
                )


def body_pose(client: int, body: int) -> tuple[np.ndarray, np.ndarray]:
    """(position (3,), quaternion (4,) x y z w) of a body in the base frame."""
    p, q = pb.getBasePositionAndOrientation(body, physicsClientId=client)
    return np.array(p), np.array(q)


def body_transform(client: int, body: int) -> np.ndarray:
    """4 x 4 pose of a body (its mesh frame) in the base frame."""
    p, q = body_pose(client, body)
    t = np.eye(4)
    t[:3, :3] = rotations_from_quaternions(q)[0]
    t[:3, 3] = p
    return t


def lowest_point_z(client: int, obj: SceneObject) -> float:
    """Height of the object's lowest collision vertex (exact for its hulls)."""
    t = body_transform(client, obj.body)
    return float((obj.model.hull_points @ t[:3, :3].T + t[:3, 3])[:, 2].min())


def in_tray(position: np.ndarray, layout: LayoutSettings) -> bool:
    """Whether a body's origin is inside the tray's walls, above its floor, below 50 cm."""
    lo, hi = layout.tray_inner_min_xy, layout.tray_inner_max_xy
    x, y, z = position
    return bool(
        lo[0] <= x <= hi[0]
        and lo[1] <= y <= hi[1]
        and layout.tray_floor_top_z - 0.01 <= z <= layout.tray_floor_top_z + 0.5
    )
