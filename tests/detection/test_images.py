"""Grasp images: channel layouts, known values on flat faces, agreement of the two paths."""

import numpy as np
import pytest

from services.detection.candidates import sample_grasp_candidates
from services.detection.grasps import Grasps
from services.detection.hand import HandGeometry
from services.detection.hand_search import ClosingRegionPoints
from services.detection.images import (
    channel_names,
    grasp_images,
    num_channels,
    points_in_closing_regions,
)
from services.detection.neighbors import NeighborIndex
from services.detection.params import CandidateParams, ImageParams
from tests.scenes import box_mesh, stereo_cloud

HAND = HandGeometry()


@pytest.fixture(scope="module")
def box_candidates():
    cloud = stereo_cloud(box_mesh((0.05, 0.07, 0.12)), np.array([0.0, 0.0, 0.06]))
    return sample_grasp_candidates(cloud, HAND, CandidateParams(num_samples=150, seed=5))


def _flat_patch(depth: float):
    """One top-down grasp whose closing region holds a flat patch facing the hand."""
    # Columns: approach = -z (top-down), binormal = +x, hand axis = -y.
    rot = np.stack([[0, 0, -1.0], [1.0, 0, 0], [0, -1.0, 0]], axis=1)[None]
    assert np.isclose(np.linalg.det(rot[0]), 1.0)
    grasps = Grasps(np.array([[0.0, 0.0, 0.5]]), rot, np.array([0.04]))
    ys, zs = np.meshgrid(np.linspace(-0.02, 0.02, 81), np.linspace(-0.009, 0.009, 37))
    local = np.stack([np.full(ys.size, depth), ys.ravel(), zs.ravel()], axis=1)
    world = grasps.positions[0] + local @ rot[0].T
    normals = np.tile(-rot[0][:, 0], (len(world), 1))  # facing the hand: against the approach
    closing = ClosingRegionPoints(
        np.zeros(len(world), np.int64), np.arange(len(world)), local.astype(np.float32)
    )
    return grasps, closing, world, normals


def test_flat_face_gives_constant_height_and_its_normal():
    grasps, closing, _, normals = _flat_patch(depth=0.03)
    img = grasp_images(grasps, closing, normals, None, HAND, ImageParams("12"), np.float32)[0]
    i_o, n_a, n_b, n_c = img[0], img[1], img[2], img[3]  # projection along the approach
    covered = i_o > 0
    assert covered.sum() > 100
    expected = (int(0.03 / HAND.depth * 60) + 1) / 60.0
    assert np.allclose(i_o[covered], expected)
    assert np.allclose(n_a[covered], 1.0) and np.allclose(n_b[covered], 0.0)
    assert np.allclose(n_c[covered], 0.0)
    assert np.array_equal(covered, n_a > 0)
    # Seen from the side (along the binormal) the face is a line at one approach depth.
    side = img[4]
    rows = np.flatnonzero(side.max(axis=1) > 0)
    assert len(rows) == 1 and rows[0] == int(0.03 / HAND.depth * 60)


def test_channel_counts_and_names(box_candidates):
    for rep, count in (("15", 15), ("12", 12), ("3", 3), ("kappler", 3)):
        img = box_candidates.images(ImageParams(rep))
        assert img.shape == (len(box_candidates.grasps), count, 60, 60)
        assert img.dtype == np.uint8
        assert len(channel_names(rep)) == num_channels(rep) == count
    assert channel_names("kappler") == ["approach:I_o", "approach:I_u", "approach:I_f"]


def test_representations_share_channels(box_candidates):
    full = box_candidates.images(ImageParams("15"), np.float32)
    twelve = box_candidates.images(ImageParams("12"), np.float32)
    three = box_candidates.images(ImageParams("3"), np.float32)
    kappler = box_candidates.images(ImageParams("kappler"), np.float32)
    keep = [c for c in range(15) if c % 5 != 1]
    assert np.array_equal(full[:, keep], twelve)
    assert np.array_equal(full[:, 12:15], three)
    assert np.array_equal(full[:, 0:2], kappler[:, 0:2])
    assert (full >= 0).all() and (full <= 1).all()
    # uint8 is round(255 * value).
    as_u8 = box_candidates.images(ImageParams("15"))
    assert np.abs(as_u8.astype(np.float64) - 255 * full).max() <= 0.5 + 1e-6


def test_unobserved_cells_of_top_down_hands(box_candidates):
    from services.detection.images import _unobserved_cells

    g = box_candidates.grasps
    top = 0.12
    down = (g.approaches[:, 2] < -np.cos(np.radians(3))) & (g.sample_points[:, 2] > top - 1e-3)
    assert down.sum() >= 3
    sub = g[np.flatnonzero(down)]
    grid = 12
    u = _unobserved_cells(sub, box_candidates.prepared.visibility, HAND, grid)
    c = (np.arange(grid) + 0.5) / grid
    steps = (c * HAND.depth, (2 * c - 1) * HAND.inner_half_width, (c - 0.5) * HAND.height)
    mesh = np.stack(np.meshgrid(*steps, indexing="ij"), axis=-1)
    world = sub.positions[:, None, None, None] + np.einsum("nij,abcj->nabci", sub.rotations, mesh)
    # In front of the box's front face (+x, toward both cameras) space is seen.
    above = world[..., 0] > 0.025 + 0.005
    inside = (world[..., 2] < top - 0.005) & (world[..., 2] > 0.005)
    inside &= (np.abs(world[..., 0]) < 0.025 - 0.005) & (np.abs(world[..., 1]) < 0.035 - 0.005)
    assert above.any() and inside.any()
    assert not u[above].any(), "space in front of the seen face counts as observed"
    assert u[inside].all(), "the inside of the box is hidden from both cameras"


def test_kappler_free_space_complements_occupied_and_unobserved(box_candidates):
    img = box_candidates.images(ImageParams("kappler"), np.float32)
    i_o, i_u, i_f = img[:, 0], img[:, 1], img[:, 2]
    assert (i_f > 0).mean() > 0.3  # most columns have free voxels in front of the surface
    assert ((i_o > 0) | (i_u > 0) | (i_f > 0)).all()


def test_images_from_arbitrary_grasps_match_the_search(box_candidates):
    cs = box_candidates
    index = NeighborIndex(cs.prepared.points)
    again = points_in_closing_regions(cs.grasps, cs.prepared.points, index, HAND)
    a = cs.images(ImageParams("15"))
    b = grasp_images(
        cs.grasps, again, cs.prepared.normals, cs.prepared.visibility, HAND, ImageParams("15")
    )
    # Points on the region's boundary may fall either side in float32: allow a few pixels.
    assert (a != b).mean() < 0.002


def test_chunked_images_equal_one_call_and_fill_every_channel(box_candidates):
    cs = box_candidates
    params = ImageParams("15")
    direct = grasp_images(
        cs.grasps, cs.closing, cs.prepared.normals, cs.prepared.visibility, HAND, params
    )
    chunked = cs.images(params)  # one chunk per CPU, each writing into its slice
    assert np.array_equal(direct, chunked)
    assert direct.any(axis=(0, 2, 3)).all(), "every channel holds something"


@pytest.mark.parametrize("rep", ["15", "12", "3", "kappler"])
@pytest.mark.parametrize("axis", [1, 2])
def test_mirrored_images_equal_the_images_of_the_mirrored_hand(box_candidates, rep, axis):
    """mirror_images matches grasp_images of the hand frame with column ``axis`` negated.

    A hand frame with its binormal (or hand axis) negated sees the world mirrored in that
    axis: exactly the example a mirror-image object gives the unchanged hand.
    """
    import torch

    from services.detection.training.mirror import mirror_images

    cs = box_candidates
    params = ImageParams(rep)
    a = cs.images(params)
    flipped = cs.grasps.rotations.copy()
    flipped[:, :, axis] *= -1.0
    g = Grasps(cs.grasps.positions, flipped, cs.grasps.widths)
    # Same points between the fingers, with the mirrored local coordinates.
    local = cs.closing.local.copy()
    local[:, axis] *= -1.0
    closing = ClosingRegionPoints(cs.closing.candidate, cs.closing.point, local)
    b = grasp_images(g, closing, cs.prepared.normals, cs.prepared.visibility, HAND, params)
    m = mirror_images(torch.from_numpy(a), rep, axis).numpy()
    assert a.any()
    # The 3-channel image looks along the hand axis and holds normals only: the hand-axis
    # reflection leaves it as it is. Every other case changes.
    assert np.array_equal(a, m) == (rep == "3" and axis == 2)
    diff = np.abs(m.astype(np.int16) - b.astype(np.int16))
    # Inverted heights land within one unit of rounding; a point exactly on a voxel boundary
    # may fall in the neighbouring voxel on the other side.
    assert (diff > 1).mean() < 0.002
    twice = mirror_images(torch.from_numpy(m), rep, axis).numpy()
    assert np.abs(twice.astype(np.int16) - a.astype(np.int16)).max() <= 1


def test_mirror_average_is_the_mean_over_the_four_mirror_images(box_candidates):
    """GraspClassifier.score(mirror_average=True): the mean of the shipped net's scores of an
    image and its three reflections, so a mirrored image scores (almost) the same."""
    import torch

    from services.detection.classifier import GraspClassifier
    from services.detection.training.mirror import mirror_images

    clf = GraspClassifier.load(None, "15", precision="float32")
    images = box_candidates.images(ImageParams("15"))[:64]
    t = torch.from_numpy(images)
    b = mirror_images(t, "15", 1)
    views = [t, b, mirror_images(t, "15", 2), mirror_images(b, "15", 2)]
    expected = np.mean([clf.score(v.numpy()) for v in views], axis=0)
    averaged = clf.score(images, mirror_average=True)
    assert np.allclose(averaged, expected, atol=1e-6)
    assert not np.allclose(averaged, clf.score(images), atol=1e-3)
    # the same four views, up to one unit of height rounding
    again = clf.score(views[3].numpy(), mirror_average=True)
    assert np.abs(again - averaged).max() < 0.02
