"""The unobserved volume U: behind a seen wall is hidden, in front of it is observed."""

import numpy as np
import open3d as o3d
import pytest

from services.detection.raycast import render_points
from services.detection.visibility import VisibilityModel


@pytest.fixture(scope="module")
def wall_model():
    # A 40 x 40 cm wall at z = 0.5 m in front of a camera at the origin looking along +z.
    wall = o3d.geometry.TriangleMesh.create_box(0.4, 0.4, 0.01)
    wall.translate([-0.2, -0.2, 0.5])
    eye = np.zeros(3)
    pts = render_points([wall], eye, np.array([0.0, 0.0, 0.5]), fov_deg=60.0)
    seen = np.ones((len(pts), 1), dtype=bool)
    return VisibilityModel.from_cloud(pts, seen, eye[None]), pts


def test_behind_wall_is_unobserved_and_in_front_is_observed(wall_model):
    model, _ = wall_model
    behind = np.array([[0.0, 0.0, 0.52], [0.05, -0.03, 0.6], [-0.1, 0.1, 0.8]])
    front = np.array([[0.0, 0.0, 0.48], [0.05, -0.03, 0.3], [-0.01, 0.01, 0.05]])
    assert model.unobserved(behind).all()
    assert not model.unobserved(front).any()


def test_beside_the_wall_is_observed_and_behind_camera_is_not(wall_model):
    model, _ = wall_model
    # Far beyond the wall but off to its side: the rays there saw nothing, i.e. free space.
    assert not model.unobserved(np.array([[0.32, 0.0, 0.75]])).any()
    assert model.unobserved(np.array([[0.0, 0.0, -0.2]])).all()
    # Outside everything the camera imaged (a wide angle near the lens): never observed.
    assert model.unobserved(np.array([[-0.1, 0.1, 0.05]])).all()


def test_two_cameras_each_see_what_the_other_cannot():
    wall = o3d.geometry.TriangleMesh.create_box(0.2, 0.2, 0.01)
    wall.translate([-0.1, -0.1, -0.005])
    eyes = np.array([[0.0, 0.0, 0.5], [0.0, 0.0, -0.5]])
    a = render_points([wall], eyes[0], np.zeros(3), fov_deg=50.0)
    b = render_points([wall], eyes[1], np.zeros(3), fov_deg=50.0)
    seen = np.zeros((len(a) + len(b), 2), dtype=bool)
    seen[: len(a), 0] = True
    seen[len(a) :, 1] = True
    both = VisibilityModel.from_cloud(np.concatenate([a, b]), seen, eyes)
    only_top = VisibilityModel.from_cloud(a, np.ones((len(a), 1), bool), eyes[:1])
    below = np.array([[0.0, 0.0, -0.05]])
    assert only_top.unobserved(below).all()
    assert not both.unobserved(below).any()


def test_grid_queries_match_point_queries(wall_model):
    model, _ = wall_model
    rng = np.random.default_rng(0)
    positions = rng.uniform([-0.1, -0.1, 0.4], [0.1, 0.1, 0.6], size=(5, 3))
    q, _ = np.linalg.qr(rng.normal(size=(5, 3, 3)))
    q *= np.sign(np.linalg.det(q))[:, None, None]
    steps = (np.linspace(0, 0.06, 4), np.linspace(-0.05, 0.05, 5), np.linspace(-0.01, 0.01, 3))
    grid = model.unobserved_grid(positions, q, steps)
    mesh = np.stack(np.meshgrid(*steps, indexing="ij"), axis=-1)
    world = positions[:, None, None, None] + np.einsum("nij,abcj->nabci", q, mesh)
    assert np.array_equal(grid, model.unobserved(world))
    assert grid.any() and not grid.all()
