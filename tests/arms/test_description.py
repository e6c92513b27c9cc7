"""Robot descriptions: the presets load and solve their own reachable poses; Baxter's chain from
the URDF is the planner's; a description file of one's own works with the numerical IK; bad
fields are refused naming them."""

from __future__ import annotations

import json

import numpy as np
import pytest

from graspd.schema.errors import InvalidArgumentError
from services.arms.description import PRESETS, load_description, preset
from tests.arms.conftest import urdf_path


@pytest.mark.parametrize("name", PRESETS)
def test_each_preset_solves_its_reachable_poses(name):
    d = preset(name)
    chain = d.chain
    assert len(d.home) == chain.dof
    q = np.random.default_rng(7).uniform(chain.lower, chain.upper, (400, chain.dof))
    poses = d.tcp_poses(q)
    sol, valid = d.solve(poses)
    assert valid.any(axis=1).mean() >= 0.99
    back = d.tcp_poses(sol[valid])
    target = np.repeat(poses, valid.sum(axis=1), axis=0)
    assert np.abs(back[:, :3, 3] - target[:, :3, 3]).max() <= 1e-3
    assert np.all((sol[valid] >= chain.lower - 1e-9) & (sol[valid] <= chain.upper + 1e-9))
    s = d.summary()
    assert s["name"] == name and s["joints"] == chain.names
    assert 0 <= s["gripper"]["min_width_m"] < s["gripper"]["max_width_m"] <= 0.2


def test_baxters_urdf_chain_is_the_planners_arm():
    from services.planner.kinematics import tool_pose
    from services.planner.robot_model import right_arm

    d = preset("baxter")
    q = np.random.default_rng(0).uniform(d.chain.lower, d.chain.upper, (50, 7))
    r, p = tool_pose(right_arm(), q)
    t = d.chain.forward(q)
    assert np.abs(t[:, :3, 3] - p).max() < 1e-9 and np.abs(t[:, :3, :3] - r).max() < 1e-9


def test_a_users_own_arm_from_a_file(tmp_path):
    spec = {
        "name": "xarm7",
        "urdf": str(urdf_path("xarm7")),
        "base_link": "link_base",
        "tool_link": "link_eef",
        "tcp": [0, 0, 0.17],
        "home": [0, 0, 0, 0.5, 0, 0.5, 0],
        "gripper": {"max_width_m": 0.086, "force_n": 50},
    }
    path = tmp_path / "xarm7.json"
    path.write_text(json.dumps(spec))
    d = load_description(path)
    assert d.ik == "numeric" and d.gripper.max_width_m == 0.086 and d.tcp[2, 3] == 0.17
    q = np.random.default_rng(1).uniform(d.chain.lower, d.chain.upper, (40, 7))
    _, valid = d.solve(d.tcp_poses(q))
    assert valid.any(axis=1).mean() >= 0.95
    # a preset with one field replaced
    narrow = load_description({"preset": "panda", "gripper": {"max_width_m": 0.05}})
    assert narrow.ik == "panda" and narrow.gripper.max_width_m == 0.05


@pytest.mark.parametrize(
    ("spec", "field"),
    [
        ({"preset": "kuka"}, "robot.preset"),
        ({"preset": "panda", "tool_link": "no_such_link"}, "tip_link"),
        ({"preset": "panda", "tcp": [0, 0, float("nan")]}, "robot.tcp"),
        ({"preset": "panda", "tcp": [1, 0, 0, 0, 0, 2, 0, 0, 0, 0, 1, 0, 0, 0, 0, 1]}, "robot.tcp"),
        ({"preset": "panda", "gripper": {"max_width_m": 0.3}}, "robot.gripper.max_width_m"),
        ({"preset": "panda", "gripper": {"min_width_m": -0.01}}, "robot.gripper.min_width_m"),
        ({"preset": "panda", "gripper": {"min_width_m": 0.09}}, "robot.gripper.max_width_m"),
        ({"preset": "panda", "home": [0, 0, 0]}, "robot.home"),
        ({"preset": "panda", "ik": "magic"}, "robot.ik"),
        ({"preset": "panda", "colour": "red"}, "robot.colour"),
        (
            {"name": "x", "urdf": "/no/such.urdf", "base_link": "a", "tool_link": "b", "home": []},
            "robot.urdf",
        ),
        ({"name": "x"}, "robot.urdf"),
    ],
)
def test_bad_fields_are_refused_naming_them(spec, field):
    with pytest.raises(InvalidArgumentError) as e:
        load_description(spec)
    assert e.value.field == field, str(e.value)


def test_a_description_file_that_is_not_json_is_refused(tmp_path):
    bad = tmp_path / "arm.json"
    bad.write_text("{not json")
    with pytest.raises(InvalidArgumentError, match="not a JSON description"):
        load_description(bad)
    with pytest.raises(InvalidArgumentError, match="no such file"):
        load_description(tmp_path / "missing.json")
