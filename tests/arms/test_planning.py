"""Planning for Panda and UR5 (services/arms/planning.py), in-process and through the planner
service: plans that reach their grasps, a reason for every grasp not planned, Baxter's
behaviour unchanged when no robot is named, and bad requests refused naming the field."""

from __future__ import annotations

import numpy as np
import pytest

from graspd.client import PlannerClient
from graspd.rpc import GraspdError
from graspd.schema import wire
from graspd.schema.errors import InvalidArgumentError
from graspd.schema.transforms import quaternions_from_rotations
from graspd.v1 import joints_pb2, planning_pb2
from services.arms.description import preset
from services.arms.planning import ArmPlanner, tcp_rotations
from services.planner.inputs import GraspBatch
from services.planner.params import PlannerParams, SceneParams
from services.planner.planning import PruneReason
from services.planner.scenes import box_grasps, tray_scene


def _scene(name: str, points: int = 8000, grasps: int = 120):
    d = preset(name)
    cx, cy, z = d.tray_center
    params = SceneParams(table_top_z=z, tray_centre_xy=(cx, cy), table_x=(cx - 0.4, cx + 0.4))
    s = tray_scene(points, 6, seed=3, scene=params)
    return d, s, box_grasps(s, grasps, seed=4)


@pytest.mark.parametrize("name", ["panda", "ur5"])
def test_plans_reach_their_grasps_and_every_other_grasp_has_a_reason(name):
    d, s, batch = _scene(name)
    params = PlannerParams()
    result = ArmPlanner(d).plan(batch, s.points, np.array(d.home), params)
    assert len(result.plans) >= 0.5 * len(batch)
    planned = {p.grasp_index for p in result.plans}
    assert {i for i, r in enumerate(result.reasons) if r == PruneReason.PLANNED} == planned
    assert sum(result.pruned.values()) == len(batch) - len(planned)
    utilities = [p.utility for p in result.plans]
    assert utilities == sorted(utilities, reverse=True)
    chain = d.chain
    for p in result.plans:
        a = p.rotation[:, 0]
        tcp = d.tcp_poses(np.stack([p.pregrasp, p.grasp, p.lift]))
        want = p.position + params.pad_depth * a
        assert np.allclose(tcp[1, :3, 3], want, atol=1e-4)
        assert np.allclose(tcp[1, :3, :3], tcp_rotations(p.rotation[None])[0], atol=1e-4)
        assert np.allclose(tcp[0, :3, 3], want - params.pregrasp_distance * a, atol=1e-3)
        assert np.allclose(
            tcp[2, :3, 3], want + np.array([0.0, 0.0, params.lift_distance]), atol=1e-3
        )
        for q in (p.pregrasp, p.grasp, p.lift):
            assert np.all((q >= chain.lower - 1e-9) & (q <= chain.upper + 1e-9))


def test_width_reach_and_a_wall_in_the_fingers_each_give_their_reason():
    d = preset("panda")
    down = np.array([[0.0, 0.0, 1.0], [0.0, 1.0, 0.0], [-1.0, 0.0, 0.0]])  # approach -z
    centre = np.array([0.5, 0.0, 0.05])
    positions = np.array(
        [
            centre - 0.03 * down[:, 0],  # clear
            centre - 0.03 * down[:, 0],  # too wide for the Franka Hand's 8 cm
            [2.5, 0.0, 0.1],  # out of reach
            [0.5, 0.25, 0.08],  # its left finger inside a wall of points
        ]
    )
    batch = GraspBatch(
        positions, np.repeat(down[None], 4, axis=0), np.array([0.04, 0.09, 0.04, 0.04])
    )
    wall = np.stack(
        np.meshgrid(np.linspace(0.48, 0.52, 9), [0.25 + 0.035], np.linspace(0.08, 0.12, 9)), -1
    )
    result = ArmPlanner(d).plan(batch, wall.reshape(-1, 3), np.array(d.home), PlannerParams())
    assert list(result.reasons) == [
        PruneReason.PLANNED,
        PruneReason.WIDTH,
        PruneReason.NO_IK,
        PruneReason.GRIPPER_COLLISION,
    ]
    # the request's range, where narrower, wins over the gripper's
    narrow = ArmPlanner(d).plan(
        batch, np.zeros((0, 3)), np.array(d.home), PlannerParams(), max_width=0.03
    )
    assert narrow.reasons[0] == PruneReason.WIDTH


def _request(d, s, batch, robot: str) -> planning_pb2.PlanGraspsRequest:
    quats = quaternions_from_rotations(batch.rotations)
    return planning_pb2.PlanGraspsRequest(
        grasps=wire.grasp_messages(batch.positions, quats, batch.widths, batch.scores),
        cloud=wire.encode_point_cloud(s.points),
        joint_state=joints_pb2.JointState(names=d.chain.names, positions_rad=list(d.home)),
        robot=robot,
    )


@pytest.mark.parametrize("name", ["panda", "ur5"])
def test_the_service_plans_for_the_named_arm_over_both_transports(planner_server, name):
    d, s, batch = _scene(name, grasps=40)
    req = _request(d, s, batch, name)
    answers = []
    for address in (planner_server.grpc_address, planner_server.http_url):
        with PlannerClient(address) as client:
            answers.append(client.plan(req))
    a, b = answers
    assert a.robot == name and b.robot == name
    assert len(a.plans) > 0 and list(a.plans) == list(b.plans)
    assert list(a.plans[0].grasp_joints.names) == d.chain.names
    assert len(a.reasons) == len(batch)


def test_the_service_refuses_an_unknown_robot_or_the_wrong_joints(planner_server):
    d, s, batch = _scene("panda", grasps=10)
    with PlannerClient(planner_server.grpc_address) as client:
        with pytest.raises(GraspdError) as e:
            client.plan(_request(d, s, batch, "kuka"))
        assert e.value.code == "INVALID_ARGUMENT" and e.value.field == "robot"
        req = _request(d, s, batch, "ur5")  # Panda's joint names for a UR5
        with pytest.raises(GraspdError) as e:
            client.plan(req)
        assert e.value.field == "joint_state.names"
        req = _request(d, s, batch, "panda")
        del req.joint_state.names[:]
        del req.joint_state.positions_rad[-1]
        with pytest.raises(GraspdError) as e:
            client.plan(req)
        assert e.value.field == "joint_state.positions_rad"
        # no robot named: Baxter, as before the field existed
        from services.planner.robot_model import joint_names

        baxter = planning_pb2.PlanGraspsRequest(
            grasps=req.grasps,
            cloud=req.cloud,
            joint_state=joints_pb2.JointState(
                names=list(joint_names()), positions_rad=[0.0, -0.55, 0.0, 0.75, 0.0, 1.26, 0.0]
            ),
        )
        assert client.plan(baxter).robot == "baxter"


def test_a_planner_started_with_a_description_plans_for_it_by_name(tmp_path):
    import json

    from services.planner.api import PlannerSettings, build_server
    from tests.arms.conftest import urdf_path

    spec = {
        "name": "my_xarm",
        "urdf": str(urdf_path("xarm7")),
        "base_link": "link_base",
        "tool_link": "link_eef",
        "tcp": [0, 0, 0.17],
        "home": [0, 0, 0, 0.5, 0, 0.5, 0],
    }
    path = tmp_path / "my_xarm.json"
    path.write_text(json.dumps(spec))
    srv = build_server(PlannerSettings(grpc_port=0, http_port=0, robot_descriptions=str(path)))
    try:
        srv.start(wait_ready=True)
        _, s, batch = _scene("panda", grasps=8)
        from services.arms.description import load_description

        mine = load_description(path)
        req = _request(mine, s, batch, "my_xarm")
        with PlannerClient(srv.grpc_address) as client:
            resp = client.plan(req)
        assert resp.robot == "my_xarm" and len(resp.reasons) == len(batch)
        assert all(list(p.grasp_joints.names) == mine.chain.names for p in resp.plans)
    finally:
        srv.stop(1.0)
    with pytest.raises(InvalidArgumentError, match='gives no "name"'):
        bad = tmp_path / "bad.json"
        bad.write_text("{}")
        build_server(PlannerSettings(grpc_port=0, http_port=0, robot_descriptions=str(bad)))
