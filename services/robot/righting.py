"""The paper's one manual step after the pour: objects left with no side the hand can close on
from above are turned over and put back on the pile.

The paper (section V-A): two of its objects "could not be grasped from an upside down
configuration. If either of these objects fell into this configuration, then we manually
removed the object, turned it right side up, and placed it back on the pile." Three of our test
objects are like that when they land on a broad face: the pudding box (38 x 90 x 113 mm), the
potted meat can (57 x 83 x 102 mm) and the tuna can (33 mm thick, 85 mm across). The only side
the pads (30.0-71.7 mm) span then points up, where a hand coming from above cannot close across
it. Here the person is a rule: such an object is taken out, turned a quarter turn so that a side
that fits lies flat, set on top of whatever is under it and left to settle; at most ``tries``
times, since a tuna can stood on its rim rolls back flat.

Only boxes and cylinders that collide as one convex hull are judged, by their oriented
bounding box, because for them the box is the shape. The decomposed objects are not: clamps,
the padlock and screwdrivers have handles and parts narrower than their box (a clamp's box is
36 x 122 x 165 mm, yet its handle fits the hand lying flat), and the cups taper (065-d_cups'
box is 69 x 70 x 71 mm, yet the hand closes on it upright below the rim, 9 removals in 12 in
the fifth session's active run), so their box says nothing about where a hand can close, and
they stay as they land.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import pybullet as pb

from graspd.schema.transforms import quaternions_from_rotations
from services.common.objects import TEST_OBJECTS
from services.robot.baxter import PAD_GAP_CLOSED, PAD_GAP_OPEN
from services.robot.object_models import DECOMPOSED, ObjectModel
from services.robot.scene import SceneObject, body_transform, in_tray, settle
from services.robot.settings import LayoutSettings, PhysicsSettings, PourSettings

JUDGED_CATEGORIES = ("box", "cylinder")


@dataclass(frozen=True)
class Sides:
    """An object's oriented bounding box in its mesh frame: unit axes (columns) and extents."""

    axes: np.ndarray  # (3, 3), column i is side i's direction
    extents: np.ndarray  # (3,) metres
    fits: np.ndarray  # (3,) bool: the pads span this side with ``margin`` to spare at both ends


def sides(model: ObjectModel, margin: float) -> Sides:
    import trimesh

    to_origin, extents = trimesh.bounds.oriented_bounds(model.hull_points)
    axes = np.asarray(to_origin[:3, :3]).T  # rows of to_origin are the box axes
    extents = np.asarray(extents, dtype=np.float64)
    fits = (extents >= PAD_GAP_CLOSED + margin) & (extents <= PAD_GAP_OPEN - margin)
    return Sides(axes, extents, fits)


def graspable_from_above(rotation: np.ndarray, s: Sides, max_tilt_deg: float) -> bool:
    """Whether a side that fits lies within ``max_tilt_deg`` of horizontal, so that a hand
    approaching from above (tilted by at most as much) can close across it."""
    if not s.fits.any():
        return False
    z = np.abs((rotation @ s.axes)[2, s.fits])
    return bool((z <= np.sin(np.radians(max_tilt_deg))).any())


def turned_over(rotation: np.ndarray, s: Sides) -> np.ndarray | None:
    """The rotation after the smallest turn that stands the object on a side that leaves a
    fitting side horizontal: the lowest of the sides that do not fit points up (so the object
    rests on its broadest such face). None when every side fits (then one is always near
    horizontal) or none does."""
    candidates = [i for i in range(3) if not s.fits[i]]
    if not candidates or not s.fits.any():
        return None
    up_axis = min(candidates, key=lambda i: s.extents[i])
    up = rotation @ s.axes[:, up_axis]
    if up[2] < 0:
        up = -up
    return aligning_rotation(up, np.array([0.0, 0.0, 1.0])) @ rotation


def aligning_rotation(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """The smallest rotation taking unit vector a onto unit vector b."""
    v = np.cross(a, b)
    c = float(np.dot(a, b))
    if np.linalg.norm(v) < 1e-9:
        if c > 0:
            return np.eye(3)
        perp = np.cross(a, [1.0, 0.0, 0.0])
        if np.linalg.norm(perp) < 1e-6:
            perp = np.cross(a, [0.0, 1.0, 0.0])
        perp /= np.linalg.norm(perp)
        return 2.0 * np.outer(perp, perp) - np.eye(3)
    k = np.array([[0.0, -v[2], v[1]], [v[2], 0.0, -v[0]], [-v[1], v[0], 0.0]])
    return np.eye(3) + k + k @ k / (1.0 + c)


def _quaternion(rotation: np.ndarray) -> list[float]:
    return [float(v) for v in quaternions_from_rotations(rotation[None])[0]]


def _place_on_pile(
    client: int,
    obj: SceneObject,
    others: list[SceneObject],
    rotation: np.ndarray,
    layout: LayoutSettings,
    clearance: float,
) -> None:
    """Put the object, turned, above where it lay: on top of every other body whose footprint
    overlaps its own, kept inside the tray's walls."""
    pts = obj.model.hull_points @ rotation.T
    xy = body_transform(client, obj.body)[:3, 3][:2].copy()
    lo_in = np.asarray(layout.tray_inner_min_xy) - pts[:, :2].min(axis=0)
    hi_in = np.asarray(layout.tray_inner_max_xy) - pts[:, :2].max(axis=0)
    xy = np.clip(xy, lo_in, np.maximum(lo_in, hi_in))
    lo, hi = xy + pts[:, :2].min(axis=0), xy + pts[:, :2].max(axis=0)
    top = layout.tray_floor_top_z
    for o in others:
        a_lo, a_hi = pb.getAABB(o.body, physicsClientId=client)
        if a_lo[0] < hi[0] and a_hi[0] > lo[0] and a_lo[1] < hi[1] and a_hi[1] > lo[1]:
            top = max(top, a_hi[2])
    z = top + clearance - pts[:, 2].min()
    pb.resetBasePositionAndOrientation(
        obj.body,
        [float(xy[0]), float(xy[1]), float(z)],
        _quaternion(rotation),
        physicsClientId=client,
    )
    pb.resetBaseVelocity(obj.body, [0, 0, 0], [0, 0, 0], physicsClientId=client)


def right_objects(
    client: int,
    objects: list[SceneObject],
    layout: LayoutSettings,
    pour_settings: PourSettings,
    physics: PhysicsSettings,
) -> list[int]:
    """Turn over the judged objects that no hand from above can grasp, put them back on the
    pile and let it settle; up to ``pour_settings.righting_tries`` rounds of that. Returns the
    ids of the objects turned (each once, in order), whether or not they stayed turned."""
    ps = pour_settings
    judged = [
        o
        for o in objects
        if TEST_OBJECTS[o.name].category in JUDGED_CATEGORIES
        and o.name not in DECOMPOSED
        and in_tray(body_transform(client, o.body)[:3, 3], layout)
    ]
    geometry = {o.object_id: sides(o.model, ps.righting_margin) for o in judged}
    turned: list[int] = []
    for _ in range(ps.righting_tries):
        moved = False
        for o in judged:
            rotation = body_transform(client, o.body)[:3, :3]
            s = geometry[o.object_id]
            if graspable_from_above(rotation, s, ps.righting_max_tilt_deg):
                continue
            new = turned_over(rotation, s)
            if new is None:
                continue
            others = [x for x in objects if x is not o]
            _place_on_pile(client, o, others, new, layout, ps.righting_clearance)
            moved = True
            if o.object_id not in turned:
                turned.append(o.object_id)
        if not moved:
            break
        for o in objects:  # sleeping bodies under a placed one must feel it land
            pb.changeDynamics(
                o.body, -1, activationState=pb.ACTIVATION_STATE_WAKE_UP, physicsClientId=client
            )
        settle(client, [o.body for o in objects], ps, physics)
    return turned
