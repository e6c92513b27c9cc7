"""The planner service on loopback: the same plans over gRPC, HTTP and in-process; errors."""

from __future__ import annotations

import numpy as np
import pytest

from graspd.client import PlannerClient
from graspd.rpc import GraspdError
from graspd.schema import wire
from graspd.schema.transforms import quaternions_from_rotations
from graspd.v1 import joints_pb2, planning_pb2
from services.planner.api import PlannerSettings, build_server
from services.planner.inputs import GraspBatch
from services.planner.planning import plan_grasps
from services.planner.robot_model import joint_names
from services.planner.scenes import box_grasps, tray_scene

Q_NOW = [0.0, -0.55, 0.0, 0.75, 0.0, 1.26, 0.0]


@pytest.fixture(scope="module")
def server():
    srv = build_server(PlannerSettings(grpc_port=0, http_port=0))
    srv.start(wait_ready=True)
    yield srv
    srv.stop(1.0)


@pytest.fixture(scope="module")
def scene():
    s = tray_scene(num_points=5000, num_boxes=4, seed=1)
    return s, box_grasps(s, 40, seed=2)


def _request(scene, batch, **params) -> planning_pb2.PlanGraspsRequest:
    s, _ = scene
    quats = quaternions_from_rotations(batch.rotations)
    return planning_pb2.PlanGraspsRequest(
        grasps=wire.grasp_messages(batch.positions, quats, batch.widths, batch.scores),
        cloud=wire.encode_point_cloud(s.points, dtype="float64"),
        joint_state=joints_pb2.JointState(names=list(joint_names()), positions_rad=Q_NOW),
        params=planning_pb2.PlannerParams(**params),
    )


def test_same_plans_over_both_transports_and_in_process(server, scene):
    s, batch = scene
    req = _request(scene, batch, max_plans=1000)
    answers = []
    for address in (server.grpc_address, server.http_url):
        with PlannerClient(address) as client:
            answers.append(client.plan(req))
    a, b = answers
    assert len(a.plans) > 0 and list(a.plans) == list(b.plans) and a.pruned == b.pruned
    # The wire carries quaternions: plan the same ones in-process.
    same = GraspBatch.from_quaternions(
        batch.positions, quaternions_from_rotations(batch.rotations), batch.widths, batch.scores
    )
    local = plan_grasps(same, s.points, np.array(Q_NOW))
    assert [p.grasp_index for p in local.plans] == [p.grasp_index for p in a.plans]
    np.testing.assert_allclose(
        [p.utility for p in local.plans], [p.utility for p in a.plans], atol=1e-9
    )
    np.testing.assert_allclose(
        [p.pad_depth for p in local.plans], [p.pad_depth_m for p in a.plans], atol=1e-12
    )
    assert a.pruned.collision == local.pruned["collision"]
    assert a.pruned.width == local.pruned["width"]
    utilities = [p.utility for p in a.plans]
    assert utilities == sorted(utilities, reverse=True)
    for p in a.plans:
        assert list(p.grasp_joints.names) == list(joint_names())
        assert len(p.pre_grasp.positions_rad) == len(p.lift.positions_rad) == 7


def test_max_plans_and_empty_grasps(server, scene):
    _, batch = scene
    with PlannerClient(server.grpc_address) as client:
        assert len(client.plan(_request(scene, batch, max_plans=2)).plans) <= 2
        empty = _request(scene, batch)
        del empty.grasps[:]
        resp = client.plan(empty)
        assert list(resp.plans) == []


@pytest.mark.parametrize("transport", ["grpc", "http"])
def test_bad_input_names_the_field(server, scene, transport):
    _, batch = scene
    address = server.grpc_address if transport == "grpc" else server.http_url
    with PlannerClient(address) as client:
        req = _request(scene, batch)
        req.grasps[3].pose.orientation.w = 5.0  # not unit
        with pytest.raises(GraspdError) as info:
            client.plan(req)
        assert info.value.code == "INVALID_ARGUMENT"
        assert info.value.field == "grasps[3].pose.orientation"
        req = _request(scene, batch)
        req.grasps[0].pose.orientation.x = float("nan")
        with pytest.raises(GraspdError) as info:
            client.plan(req)
        assert info.value.field == "grasps[0].pose.orientation"
        req = _request(scene, batch)
        del req.joint_state.positions_rad[-1]
        del req.joint_state.names[:]
        with pytest.raises(GraspdError) as info:
            client.plan(req)
        assert info.value.field == "joint_state.positions_rad"
        req = _request(scene, batch)
        req.joint_state.positions_rad[1] = 3.0  # beyond right_s1's limits
        with pytest.raises(GraspdError) as info:
            client.plan(req)
        assert info.value.field == "joint_state.positions_rad"
        assert info.value.code == "INVALID_ARGUMENT"
        req = _request(scene, batch, min_width_m=0.08, max_width_m=0.05)
        with pytest.raises(GraspdError) as info:
            client.plan(req)
        assert info.value.field == "params.min_width_m"
        assert client.plan(_request(scene, batch, max_plans=1)).plans  # still serving


def test_the_score_weight_over_the_wire(server, scene):
    _, batch = scene
    scores = np.random.default_rng(3).uniform(0.5, 1.0, len(batch.widths))
    scored = GraspBatch(batch.positions, batch.rotations, batch.widths, scores)
    with PlannerClient(server.http_url) as client:
        off = client.plan(_request(scene, scored, max_plans=1000, weight_score=0.0))
        on = client.plan(_request(scene, scored, max_plans=1000, weight_score=20.0))
        assert len(on.plans) == len(off.plans) > 1
        for p in on.plans:
            assert p.terms.score == pytest.approx(scores[p.grasp_index], abs=1e-6)
        by_index = {p.grasp_index: p.utility for p in off.plans}
        for p in on.plans:
            assert p.utility == pytest.approx(by_index[p.grasp_index] + 20.0 * p.terms.score)
        with pytest.raises(GraspdError) as info:
            client.plan(_request(scene, scored, weight_score=-1.0))
        assert info.value.field == "params.weight_score"


def test_the_lever_arm_weight_over_the_wire(server, scene):
    _, batch = scene
    with PlannerClient(server.grpc_address) as client:
        off = client.plan(_request(scene, batch, max_plans=1000, weight_lever_arm=0.0))
        on = client.plan(_request(scene, batch, max_plans=1000, weight_lever_arm=100.0))
        assert len(on.plans) == len(off.plans) > 1
        assert all(p.terms.lever_arm_m >= 0.0 for p in on.plans)
        assert any(p.terms.lever_arm_m > 0.0 for p in on.plans)
        by_index = {p.grasp_index: p.utility for p in off.plans}
        for p in on.plans:
            assert p.utility == pytest.approx(by_index[p.grasp_index] - 100.0 * p.terms.lever_arm_m)
        with pytest.raises(GraspdError) as info:
            client.plan(_request(scene, batch, weight_lever_arm=-1.0))
        assert info.value.field == "params.weight_lever_arm"


def test_a_reason_per_grasp_over_both_transports(server, scene):
    """PlanGraspsResponse.reasons: one per request grasp, the core's PlanResult.reasons, each
    counted in pruned under its PruneCounts field; planned grasps have none."""
    from services.planner.planning import COUNTED_AS, PruneReason

    s, batch = scene
    req = _request(scene, batch, max_plans=1000)
    same = GraspBatch.from_quaternions(
        batch.positions, quaternions_from_rotations(batch.rotations), batch.widths, batch.scores
    )
    local = plan_grasps(same, s.points, np.array(Q_NOW))
    for address in (server.grpc_address, server.http_url):
        with PlannerClient(address) as client:
            resp = client.plan(req)
        reasons = np.array(resp.reasons)
        assert len(reasons) == len(batch)
        assert np.array_equal(reasons, local.reasons)
        assert set(reasons[[p.grasp_index for p in resp.plans]]) == {0}
        for field in ("width", "no_ik", "joint_limits", "collision"):
            counted = [r for r in PruneReason if COUNTED_AS.get(r) == field]
            assert np.isin(reasons, counted).sum() == getattr(resp.pruned, field)
    # The enum's names are the core's.
    for r in PruneReason:
        if r != PruneReason.PLANNED:
            assert planning_pb2.PruneReason.Name(r) == f"PRUNE_REASON_{r.name}"
