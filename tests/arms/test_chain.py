"""The URDF chain: forward kinematics agrees with pybullet's to 1e-6 m on every preset arm (and
xArm and Kinova, for the numerical IK), the Jacobian with finite differences, and a URDF
without the named links is refused naming the field."""

from __future__ import annotations

import numpy as np
import pytest

from graspd.schema.errors import InvalidArgumentError
from services.arms.urdf_chain import load_chain
from tests.arms.conftest import ARMS, pybullet_copy, urdf_path


@pytest.mark.parametrize("name", sorted(ARMS))
def test_forward_kinematics_agrees_with_pybullet(name, bullet, tmp_path):
    pb, cid = bullet
    _, base, tip = ARMS[name]
    chain = load_chain(urdf_path(name), base, tip)
    robot = pb.loadURDF(str(pybullet_copy(name, tmp_path)), useFixedBase=True, physicsClientId=cid)
    joints = {}
    links = {}
    for i in range(pb.getNumJoints(robot, physicsClientId=cid)):
        info = pb.getJointInfo(robot, i, physicsClientId=cid)
        joints[info[1].decode()] = i
        links[info[12].decode()] = i
    base_index = links.get(base, -1)
    rng = np.random.default_rng(3)
    worst = 0.0
    for q in rng.uniform(
        np.maximum(chain.lower, -np.pi), np.minimum(chain.upper, np.pi), (25, chain.dof)
    ):
        for j, v in zip(chain.joints, q, strict=True):
            pb.resetJointState(robot, joints[j.name], float(v), physicsClientId=cid)
        tip_state = pb.getLinkState(
            robot, links[tip], computeForwardKinematics=True, physicsClientId=cid
        )
        pos, orn = np.array(tip_state[4]), tip_state[5]
        rot = np.array(pb.getMatrixFromQuaternion(orn)).reshape(3, 3)
        if base_index >= 0:  # the chain's base is a link below the URDF's root
            b = pb.getLinkState(
                robot, base_index, computeForwardKinematics=True, physicsClientId=cid
            )
            rb = np.array(pb.getMatrixFromQuaternion(b[5])).reshape(3, 3)
            pos, rot = rb.T @ (pos - np.array(b[4])), rb.T @ rot
        t = chain.forward(q[None])[0]
        worst = max(worst, np.abs(t[:3, 3] - pos).max(), np.abs(t[:3, :3] - rot).max())
    assert worst < 1e-6, worst


def test_the_jacobian_matches_finite_differences():
    chain = load_chain(urdf_path("panda"), *ARMS["panda"][1:])
    q = np.random.default_rng(0).uniform(chain.lower, chain.upper, (4, 7))
    tip, jac = chain.jacobian(q)
    h = 1e-6
    for k in range(7):
        dq = np.zeros(7)
        dq[k] = h
        moved = chain.forward(q + dq)
        lin = (moved[:, :3, 3] - tip[:, :3, 3]) / h
        d_rot = moved[:, :3, :3] @ np.transpose(tip[:, :3, :3], (0, 2, 1))
        ang = np.stack([d_rot[:, 2, 1], d_rot[:, 0, 2], d_rot[:, 1, 0]], axis=1) / h
        assert np.allclose(jac[:, :3, k], lin, atol=1e-5)
        assert np.allclose(jac[:, 3:, k], ang, atol=1e-5)


def test_limits_and_speeds_come_from_the_urdf():
    chain = load_chain(urdf_path("panda"), *ARMS["panda"][1:])
    assert chain.names == [f"panda_joint{i}" for i in range(1, 8)]
    assert chain.lower[3] == pytest.approx(-3.0718) and chain.upper[5] == pytest.approx(3.7525)
    assert chain.velocity[0] == pytest.approx(2.175) and chain.velocity[6] == pytest.approx(2.61)


def test_a_urdf_without_the_named_links_is_refused(tmp_path):
    with pytest.raises(InvalidArgumentError) as e:
        load_chain(urdf_path("panda"), "panda_link0", "no_such_link")
    assert e.value.field == "tip_link" and "no_such_link" in str(e.value)
    with pytest.raises(InvalidArgumentError) as e:
        load_chain(urdf_path("panda"), "tool0", "panda_hand_tcp")
    assert e.value.field == "base_link"
    with pytest.raises(InvalidArgumentError) as e:
        load_chain(urdf_path("panda"), "panda_hand_tcp", "panda_link0")  # upside down
    assert e.value.field == "tip_link" and "does not descend" in str(e.value)
    broken = tmp_path / "broken.urdf"
    broken.write_text("<robot><link name='a'/>")
    with pytest.raises(InvalidArgumentError) as e:
        load_chain(broken, "a", "a", field="description.urdf")
    assert e.value.field == "description.urdf"
