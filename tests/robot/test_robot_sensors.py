"""Sensors: noise-free clouds lie on the true surfaces; cameras, viewpoints and indices."""

from __future__ import annotations

import numpy as np
import pytest

from graspd.schema.errors import InvalidArgumentError
from services.robot.render import encode_png
from services.robot.settings import SimSettings
from services.robot.sim import RobotSim


@pytest.fixture(scope="module")
def sim(tmp_path_factory):
    with RobotSim(SimSettings(cache_dir=tmp_path_factory.mktemp("robot_cache"))) as s:
        s.reset_scene(11)
        yield s


def check_frames(capture):
    poses = capture.camera_poses
    assert poses.shape == (len(capture.viewpoints), 4, 4)
    np.testing.assert_allclose(poses[:, :3, 3], capture.viewpoints)
    for t in poses:
        r = t[:3, :3]
        np.testing.assert_allclose(r.T @ r, np.eye(3), atol=1e-6)
        assert np.linalg.det(r) == pytest.approx(1.0, abs=1e-6)
    assert capture.camera_index.dtype == np.int32
    assert capture.camera_index.min() >= 0
    assert capture.camera_index.max() < len(capture.viewpoints)
    # Every point is in front of the camera it is attributed to.
    t = poses[capture.camera_index]
    local = np.einsum("nji,nj->ni", t[:, :3, :3], capture.points - t[:, :3, 3])
    assert np.all(local[:, 2] > 0)


def in_crop(sim, points):
    lay = sim.settings.layout
    lo, hi = np.array(lay.tray_inner_min_xy), np.array(lay.tray_inner_max_xy)
    return np.all((points[:, :2] >= lo) & (points[:, :2] <= hi), axis=1)


def test_passive_noise_free_cloud_lies_on_the_true_surfaces(sim):
    cap = sim.capture("passive", noise=False)
    assert cap.mode == "passive" and len(cap.viewpoints) == 2
    assert len(cap.points) > 20_000
    assert set(np.unique(cap.camera_index)) == {0, 1}
    dist = sim.true_surface_distance(cap.points)
    assert dist.mean() <= 0.003 and np.percentile(dist, 99) < 0.001
    assert in_crop(sim, cap.points).all()
    check_frames(cap)
    # Both sensors look at the tray from the robot's waist, one each side of it.
    target = sim.tray_target
    for t in cap.camera_poses:
        forward = t[:3, 2]
        to_target = (target - t[:3, 3]) / np.linalg.norm(target - t[:3, 3])
        assert forward @ to_target > 0.999
    ys = cap.viewpoints[:, 1]
    assert ys.min() < target[1] < ys.max()


def test_active_noise_free_tsdf_cloud_lies_on_the_true_surfaces(sim):
    cap = sim.capture("active", noise=False)
    assert cap.mode == "active" and len(cap.viewpoints) == sim.settings.sensors.active_frames
    assert len(cap.points) > 5_000
    dist = sim.true_surface_distance(cap.points)
    assert dist.mean() <= 0.003
    check_frames(cap)
    # The 46 cm trajectory keeps the sensor at least 40 cm from the tray's centre.
    path = np.sum(np.linalg.norm(np.diff(cap.viewpoints, axis=0), axis=1))
    assert path == pytest.approx(0.46, abs=0.01)
    ranges = np.linalg.norm(cap.viewpoints - sim.tray_target, axis=1)
    assert ranges.min() >= 0.40
    # Most frames contribute points (the index is the nearest frame that saw the point).
    assert len(np.unique(cap.camera_index)) >= len(cap.viewpoints) - 2
    # The arm is back home afterwards.
    np.testing.assert_allclose(sim.state().joint_positions, sim.home, atol=0.01)


def test_noise_is_seeded_and_realistic(sim):
    a = sim.capture("passive", noise=True, seed=4)
    b = sim.capture("passive", noise=True, seed=4)
    np.testing.assert_array_equal(a.points, b.points)
    clean = sim.capture("passive", noise=False)
    dist = sim.true_surface_distance(a.points)
    # Xtion-like noise at 0.6 m: millimetres, with a few percent of the returns dropped.
    assert 0.0003 < dist.mean() < 0.003
    assert 0.5 * len(clean.points) < len(a.points) < len(clean.points)


def test_capture_rejects_an_unknown_mode(sim):
    with pytest.raises(InvalidArgumentError) as err:
        sim.capture("sideways")
    assert err.value.field == "mode"


def test_render_gives_png_bytes(sim):
    png = sim.render("overview", width=160, height=120)
    assert png[:8] == b"\x89PNG\r\n\x1a\n"
    assert int.from_bytes(png[16:20], "big") == 160 and int.from_bytes(png[20:24], "big") == 120
    custom = sim.render(None, eye=[1.2, -0.35, 0.4], target=[0.6, -0.35, -0.2], width=64, height=48)
    assert custom[:8] == b"\x89PNG\r\n\x1a\n"
    with pytest.raises(InvalidArgumentError) as err:
        sim.render("nowhere")
    assert err.value.field == "camera"
    with pytest.raises(InvalidArgumentError) as err:
        sim.render(None, eye=[0, 0, 0], target=[0, 0, np.nan])
    assert err.value.field == "target"
    # The renderer spun for minutes on a camera 1e7 m away (found by fuzzing).
    with pytest.raises(InvalidArgumentError) as err:
        sim.render(None, eye=[1e7, 0, 0], target=[0.6, -0.35, -0.2])
    assert err.value.field == "eye" and "10 m" in err.value.problem


def test_png_encoder_round_trips_through_matplotlib(tmp_path):
    import matplotlib.image as mpimg

    rgb = np.random.default_rng(0).integers(0, 256, size=(7, 5, 3), dtype=np.uint8)
    path = tmp_path / "x.png"
    path.write_bytes(encode_png(rgb))
    back = mpimg.imread(path)
    np.testing.assert_array_equal(np.round(back[:, :, :3] * 255).astype(np.uint8), rgb)


def test_renders_reuse_the_visual_bodies_across_scenes(sim):
    """A scene's picture does not depend on the scenes rendered before it, and the render
    world's bodies stay bounded by the object set (pybullet never frees a removed body's
    visual data, so making them per scene grew the service without bound)."""
    import pybullet as pb

    sim.reset_scene(3)
    first = sim.render("overview", width=96, height=72)
    bodies = pb.getNumBodies(physicsClientId=sim._render_world.client)
    for seed in (4, 5, 3):
        sim.reset_scene(seed)
        again = sim.render("overview", width=96, height=72)
    assert again == first
    grown = pb.getNumBodies(physicsClientId=sim._render_world.client) - bodies
    assert grown <= 20  # seeds 4 and 5 bring at most 10 new object names each
    sim.reset_scene(11)  # the module's scene, for the tests after this one
