"""Forward kinematics against pybullet, and IK success and accuracy on random reachable poses."""

from __future__ import annotations

import numpy as np
import pybullet as pb
import pytest

from services.planner.ik import ArmIk, IkParams
from services.planner.kinematics import forward_kinematics, pose_errors, tool_pose
from services.planner.robot_model import (
    ARM_JOINTS,
    END_EFFECTOR_LINK,
    default_urdf_path,
    joint_limits,
    right_arm,
)


@pytest.fixture(scope="module")
def arm():
    return right_arm()


def test_joint_names_and_limits_come_from_the_urdf(arm):
    lower, upper = joint_limits()
    assert arm.joint_names == ARM_JOINTS
    assert lower.shape == upper.shape == (7,)
    assert np.all(lower < upper)
    assert lower[3] == pytest.approx(-0.05) and upper[3] == pytest.approx(2.618)


def test_forward_kinematics_matches_pybullet(arm):
    rng = np.random.default_rng(0)
    q = rng.uniform(arm.lower, arm.upper, (100, 7))
    t = forward_kinematics(arm, q)
    client = pb.connect(pb.DIRECT)
    try:
        body = pb.loadURDF(str(default_urdf_path()), useFixedBase=True, physicsClientId=client)
        index = {}
        for j in range(pb.getNumJoints(body, physicsClientId=client)):
            info = pb.getJointInfo(body, j, physicsClientId=client)
            index[info[1].decode()] = j
            if info[12].decode() == END_EFFECTOR_LINK:
                tip = j
        for k in range(len(q)):
            for name, value in zip(arm.joint_names, q[k], strict=True):
                pb.resetJointState(body, index[name], value, physicsClientId=client)
            state = pb.getLinkState(
                body, tip, computeForwardKinematics=True, physicsClientId=client
            )
            r = np.array(pb.getMatrixFromQuaternion(state[5])).reshape(3, 3)
            assert np.linalg.norm(np.array(state[4]) - t[k, :3, 3]) < 1e-3
            assert np.abs(r - t[k, :3, :3]).max() < 1e-4
    finally:
        pb.disconnect(client)


def test_ik_solves_random_reachable_poses(arm):
    rng = np.random.default_rng(1)
    q = rng.uniform(arm.lower, arm.upper, (2000, 7))
    r, p = tool_pose(arm, q)
    sol = ArmIk(arm).solve(r, p)
    solved = sol.counts() > 0
    assert solved.mean() >= 0.99
    r_fk, p_fk = tool_pose(arm, sol.q)
    pos_err, rot_err = pose_errors(r_fk, p_fk, r[sol.pose_index], p[sol.pose_index])
    assert pos_err.max() <= 1e-3
    assert rot_err.max() <= np.deg2rad(0.5)
    assert arm.within_limits(sol.q).all()
    # several distinct arm configurations per pose (the free-joint grid), none duplicated
    key = np.c_[sol.pose_index, np.round(sol.q, 6)]
    assert len(np.unique(key, axis=0)) == len(key)
    assert np.median(sol.counts()[solved]) > 4


def test_ik_is_deterministic(arm):
    rng = np.random.default_rng(2)
    r, p = tool_pose(arm, rng.uniform(arm.lower, arm.upper, (50, 7)))
    ik = ArmIk(arm, IkParams(free_samples=16))
    a, b = ik.solve(r, p), ik.solve(r, p)
    assert np.array_equal(a.q, b.q) and np.array_equal(a.pose_index, b.pose_index)


def test_fixed_free_follows_a_branch(arm):
    rng = np.random.default_rng(3)
    q = rng.uniform(arm.lower + 0.3, arm.upper - 0.3, (200, 7))
    r, p = tool_pose(arm, q)
    ik = ArmIk(arm)
    sol = ik.solve(r, p)
    # re-solving each solution's own pose on its free value and branch gives it back
    q2, ok = ik.solve_fixed_free(r[sol.pose_index], p[sol.pose_index], sol.q[:, 0], sol.branch)
    assert ok.all()
    assert np.abs(q2 - sol.q).max() < 1e-6
    # and a pose 1 cm away stays close in joint space
    q3, ok3 = ik.solve_fixed_free(
        r[sol.pose_index], p[sol.pose_index] + [0.0, 0.0, 0.01], sol.q[:, 0], sol.branch
    )
    assert np.median(np.abs(q3[ok3] - sol.q[ok3]).max(axis=1)) < 0.1


def test_unreachable_pose_has_no_solution(arm):
    sol = ArmIk(arm).solve(np.eye(3)[None], np.array([[3.0, 0.0, 0.0]]))
    assert len(sol) == 0 and sol.counts().tolist() == [0]
