"""Antipodal labels on analytic meshes whose answer is known."""

import numpy as np
import pytest
import trimesh

from graspd.schema.errors import InvalidArgumentError
from services.detection.grasps import Grasps
from services.detection.hand import HandGeometry
from services.detection.training.antipodal import (
    AntipodalParams,
    MeshSurface,
    ReferenceParams,
    antipodal_labels,
    label_candidates,
    reference_labels,
)

HAND = HandGeometry()
PARAMS = AntipodalParams()


def _grasp(position, approach, binormal) -> Grasps:
    a = np.asarray(approach, float)
    b = np.asarray(binormal, float)
    a /= np.linalg.norm(a)
    b /= np.linalg.norm(b)
    rot = np.stack([a, b, np.cross(a, b)], axis=1)[None]
    return Grasps(np.asarray(position, float)[None], rot, np.zeros(1))


@pytest.fixture(scope="module")
def box_surface():
    return MeshSurface.from_trimesh(trimesh.creation.box(extents=[0.05, 0.07, 0.1]), PARAMS)


@pytest.fixture(scope="module")
def sphere_surface():
    return MeshSurface.from_trimesh(trimesh.creation.icosphere(4, radius=0.03), PARAMS)


def test_box_across_two_parallel_faces_is_positive(box_surface):
    # Top-down (approach -z), closing along x across the 5 cm faces, base 3 cm above the top.
    g = _grasp([0.0, 0.0, 0.08], [0, 0, -1], [1, 0, 0])
    assert antipodal_labels(g, box_surface, HAND, PARAMS).all()
    # Closing along y across the 7 cm faces, from the side.
    g = _grasp([0.06, 0.0, 0.0], [-1, 0, 0], [0, 1, 0])
    assert antipodal_labels(g, box_surface, HAND, PARAMS).all()


def test_box_across_an_edge_is_negative(box_surface):
    # Closing diagonally in the x-y plane: the fingers meet vertical edges, whose faces are at
    # 45 degrees to the closing direction.
    d = np.array([1.0, 1.0, 0.0]) / np.sqrt(2)
    g = _grasp([0.0, 0.0, 0.08], [0, 0, -1], d)
    assert not antipodal_labels(g, box_surface, HAND, PARAMS).any()
    # Approaching a vertical edge head-on and closing across it.
    g = _grasp(-0.075 * d + [0, 0, 0], d, [-d[1], d[0], 0.0])
    assert not antipodal_labels(g, box_surface, HAND, PARAMS).any()


def test_sphere_through_its_centre_is_positive(sphere_surface):
    g = _grasp([0.0, 0.0, 0.05], [0, 0, -1], [1, 0, 0])
    assert antipodal_labels(g, sphere_surface, HAND, PARAMS).all()


def test_sphere_far_off_centre_is_negative(sphere_surface):
    # The hand's slab (2 cm thick) passes 2.5 cm from the centre: only a cap between the
    # fingers, its extreme normals tilted about 30 degrees from the closing direction.
    g = _grasp([0.0, 0.0, 0.05], [0, 0, -1], [1, 0, 0])
    g = Grasps(g.positions + np.array([0.0, 0.025, 0.0]), g.rotations, g.widths)
    assert not antipodal_labels(g, sphere_surface, HAND, PARAMS).any()


def test_nothing_between_the_fingers_is_negative(box_surface):
    g = _grasp([0.0, 0.5, 0.0], [0, 0, -1], [1, 0, 0])
    assert not antipodal_labels(g, box_surface, HAND, PARAMS).any()


# -- the reference's full-antipodal label ------------------------------------------------------

REF = ReferenceParams()


def _can_with_rim(proud_m: float, rim_height_m: float) -> MeshSurface:
    """A 3 cm-radius can, 10 cm tall (top at z = 0.05), with a ring at its top standing
    ``proud_m`` out of the wall."""
    can = trimesh.creation.cylinder(radius=0.03, height=0.1, sections=128)
    rim = trimesh.creation.annulus(0.029, 0.03 + proud_m, rim_height_m, sections=128)
    rim.apply_translation([0.0, 0.0, 0.05 - rim_height_m / 2])
    return MeshSurface.from_trimesh(trimesh.util.concatenate([can, rim]), REF)


def test_reference_box_across_two_parallel_faces_is_positive(box_surface):
    g = _grasp([0.0, 0.0, 0.08], [0, 0, -1], [1, 0, 0])
    assert reference_labels(g, box_surface, HAND, REF).all()
    g = _grasp([0.06, 0.0, 0.0], [-1, 0, 0], [0, 1, 0])
    assert reference_labels(g, box_surface, HAND, REF).all()


def test_reference_box_across_an_edge_is_negative(box_surface):
    d = np.array([1.0, 1.0, 0.0]) / np.sqrt(2)
    g = _grasp([0.0, 0.0, 0.08], [0, 0, -1], d)
    assert not reference_labels(g, box_surface, HAND, REF).any()
    g = _grasp(-0.075 * d, d, [-d[1], d[0], 0.0])
    assert not reference_labels(g, box_surface, HAND, REF).any()


def test_reference_sphere_through_and_off_its_centre(sphere_surface):
    g = _grasp([0.0, 0.0, 0.05], [0, 0, -1], [1, 0, 0])
    assert reference_labels(g, sphere_surface, HAND, REF).all()
    off = Grasps(g.positions + np.array([0.0, 0.025, 0.0]), g.rotations, g.widths)
    assert not reference_labels(off, sphere_surface, HAND, REF).any()


def test_reference_a_rim_2mm_proud_of_the_wall_is_grasped_with_the_wall():
    # Top-down over the can's top, closing across it: the fingers meet the rim first; the wall
    # 2 mm further in lies within the 3 mm extremal band, so both count as viable.
    surface = _can_with_rim(0.002, 0.004)
    g = _grasp([0.0, 0.0, 0.09], [0, 0, -1], [1, 0, 0])
    assert reference_labels(g, surface, HAND, REF).all()
    # A lip 2 mm tall standing 6 mm out: only the lip is extremal, too little surface to hold.
    lip = _can_with_rim(0.006, 0.002)
    assert not reference_labels(g, lip, HAND, REF).any()


def test_reference_nothing_between_the_fingers_is_negative(box_surface):
    g = _grasp([0.0, 0.5, 0.0], [0, 0, -1], [1, 0, 0])
    assert not reference_labels(g, box_surface, HAND, REF).any()


def test_min_viable_counts_as_the_references_surface_area():
    # 6 points of a 3 mm voxel grid: 54 mm^2, 54 samples at 1 mm spacing, 24 at 1.5 mm.
    assert REF.min_samples(1.0 / 0.001**2) == 54
    assert REF.min_samples(1.0 / 0.0015**2) == 24
    assert REF.min_samples(1.0 / 0.003**2) == 6


def test_label_names_are_checked(box_surface):
    g = _grasp([0.0, 0.0, 0.08], [0, 0, -1], [1, 0, 0])
    assert label_candidates(g, box_surface, HAND, "pairwise", PARAMS).all()
    assert label_candidates(g, box_surface, HAND, "reference", REF).all()
    with pytest.raises(InvalidArgumentError):
        label_candidates(g, box_surface, HAND, "other")
