"""Candidates on synthetic boxes and cylinders, where widths and approaches are known."""

import numpy as np
import pytest

from services.detection.candidates import sample_grasp_candidates
from services.detection.hand import HandGeometry
from services.detection.hand_search import orientation_angles
from services.detection.params import CandidateParams
from tests.scenes import box_mesh, cylinder_mesh, dense_surface, stereo_cloud, to_hand_frame

HAND = HandGeometry()
BOX = (0.05, 0.07, 0.12)
RADIUS, HEIGHT = 0.03, 0.14


@pytest.fixture(scope="module")
def box_scene():
    mesh = box_mesh(BOX)
    cloud = stereo_cloud(mesh, np.array([0.0, 0.0, BOX[2] / 2]))
    cs = sample_grasp_candidates(cloud, HAND, CandidateParams(num_samples=400, seed=3))
    return mesh, cloud, cs


@pytest.fixture(scope="module")
def cylinder_scene():
    mesh = cylinder_mesh(RADIUS, HEIGHT)
    cloud = stereo_cloud(mesh, np.array([0.0, 0.0, HEIGHT / 2]))
    cs = sample_grasp_candidates(cloud, HAND, CandidateParams(num_samples=400, seed=3))
    return mesh, cloud, cs


def _true_widths(surface: np.ndarray, grasps) -> np.ndarray:
    """Extent along the closing direction of the ground-truth surface between the fingers."""
    out = np.full(len(grasps), np.nan)
    for i in range(len(grasps)):
        loc = to_hand_frame(surface, grasps.positions[i], grasps.rotations[i])
        m = (loc[:, 0] >= 0) & (loc[:, 0] <= HAND.depth)
        m &= (np.abs(loc[:, 1]) < HAND.inner_half_width) & (np.abs(loc[:, 2]) <= HAND.height / 2)
        if m.any():
            out[i] = loc[m, 1].max() - loc[m, 1].min()
    return out


def _box_face_normals(samples: np.ndarray) -> np.ndarray:
    """Outward normal of the box face each sample lies on (NaN off faces)."""
    half = np.array([BOX[0] / 2, BOX[1] / 2])
    normals = np.full(samples.shape, np.nan)
    for axis in range(2):
        for sign in (-1, 1):
            on = np.abs(samples[:, axis] - sign * half[axis]) < 1e-3
            normals[on] = 0.0
            normals[on, axis] = sign
    on_top = np.abs(samples[:, 2] - BOX[2]) < 1e-3
    normals[on_top] = [0.0, 0.0, 1.0]
    return normals


def test_box_candidates_facing_a_face_have_its_width(box_scene):
    mesh, cloud, cs = box_scene
    g = cs.grasps
    face = _box_face_normals(g.sample_points)
    facing = np.einsum("ij,ij->i", g.approaches, np.nan_to_num(face)) < -np.cos(np.radians(5))
    # Square to the box (approach and closing direction along box axes) the region between
    # the fingers cuts the seen faces in rectangles, so the width is known. Near an edge the
    # curvature axis is the edge, which gives such hands on every face. (A tilted hand's
    # width depends on where its slab cuts the 3 mm voxels, a sampling effect, not tested.)
    square = (np.abs(g.binormals) > np.cos(np.radians(2))).any(axis=1)
    square &= (np.abs(g.approaches) > np.cos(np.radians(2))).any(axis=1)
    sel = np.flatnonzero(facing & square)
    assert len(sel) >= 10, "the box should give candidates square to its faces"
    sub = g[sel]
    # Truth from the seen surface: the back and bottom faces are hidden from both cameras.
    truth = _true_widths(dense_surface(mesh, viewpoints=cloud.viewpoints), sub)
    err = np.abs(sub.widths - truth)
    assert np.nanmax(err) <= 0.003, f"worst width error {np.nanmax(err) * 1000:.2f} mm"
    square = np.ones(len(sub), dtype=bool)
    for axis, size in ((0, BOX[0]), (1, BOX[1])):
        along = square & (np.abs(sub.binormals[:, axis]) > np.cos(np.radians(2)))
        spans = along & (truth > size - 1e-3)  # both sides lie between the fingers
        assert spans.sum() >= 3
        assert np.allclose(sub.widths[spans], size, atol=0.003), sub.widths[spans]


def test_box_zero_angle_candidates_are_anti_parallel_to_the_face(box_scene):
    _, _, cs = box_scene
    g = cs.grasps
    face = _box_face_normals(g.sample_points)
    # Samples at least 1.5 cm inside a face: all neighbours share the face normal, so the
    # orientation at angle 0 approaches straight against it.
    centre = np.array([0.0, 0.0, BOX[2] / 2])
    half = np.array(BOX) / 2
    inside = half - np.abs(g.sample_points - centre)  # distance to each pair of faces
    on_face = np.isfinite(face[:, 0])
    on_axis = np.argmax(np.nan_to_num(np.abs(face)), axis=1)
    other = np.where(np.arange(3)[None, :] == on_axis[:, None], np.inf, inside)
    interior = on_face & (other.min(axis=1) > 0.015)
    k = CandidateParams().num_orientations
    assert np.isclose(orientation_angles(k)[k // 2], 0.0)
    picked = interior & (cs.orientation == k // 2)
    assert picked.sum() >= 10
    cos = np.einsum("ij,ij->i", g.approaches[picked], face[picked])
    assert (cos < -np.cos(np.radians(5))).all(), np.degrees(np.arccos(-cos)).max()


def test_cylinder_widths_equal_the_diameter(cylinder_scene):
    _, cloud, cs = cylinder_scene
    g = cs.grasps
    bisector = cloud.viewpoints.mean(axis=0)[:2]
    bisector /= np.linalg.norm(bisector)
    radial = g.sample_points[:, :2] / np.linalg.norm(g.sample_points[:, :2], axis=1, keepdims=True)
    on_side = (g.sample_points[:, 2] > 0.03) & (g.sample_points[:, 2] < HEIGHT - 0.03)
    # Both tangent points along the closing direction are visible to one camera or the other
    # when the sample faces the cameras (within 15 degrees of their bisector).
    facing_cameras = radial @ bisector > np.cos(np.radians(15))
    horizontal_approach = np.abs(g.approaches[:, 2]) < np.sin(np.radians(5))
    radial_approach = np.einsum("ij,ij->i", g.approaches[:, :2], radial) < -np.cos(np.radians(5))
    sel = on_side & facing_cameras & horizontal_approach & radial_approach
    assert sel.sum() >= 10
    assert np.allclose(g.widths[sel], 2 * RADIUS, atol=0.003), g.widths[sel]
    # Their hand axis is the cylinder's axis: the axis of major principal curvature.
    assert (np.abs(g.axes[sel, 2]) > np.cos(np.radians(5))).all()


@pytest.mark.parametrize("scene", ["box_scene", "cylinder_scene"])
def test_no_finger_collision_and_points_between_fingers(scene, request):
    _, _, cs = request.getfixturevalue(scene)
    pts = cs.prepared.points
    g = cs.grasps
    assert len(g) > 50
    ihw, half_od, t = HAND.inner_half_width, HAND.outer_diameter / 2, HAND.palm_thickness
    for i in range(len(g)):
        loc = to_hand_frame(pts, g.positions[i], g.rotations[i])
        slab = np.abs(loc[:, 2]) <= HAND.height / 2
        ay = np.abs(loc[:, 1])
        finger = slab & (ay >= ihw) & (ay <= half_od) & (loc[:, 0] >= -t)
        finger &= loc[:, 0] < HAND.depth - 1e-5
        palm = slab & (ay < ihw) & (loc[:, 0] >= -t) & (loc[:, 0] < -1e-5)
        closing = slab & (ay < ihw) & (loc[:, 0] >= 0) & (loc[:, 0] <= HAND.depth)
        assert not finger.any(), f"grasp {i}: {finger.sum()} points inside a finger"
        assert not palm.any(), f"grasp {i}: {palm.sum()} points inside the palm"
        assert closing.any(), f"grasp {i}: nothing between the fingers"

        # The search works in float32: a point on the region's boundary (touching the palm or
        # level with the fingertips) may fall either side of it.
        def width(tol: float, loc: np.ndarray = loc) -> float:
            ay = np.abs(loc[:, 1])
            m = (np.abs(loc[:, 2]) <= HAND.height / 2 + tol) & (ay < ihw + tol)
            m &= (loc[:, 0] >= -tol) & (loc[:, 0] <= HAND.depth + tol)
            return loc[m, 1].max() - loc[m, 1].min() if m.any() else 0.0

        tol = 1e-5
        strict_w, loose_w = width(-tol), width(tol)
        assert strict_w - tol <= g.widths[i] <= loose_w + tol
        assert g.widths[i] < HAND.max_width


def test_rotations_are_right_handed_gpd_frames(box_scene):
    g = box_scene[2].grasps
    eye = np.einsum("nji,njk->nik", g.rotations, g.rotations)
    assert np.allclose(eye, np.eye(3), atol=1e-6)
    assert np.allclose(np.linalg.det(g.rotations), 1.0, atol=1e-6)
    assert np.allclose(np.cross(g.approaches, g.binormals), g.axes, atol=1e-6)


def test_same_seed_same_candidates_and_workers_do_not_matter(box_scene):
    _, cloud, cs = box_scene
    again = sample_grasp_candidates(
        cloud, HAND, CandidateParams(num_samples=400, seed=3, workers=1)
    )
    assert np.array_equal(cs.grasps.positions, again.grasps.positions)
    assert np.array_equal(cs.grasps.rotations, again.grasps.rotations)
    assert np.array_equal(cs.grasps.widths, again.grasps.widths)
    other = sample_grasp_candidates(cloud, HAND, CandidateParams(num_samples=400, seed=4))
    assert not np.array_equal(other.grasps.sample_points[:10], cs.grasps.sample_points[:10])


def test_grasp_region_forms_restrict_the_samples(box_scene):
    from services.detection.cloud import Box, GraspRegion

    _, cloud, _ = box_scene
    params = CandidateParams(num_samples=40, seed=1)
    top = Box.create([-0.03, -0.04, BOX[2] - 0.002], [0.03, 0.04, BOX[2] + 0.002])
    cs = sample_grasp_candidates(cloud, HAND, params, GraspRegion(box=top))
    assert len(cs.grasps) > 0 and top.contains(cs.grasps.sample_points).all()
    idx = np.flatnonzero(cloud.points[:, 0] > BOX[0] / 2 - 1e-4)  # the front face's points
    cs = sample_grasp_candidates(cloud, HAND, params, GraspRegion.from_indices(idx))
    assert len(cs.grasps) > 0 and (cs.grasps.sample_points[:, 0] > BOX[0] / 2 - 0.002).all()
    pts = np.array([[BOX[0] / 2, 0.0, 0.06], [0.0, BOX[1] / 2, 0.03]])
    cs = sample_grasp_candidates(cloud, HAND, params, GraspRegion.from_sample_points(pts))
    assert cs.num_samples == 2 and len(cs.grasps) > 0
    assert {tuple(p) for p in cs.grasps.sample_points} <= {tuple(p) for p in pts}


def _head_on_candidates(cloud, params):
    """Candidates at the cylinder's side facing +x, and how head-on (approach -x) each is."""
    from services.detection.cloud import GraspRegion

    sample = np.array([[RADIUS, 0.0, HEIGHT / 2]])
    cs = sample_grasp_candidates(cloud, HAND, params, GraspRegion.from_sample_points(sample))
    return cs, cs.grasps.rotations[:, :, 0] @ np.array([-1.0, 0.0, 0.0])


def test_points_behind_the_hand_reject_the_orientation(cylinder_scene):
    """The reference's rule: a point within reach behind the starting base (where the wrist
    goes) drops the orientation; the palm slab alone would keep it."""
    from services.detection.cloud import ViewCloud

    _, cloud, _ = cylinder_scene
    on = CandidateParams(num_samples=1)
    off = CandidateParams(num_samples=1, check_behind_hand=False)
    _, facing = _head_on_candidates(cloud, on)
    assert (facing > 0.999).any()  # nothing behind: the head-on hand survives the check
    # A 2 x 2 cm patch 8 cm in front of the side: 3 cm behind the hand's starting base for the
    # head-on approach, within the reference's 11 cm radius.
    g = np.linspace(-0.01, 0.01, 9)
    patch = np.array([[RADIUS + 0.08, y, HEIGHT / 2 + z] for y in g for z in g])
    blocked = ViewCloud.create(np.vstack([cloud.points, patch]), viewpoints=cloud.viewpoints)
    _, facing_off = _head_on_candidates(blocked, off)
    assert (facing_off > 0.999).any()
    _, facing_on = _head_on_candidates(blocked, on)
    # cos(t) * 8 cm > 5 cm for every orientation within 51 degrees of head-on.
    assert not (facing_on > np.cos(np.radians(50))).any()


def test_aperture_filter_drops_grasps_wider_than_max_aperture():
    wide = (0.09, 0.04, 0.12)
    mesh = box_mesh(wide)
    cloud = stereo_cloud(mesh, np.array([0.0, 0.0, wide[2] / 2]))
    unbounded = sample_grasp_candidates(
        cloud, HAND, CandidateParams(num_samples=300, seed=2, max_aperture=None)
    )
    assert (unbounded.grasps.widths > 0.085).any()
    bounded = sample_grasp_candidates(cloud, HAND, CandidateParams(num_samples=300, seed=2))
    assert len(bounded.grasps) > 0 and (bounded.grasps.widths <= 0.085).all()
    kept = unbounded.grasps.widths <= 0.085
    assert np.array_equal(bounded.grasps.positions, unbounded.grasps.positions[kept])
    # The closing-region points follow their candidates.
    held = np.bincount(bounded.closing.candidate, minlength=len(bounded.grasps))
    held_before = np.bincount(unbounded.closing.candidate, minlength=len(unbounded.grasps))
    assert np.array_equal(held, held_before[kept])
    narrow = sample_grasp_candidates(
        cloud, HAND, CandidateParams(num_samples=300, seed=2, min_aperture=0.05)
    )
    assert len(narrow.grasps) > 0 and (narrow.grasps.widths >= 0.05).all()


@pytest.mark.parametrize(
    "kwargs, field",
    [
        ({"max_aperture": -0.01}, "max_aperture"),
        ({"min_aperture": float("nan")}, "min_aperture"),
        ({"min_aperture": 0.06, "max_aperture": 0.05}, "min_aperture"),
    ],
)
def test_bad_apertures_name_the_field(kwargs, field):
    from graspd.schema.errors import InvalidArgumentError

    with pytest.raises(InvalidArgumentError) as info:
        CandidateParams(**kwargs)
    assert info.value.field == field
