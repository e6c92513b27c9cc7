"""The robot's static parts: the processed URDF, the gripper's slot, the objects' hulls."""

from __future__ import annotations

import numpy as np
import pybullet as pb
import pytest

from services.common.objects import TEST_OBJECTS
from services.robot.baxter import (
    ARM_JOINTS,
    FINGER_OPEN,
    PAD_GAP_CLOSED,
    PAD_GAP_OPEN,
    Baxter,
    Kinematics,
)
from services.robot.baxter_urdf import PACKAGE_PREFIX, processed_urdf
from services.robot.object_models import (
    DECOMPOSED,
    HULLS_DIR,
    MAX_HULL_VERTICES,
    ObjectLibrary,
    farthest_point_subset,
)


@pytest.fixture(scope="module")
def cache(tmp_path_factory):
    return tmp_path_factory.mktemp("robot_cache")


def test_processed_urdf_has_absolute_paths_and_no_visuals(cache):
    physics = processed_urdf(cache, visuals=False).read_text()
    visual = processed_urdf(cache, visuals=True).read_text()
    assert PACKAGE_PREFIX not in physics and PACKAGE_PREFIX not in visual
    assert "<visual>" not in physics and "<visual>" in visual
    assert processed_urdf(cache, visuals=False) == processed_urdf(cache, visuals=False)


def test_gripper_wide_slot_gives_the_papers_3_to_7_cm(cache):
    client = pb.connect(pb.DIRECT)
    try:
        robot = Baxter(client, cache)
        gaps = []
        for opening in (0.0, 1.0):
            for j, full in zip(robot.fingers, FINGER_OPEN, strict=True):
                pb.resetJointState(robot.body, j, opening * full, physicsClientId=client)
            cp = pb.getClosestPoints(
                robot.body,
                robot.body,
                1.0,
                linkIndexA=robot.pads[0],
                linkIndexB=robot.pads[1],
                physicsClientId=client,
            )
            gaps.append(cp[0][8])
    finally:
        pb.disconnect(client)
    assert gaps[0] == pytest.approx(0.030, abs=2e-4) == pytest.approx(PAD_GAP_CLOSED, abs=2e-4)
    assert gaps[1] == pytest.approx(0.0717, abs=2e-4) == pytest.approx(PAD_GAP_OPEN, abs=2e-4)


def test_joint_limits_come_from_the_urdf(cache):
    kin = Kinematics(cache)
    try:
        lim = kin.robot.limits
        assert len(lim.lower) == len(ARM_JOINTS) == 7
        np.testing.assert_allclose(lim.velocity, [1.5, 1.5, 1.5, 1.5, 4.0, 4.0, 4.0])
        np.testing.assert_allclose(lim.effort, [50, 50, 50, 50, 15, 15, 15])
        assert lim.lower[3] == pytest.approx(-0.05) and lim.upper[3] == pytest.approx(2.618)
    finally:
        kin.close()


def test_ik_reaches_the_tray_top_down(cache):
    kin = Kinematics(cache)
    try:
        down = np.array([[-1.0, 0, 0], [0, 1.0, 0], [0, 0, -1.0]])
        seed = np.array([0.0, -0.55, 0.0, 0.75, 0.0, 1.26, 0.0])
        for x in (0.47, 0.60, 0.73):
            for y in (-0.53, -0.35, -0.17):
                q, err, ang = kin.inverse(np.array([x, y, -0.20]), down, seed)
                assert err < 0.005 and ang < 0.01
                assert np.all(q >= kin.robot.limits.lower) and np.all(q <= kin.robot.limits.upper)
    finally:
        kin.close()


def test_shipped_hulls_match_the_meshes_and_are_small(tmp_path):
    lib = ObjectLibrary(tmp_path)
    for name, info in TEST_OBJECTS.items():
        model = lib.model(name)
        # A shipped file whose key matches is used as is: nothing computed into the cache.
        assert lib.hull_file(name).parent == HULLS_DIR, name
        assert all(len(h) <= MAX_HULL_VERTICES for h in model.hulls)
        assert (len(model.hulls) > 1) == (name in DECOMPOSED), name
        assert model.mass_kg == info.mass_kg <= 0.5
        # Hull extents stay within 2 mm of the mesh's.
        ext_mesh = np.ptp(model.vertices, axis=0)
        ext_hull = np.ptp(model.hull_points, axis=0)
        assert np.all(np.abs(ext_mesh - ext_hull) < 0.002), name
    assert not (tmp_path / "hulls").exists()


def test_farthest_point_subset_keeps_the_extremes():
    rng = np.random.default_rng(0)
    pts = rng.normal(size=(2000, 3))
    sub = farthest_point_subset(pts, 50)
    assert len(sub) == 50
    np.testing.assert_allclose(sub.min(axis=0), pts.min(axis=0))
    np.testing.assert_allclose(sub.max(axis=0), pts.max(axis=0))


def test_gpd_hand_frame_maps_onto_the_gripper_link():
    from services.robot.baxter import gripper_link_pose_from_hand

    approach = np.array([0.0, 0.0, -1.0])
    binormal = np.array([0.0, 1.0, 0.0])
    axis = np.cross(approach, binormal)
    pos, rot = gripper_link_pose_from_hand(
        np.array([0.6, -0.35, 0.0]), np.stack([approach, binormal, axis], 1)
    )
    np.testing.assert_allclose(rot[:, 2], approach)
    np.testing.assert_allclose(rot[:, 1], binormal)
    assert np.linalg.det(rot) == pytest.approx(1.0)
    np.testing.assert_allclose(pos, [0.6, -0.35, -0.0565])
