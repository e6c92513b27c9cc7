"""Antipodal labels on analytic meshes whose answer is known."""

import numpy as np
import pytest
import trimesh

from services.detection.grasps import Grasps
from services.detection.hand import HandGeometry
from services.detection.training.antipodal import AntipodalParams, MeshSurface, antipodal_labels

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
