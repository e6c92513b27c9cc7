"""From a GPD grasp to the pose of Baxter's ``right_gripper`` link: the one place that says how.

GPD's hand frame (detection service): column 0 = approach a, 1 = binormal b (closing), 2 = hand
axis c = a x b; position = centre of the hand base; its fingers reach from the base to
``GPD_HAND_DEPTH`` (6 cm) along a, and the object lies between them.

Baxter's ``right_gripper`` frame (URDF, electric gripper): z = approach (the fingers point
along +z), y = the finger joints' axis (closing direction), x = y x z. Its origin is level with
the fingertip links; the pads (cylinders, 8 mm radius, 37 mm long along z) are centred
``PAD_CENTRE_Z`` = -15 mm from it and end 3.5 mm past it, at y = +-(open gap / 2 + 8 mm).

The mapping: rotation R_tool = [-c, b, a] (so y_tool = b closes like GPD's fingers and
z_tool = a approaches like GPD's hand), position p_tool = p_base + (pad_depth - PAD_CENTRE_Z)
a, which puts the centre of Baxter's pads ``pad_depth`` along the approach from GPD's hand
base. Default pad_depth = 3 cm = the middle of GPD's 6 cm closing region: Baxter's pads are
shorter (3.7 cm) than GPD's fingers, and centring them covers the middle 62 % of the region
GPD judged, and the pad ends stop 1.15 cm short of where GPD's fingertips were (which is where
a top-down GPD hand touches the tray floor). That misses objects that only reach into the
region's last centimetres (GPD's push stopped on a fingertip): fitted_pad_depths moves the pads
of such a grasp down, as far as GPD's fingertips, to centre them on the points between the
fingers; the planner keeps shallower poses (half-way, then 3 cm) as fallbacks when the deeper
one collides.

The gripper is symmetric under a half turn about its approach axis, so [c, -b, a] is the same
grasp; since the tool lies on the w2 axis that is the same arm configuration with right_w2
turned by pi, which planning.py adds as an alternative solution (no second IK).

Pre-grasp: the tool moved back along the approach by ``pregrasp_distance``. Lift: the grasp
moved up along the base frame's +z by ``lift_distance``.
"""

from __future__ import annotations

import numpy as np

from services.common.gripper_geometry import GPD_HAND_DEPTH, PAD_CENTRE_Z

PAD_RADIUS = 0.008
PAD_LENGTH = 0.037
# The deepest pad centre: the pads' ends where GPD's fingertips were.
DEEPEST_PAD_DEPTH = GPD_HAND_DEPTH - 0.5 * PAD_LENGTH


def _pairs_near(
    centres: np.ndarray, rot: np.ndarray, cloud_points: np.ndarray, cloud_tree, radius: float
) -> tuple[np.ndarray, np.ndarray]:
    """(owner (P,), local (P, 3)): every cloud point within ``radius`` of each centre, in that
    grasp's hand frame relative to its centre. All pairs at once: one gather, one product."""
    lists = cloud_tree.query_ball_point(centres, radius, return_sorted=False)
    counts = np.fromiter((len(x) for x in lists), np.int64, len(lists))
    if counts.sum() == 0:
        return np.zeros(0, np.int64), np.zeros((0, 3))
    owner = np.repeat(np.arange(len(centres)), counts)
    near = np.concatenate([np.asarray(x, np.int64) for x in lists if x])
    rel = np.asarray(cloud_points, dtype=np.float64)[near] - centres[owner]
    return owner, np.einsum("pi,pij->pj", rel, rot[owner])


def _spans_at(owner, local, depth_offset, count, half_gap) -> np.ndarray:
    """Span across of the pairs within the pads' footprint, ``depth_offset`` (per grasp) along
    the approach from where ``local`` is measured."""
    inside = (
        (np.abs(local[:, 0] - depth_offset[owner]) <= 0.5 * PAD_LENGTH)
        & (np.abs(local[:, 1]) <= half_gap)
        & (np.abs(local[:, 2]) <= PAD_RADIUS)
    )
    return _span_across(owner, local, inside, count)


def _span_across(owner, local, mask, count) -> np.ndarray:
    """(count,) extent along the binormal of the pairs in ``mask``, per grasp; 0 for none."""
    y, who = local[mask, 1], owner[mask]
    hi, lo = np.full(count, -np.inf), np.full(count, np.inf)
    np.maximum.at(hi, who, y)
    np.minimum.at(lo, who, y)
    return np.where(np.isfinite(hi), hi - lo, 0.0)


def fitted_pad_depths(
    grasp_positions: np.ndarray,
    grasp_rotations: np.ndarray,
    cloud_points: np.ndarray,
    cloud_tree,
    half_gap: float,
    shallowest: float,
    deepest: float,
    min_shift: float = 0.0,
    with_spans: bool = False,
) -> np.ndarray | tuple[np.ndarray, np.ndarray]:
    """(N,) pad depths: per grasp, the pads centred on the extent along the approach of the
    cloud points they can close on (within ``half_gap`` across, a pad radius along the hand
    axis, 0..GPD_HAND_DEPTH from the base), clipped to [shallowest, deepest]; ``shallowest``
    where no point lies there or the pads would move less than ``min_shift``. With
    ``with_spans``, also (N,) pad_spans at those depths, from the same pass over the cloud.

    Why: when GPD's push stopped on the fingertips (a finger met something below, or the
    object only reaches into the last centimetres of the region), the object lies near the
    tips, and pads fixed at the region's middle close on its top edge or miss it (a Rubik's
    cube in a passive scene, its top 1.4 cm between GPD's fingertips: the pads' ends reached
    2.5 mm below its top and it slipped out). ``cloud_tree`` is a scipy cKDTree of
    ``cloud_points`` (or None for an empty cloud).
    """
    pos = np.asarray(grasp_positions, dtype=np.float64).reshape(-1, 3)
    rot = np.asarray(grasp_rotations, dtype=np.float64).reshape(-1, 3, 3)
    n = len(pos)
    depths = np.full(n, float(shallowest))
    if cloud_tree is None or n == 0:
        return (depths, np.zeros(n)) if with_spans else depths
    half = 0.5 * GPD_HAND_DEPTH
    radius = float(np.sqrt(half**2 + half_gap**2 + PAD_RADIUS**2))
    owner, local = _pairs_near(pos + half * rot[:, :, 0], rot, cloud_points, cloud_tree, radius)
    x = local[:, 0] + half  # from the hand base
    band = (
        (x >= 0.0)
        & (x <= GPD_HAND_DEPTH)
        & (np.abs(local[:, 1]) <= half_gap)
        & (np.abs(local[:, 2]) <= PAD_RADIUS)
    )
    hi, lo = np.full(n, -np.inf), np.full(n, np.inf)
    np.maximum.at(hi, owner[band], x[band])
    np.minimum.at(lo, owner[band], x[band])
    has = np.isfinite(hi)
    depths[has] = np.clip(0.5 * (lo[has] + hi[has]), shallowest, deepest)
    depths[depths < shallowest + min_shift] = shallowest
    if not with_spans:
        return depths
    return depths, _spans_at(owner, local, depths - half, n, half_gap)


def pad_spans(
    grasp_positions: np.ndarray,
    grasp_rotations: np.ndarray,
    pad_depths: np.ndarray,
    cloud_points: np.ndarray,
    cloud_tree,
    half_gap: float,
) -> np.ndarray:
    """(N,) width across (along the binormal) of the cloud points within the pads' footprint:
    ``pad_depths`` +- half a pad length along the approach, a pad radius along the hand axis,
    within ``half_gap`` across; 0 where no point lies there.

    Why: GPD's width spans its whole 6 x 2 cm closing region, while Baxter's pads touch only
    what lies in their 3.7 x 1.6 cm. On a clamp GPD measured 5.5 cm (jaw and handle together)
    where the pads met a handle under 3 cm thick and closed on nothing.
    """
    pos = np.asarray(grasp_positions, dtype=np.float64).reshape(-1, 3)
    rot = np.asarray(grasp_rotations, dtype=np.float64).reshape(-1, 3, 3)
    depth = np.asarray(pad_depths, dtype=np.float64).reshape(-1)
    if cloud_tree is None or len(pos) == 0:
        return np.zeros(len(pos))
    radius = float(np.sqrt((0.5 * PAD_LENGTH) ** 2 + half_gap**2 + PAD_RADIUS**2))
    centres = pos + depth[:, None] * rot[:, :, 0]
    owner, local = _pairs_near(centres, rot, cloud_points, cloud_tree, radius)
    return _spans_at(owner, local, np.zeros(len(pos)), len(pos), half_gap)


def taper_past_pads(
    grasp_positions: np.ndarray,
    grasp_rotations: np.ndarray,
    pad_depths: np.ndarray,
    cloud_points: np.ndarray,
    cloud_tree,
    half_gap: float,
) -> np.ndarray:
    """(N,) how much wider across (along the binormal) the cloud points between the fingers are
    past the pads' ends, out to GPD's fingertips, than within the pads' footprint (m; 0 where
    nothing lies past the ends or the pads reach GPD's fingertips).

    Why: pads that stop above an object's widest section close on a tapering top, a ball's or
    a lying can's cap, and squeeze the object out past their ends. Measured on passive scene
    1003: the best plan's pads (a fallback 3 cm deep, the fitted 4.7 cm collided) ended 1.45 cm
    above a racquetball's centre, touched it 25 and 37 degrees above its equator and lost it in
    the lift. The ball is 8 mm wider below those pads than within them; its capture's 5 mm cell
    means measure 2.7 mm (they lie inside a curved surface, and the flanks are half seen).
    """
    pos = np.asarray(grasp_positions, dtype=np.float64).reshape(-1, 3)
    rot = np.asarray(grasp_rotations, dtype=np.float64).reshape(-1, 3, 3)
    depth = np.asarray(pad_depths, dtype=np.float64).reshape(-1)
    n = len(pos)
    if cloud_tree is None or n == 0:
        return np.zeros(n)
    # one ball per grasp around the stretch from the pads' top to GPD's fingertips
    top = depth - 0.5 * PAD_LENGTH
    bottom = np.maximum(depth + 0.5 * PAD_LENGTH, GPD_HAND_DEPTH)
    middle = 0.5 * (top + bottom)
    half = float(np.max(0.5 * (bottom - top)))
    radius = float(np.sqrt(half**2 + half_gap**2 + PAD_RADIUS**2))
    owner, local = _pairs_near(
        pos + middle[:, None] * rot[:, :, 0], rot, cloud_points, cloud_tree, radius
    )
    x = local[:, 0] + middle[owner]  # from the hand base
    near = (np.abs(local[:, 1]) <= half_gap) & (np.abs(local[:, 2]) <= PAD_RADIUS)
    within = near & (np.abs(x - depth[owner]) <= 0.5 * PAD_LENGTH)
    past = near & (x > depth[owner] + 0.5 * PAD_LENGTH) & (x <= GPD_HAND_DEPTH)
    beyond = _span_across(owner, local, past, n)
    inner = _span_across(owner, local, within, n)
    return np.where(beyond > 0.0, np.maximum(beyond - inner, 0.0), 0.0)


def tool_rotations(grasp_rotations: np.ndarray) -> np.ndarray:
    """(N, 3, 3) GPD hand rotations [a, b, c] -> right_gripper rotations [-c, b, a]."""
    r = np.asarray(grasp_rotations, dtype=np.float64)
    return np.stack([-r[..., :, 2], r[..., :, 1], r[..., :, 0]], axis=-1)


def tool_positions(
    grasp_positions: np.ndarray, grasp_rotations: np.ndarray, pad_depth: float
) -> np.ndarray:
    """(N, 3) GPD hand-base centres -> right_gripper origins (see the module docstring)."""
    a = np.asarray(grasp_rotations)[..., :, 0]
    return np.asarray(grasp_positions) + (pad_depth - PAD_CENTRE_Z) * a


def pregrasp_positions(tool_pos: np.ndarray, tool_rot: np.ndarray, distance: float) -> np.ndarray:
    """Tool origins ``distance`` back along the approach (tool z)."""
    return tool_pos - distance * tool_rot[..., :, 2]


def lift_positions(tool_pos: np.ndarray, distance: float) -> np.ndarray:
    """Tool origins raised by ``distance`` along the base frame's +z."""
    return tool_pos + np.array([0.0, 0.0, distance])


def closing_region(
    open_gap: float, cube_half: float, palm_z: float
) -> tuple[np.ndarray, np.ndarray]:
    """Box (lo, hi) in the tool frame whose cloud points are the object the fingers close on.

    A voxel whose centre lies between the open pads' inner faces (|y| < open_gap / 2), from
    the palm (the knuckles' top face, ``palm_z``) to ``cube_half`` past the pad ends along z
    and within ``cube_half`` of the pads and finger bars across (|x| < 8 mm + cube_half), is
    left out of the obstacles for that grasp. Why: those are the points the fingers are meant
    to close on, and the paper's 2 cm cubes would otherwise make every object wider than
    open_gap - 2 cm (5.4 cm here) collide with its own gripper; GPD already checked that its
    fingers clear them. Voxels beside the pads (|y| >= open_gap / 2), behind the palm or beyond
    the pads' reach stay obstacles: a neighbouring object touching a finger still collides.
    """
    half_x = PAD_RADIUS + cube_half
    lo = np.array([-half_x, -0.5 * open_gap, palm_z])
    hi = np.array([half_x, 0.5 * open_gap, PAD_CENTRE_Z + 0.5 * PAD_LENGTH + cube_half])
    return lo, hi
