"""The graspd command: candidates as JSON, clear errors for bad input."""

import json
from pathlib import Path

import numpy as np
import open3d as o3d
import pytest

from graspd.cli import main
from graspd.schema.errors import InvalidArgumentError


def _write_ply(path: Path, points: np.ndarray) -> None:
    pcd = o3d.geometry.PointCloud(o3d.utility.Vector3dVector(points))
    assert o3d.io.write_point_cloud(str(path), pcd)


def test_candidates_json(tmp_path, capsys):
    from services.detection.raycast import render_points
    from tests.scenes import box_mesh

    pts = render_points(
        [box_mesh((0.05, 0.06, 0.1))], np.array([0.0, -0.4, 0.4]), np.array([0.0, 0.0, 0.05])
    )
    scan = tmp_path / "box.ply"
    _write_ply(scan, pts)
    out = tmp_path / "out" / "grasps.json"
    rc = main(
        [
            "candidates",
            str(scan),
            "--viewpoint",
            "0",
            "-0.4",
            "0.4",
            "--num-samples",
            "60",
            "--json",
            str(out),
        ]
    )
    assert rc == 0
    doc = json.loads(out.read_text())
    assert len(doc["grasps"]) > 10
    g = doc["grasps"][0]
    rot = np.stack([g["approach"], g["binormal"], g["axis"]], axis=1)
    assert np.allclose(rot.T @ rot, np.eye(3), atol=1e-6)
    assert set(g["quaternion"]) == {"x", "y", "z", "w"}
    assert 0 < g["width_m"] < 0.1 and g["score"] is None
    assert not list(out.parent.glob(".grasps.json.*")), "no temporary file is left behind"


def test_missing_file_is_a_clear_error(tmp_path, capsys):
    assert main(["candidates", str(tmp_path / "nope.pcd")]) == 2
    assert "cloud: no such file" in capsys.readouterr().err


def test_bad_number_of_samples(tmp_path, capsys):
    scan = tmp_path / "p.ply"
    _write_ply(scan, np.random.default_rng(0).random((50, 3)))
    assert main(["candidates", str(scan), "--num-samples", "0"]) == 2
    assert "num_samples: must be a positive integer" in capsys.readouterr().err


def test_failure_causes_follow_the_paper():
    from graspd.clutter import failure_cause
    from graspd.v1 import robot_pb2 as rb

    slipped = rb.FAILURE_CAUSE_SLIPPED_OR_DROPPED
    # held between both pads at closing (the robot names it), lost later: a drop
    assert failure_cause(slipped, "051_large_clamp") == "dropped_after_lift"
    # no object between both pads: the grasp never formed
    assert failure_cause(slipped, "") == "perception"
    assert failure_cause(rb.FAILURE_CAUSE_NO_CONTACT, "") == "perception"
    for cause in (rb.FAILURE_CAUSE_COLLISION_BEFORE_CLOSING, rb.FAILURE_CAUSE_OBJECT_KNOCKED_OUT):
        assert failure_cause(cause, "") == "collision_before_closing"


def test_clutter_config_samples_more_after_attempts_without_a_plan():
    from graspd.clutter import ClutterConfig

    c = ClutterConfig(num_samples=500, retry_sample_factor=2)
    assert [c.samples_after(k) for k in range(3)] == [500, 1000, 2000]
    assert ClutterConfig().samples_after(2) == 500  # off by default
    big = ClutterConfig(num_samples=5000, retry_sample_factor=2)
    assert big.samples_after(3) == 20_000  # the service's limit
    with pytest.raises(InvalidArgumentError, match="retry_sample_factor"):
        ClutterConfig(retry_sample_factor=0)


def test_clutter_config_passes_the_floor_over_where_asked():
    from graspd.cli import build_parser
    from graspd.cli.bench import clutter_config
    from graspd.clutter import ClutterConfig

    def after(c, k=3):
        return [c.above_plane_after(i) for i in range(k)]

    assert after(ClutterConfig(scenario="active")) == [0.01] * 3  # auto
    assert after(ClutterConfig(scenario="passive")) == [None] * 3
    assert after(ClutterConfig(above_plane="after_no_plan")) == [None, 0.01, 0.01]
    assert after(ClutterConfig(scenario="active", above_plane="never")) == [None] * 3
    assert after(ClutterConfig(above_plane="always", sample_above_plane_m=0.02)) == [0.02] * 3
    for bad, field in (
        ({"above_plane": "sometimes"}, "above_plane"),
        ({"sample_above_plane_m": -0.01}, "sample_above_plane_m"),
    ):
        with pytest.raises(InvalidArgumentError, match=field):
            ClutterConfig(**bad)

    def parsed(*flags):
        args = build_parser().parse_args(
            ["bench", "clutter", "--scenario", "passive", "--out", "x", *flags]
        )
        return clutter_config(args)

    assert after(parsed()) == [None] * 3
    assert after(parsed("--above-plane", "after-no-plan")) == [None, 0.01, 0.01]
    assert after(parsed("--above-plane", "always", "--sample-above-plane-m", "0.02")) == [0.02] * 3
    assert parsed().min_score == 0.5 and parsed("--min-score", "0.8").min_score == 0.8
    with pytest.raises(InvalidArgumentError, match="min_score: must be in"):
        parsed("--min-score", "1.5")


def test_the_runner_passes_over_plans_close_to_a_failed_grasp():
    from graspd.clutter import ClutterConfig, first_untried, position_approach
    from graspd.schema.transforms import quaternions_from_rotations
    from graspd.v1 import planning_pb2

    def plan(position, approach_deg):
        t = np.deg2rad(approach_deg)  # approach tilted about y from straight down
        approach = np.array([np.sin(t), 0.0, -np.cos(t)])
        rot = np.stack([approach, [0.0, 1.0, 0.0], np.cross(approach, [0.0, 1.0, 0.0])], 1)
        q = quaternions_from_rotations(rot[None])[0]
        p = planning_pb2.GraspPlan()
        p.grasp.pose.position.x, p.grasp.pose.position.y, p.grasp.pose.position.z = position
        o = p.grasp.pose.orientation
        o.x, o.y, o.z, o.w = (float(v) for v in q)
        return p

    plans = [plan((0.6, -0.3, -0.1), 0), plan((0.61, -0.3, -0.1), 40), plan((0.65, -0.3, -0.1), 0)]
    identity = {"x": 0.0, "y": 0.0, "z": 0.0, "w": 1.0}
    _, approach = position_approach({"position": [0.6, -0.3, -0.1], "quaternion": identity})
    assert np.allclose(approach, [1.0, 0.0, 0.0])  # a frame's x axis
    failed = [position_approach({"position": [0.6, -0.3, -0.1], "quaternion": _q(plans[0])})]
    assert np.allclose(failed[0][1], [0.0, 0.0, -1.0], atol=1e-9)
    assert first_untried(plans, [], 0.02, 0.35) == 0
    # the first is the failed grasp; the second 1 cm away but tilted 40 degrees: a new grasp
    assert first_untried(plans, failed, 0.02, 0.35) == 1
    # within 20 degrees of a 40-degree tilt too: the third, 5 cm away
    failed.append(position_approach({"position": [0.61, -0.3, -0.1], "quaternion": _q(plans[1])}))
    assert first_untried(plans, failed, 0.02, 0.35) == 2
    failed.append(position_approach({"position": [0.65, -0.3, -0.1], "quaternion": _q(plans[2])}))
    assert first_untried(plans, failed, 0.02, 0.35) == 0  # all tried: the best again
    assert first_untried(plans, failed[:1], 0.0, 0.35) == 0  # off
    with pytest.raises(InvalidArgumentError, match="avoid_failed_m"):
        ClutterConfig(avoid_failed_m=-1.0)


def _q(p) -> dict:
    o = p.grasp.pose.orientation
    return {"x": o.x, "y": o.y, "z": o.z, "w": o.w}
