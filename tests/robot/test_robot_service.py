"""The robot service on loopback: every RPC over gRPC and HTTP, the one-driver rule, bad plans."""

from __future__ import annotations

import time

import numpy as np
import pytest

from graspd.client import RobotClient
from graspd.rpc import GraspdError
from graspd.schema.wire import decode_point_cloud
from graspd.v1 import joints_pb2, planning_pb2, robot_pb2
from services.robot.scripted import topdown_grasp_on
from tests.conftest import end_any_session

BRICK = "061_foam_brick"


@pytest.fixture
def served(robot_server):
    """The module's robot service, left free for the next test even when this one fails."""
    yield robot_server
    end_any_session(robot_server[0].grpc_address)


def _plan_msg(names, plan) -> planning_pb2.GraspPlan:
    def js(q):
        return joints_pb2.JointState(names=list(names), positions_rad=[float(v) for v in q])

    return planning_pb2.GraspPlan(
        pre_grasp=js(plan.pre_grasp_joints),
        grasp_joints=js(plan.grasp_joints),
        lift=js(plan.lift_joints),
    )


@pytest.mark.parametrize("transport", ["grpc", "http"])
def test_every_rpc_and_a_scripted_grasp(served, transport):
    srv, core = served
    address = srv.grpc_address if transport == "grpc" else srv.http_url
    with RobotClient(address, timeout_s=120) as robot:
        reset = robot.reset(seed=0, object_names=[BRICK])
        assert reset.session_id and [o.name for o in reset.objects] == [BRICK]
        assert reset.objects[0].category == "box"
        cap = robot.capture("passive")
        cols = decode_point_cloud(cap.cloud.cloud)
        assert len(cols["points"]) > 1000
        assert set(np.unique(cols["camera_index"])) <= set(range(len(cap.cloud.viewpoints)))
        assert len(cap.cloud.viewpoints) == 2
        state = robot.state()
        assert len(state.joint_state.positions_rad) == 7 and state.session_id == robot.session_id
        png = robot.render(width_px=160, height_px=120)
        assert png[:8] == b"\x89PNG\r\n\x1a\n"
        plan = topdown_grasp_on(core.sim, reset.objects[0].id)
        out = robot.execute(_plan_msg(state.joint_state.names, plan))
        assert out.success, out
        assert out.object_name == BRICK and list(out.removed_object_ids) == [reset.objects[0].id]
        assert robot.state().objects == []


@pytest.mark.parametrize("transport", ["grpc", "http"])
def test_reset_replays_its_righting_and_keeps_the_poured_poses_when_asked(served, transport):
    # Which objects a pour lays flat depends on the CPU's float rounding (tests of righting
    # itself place the objects: test_robot_righting.py); this checks what holds anywhere.
    srv, _ = served
    address = srv.grpc_address if transport == "grpc" else srv.http_url
    with RobotClient(address, timeout_s=120) as robot:
        righted = robot.reset(seed=1007)
        ids = {o.id for o in righted.objects}
        assert set(righted.righted_object_ids) <= ids and len(righted.objects) == 10
        again = robot.reset(seed=1007)
        assert list(again.righted_object_ids) == list(righted.righted_object_ids)
        assert [(o.id, o.pose.position.x, o.pose.position.y) for o in again.objects] == [
            (o.id, o.pose.position.x, o.pose.position.y) for o in righted.objects
        ]
        kept = robot.reset(seed=1007, keep_poured_poses=True)
        assert list(kept.righted_object_ids) == [] and len(kept.objects) == 10


def test_a_second_driver_is_refused(served):
    srv, _ = served
    with RobotClient(srv.grpc_address) as first, RobotClient(srv.http_url) as second:
        first.reset(seed=1, object_names=[BRICK])
        with pytest.raises(GraspdError) as info:
            second.reset(seed=2)
        assert info.value.code == "FAILED_PRECONDITION" and info.value.http_status == 409
        with pytest.raises(GraspdError) as info:
            second.capture("passive")
        assert info.value.code == "FAILED_PRECONDITION"
        second.state()  # reading is allowed
        first.capture("passive")  # the driver still drives
        assert first.end_session()  # the driver is done ...
        assert not first.end_session()  # (once is enough)
        second.reset(seed=2, object_names=[BRICK])  # ... and another may drive at once
        with pytest.raises(GraspdError) as info:
            first.capture("passive")
        assert info.value.code == "FAILED_PRECONDITION"


def test_an_idle_session_can_be_taken_over_after_its_lease(served, monkeypatch):
    srv, core = served
    # A long lease while the first session is held (a reset on a loaded machine may take
    # longer than a short one), a short one once it is idle.
    monkeypatch.setattr(core, "lease_s", 60.0)
    with RobotClient(srv.grpc_address) as first, RobotClient(srv.http_url) as second:
        first.reset(seed=1, object_names=[BRICK])
        with pytest.raises(GraspdError):
            second.reset(seed=2, object_names=[BRICK])
        monkeypatch.setattr(core, "lease_s", 0.5)
        time.sleep(0.6)  # the lease runs out ...
        second.reset(seed=2, object_names=[BRICK])  # ... and another may take over
        with pytest.raises(GraspdError) as info:
            first.capture("passive")
        assert info.value.code == "FAILED_PRECONDITION"
        assert not first.end_session()  # its session is gone; ending it changes nothing
        monkeypatch.setattr(core, "lease_s", 60.0)
        assert second.state().session_id == second.session_id


def test_end_session_needs_an_id_and_only_ends_its_own(served):
    srv, _ = served
    with RobotClient(srv.grpc_address) as robot:
        robot.reset(seed=0, object_names=[BRICK])
        for bad in ("", "not-the-session"):
            req = robot_pb2.EndSessionRequest(session_id=bad)
            if not bad:
                with pytest.raises(GraspdError) as info:
                    robot._call("EndSession", req, robot_pb2.EndSessionResponse)
                assert info.value.code == "INVALID_ARGUMENT" and info.value.field == "session_id"
            else:
                assert not robot._call("EndSession", req, robot_pb2.EndSessionResponse).ended
        assert robot.state().session_id == robot.session_id  # still the driver
    with RobotClient(srv.http_url) as reader:
        assert reader.state().session_id == ""  # closing the client ended the session


@pytest.mark.parametrize(
    "change, field",
    [
        (lambda q: q[:6], "plan.grasp_joints.positions_rad"),
        (lambda q: np.r_[q[:3], np.nan, q[4:]], "plan.grasp_joints.positions_rad[3]"),
        (lambda q: np.r_[q[:1], 5.0, q[2:]], "plan.grasp_joints.positions_rad[1]"),
    ],
)
def test_bad_plans_are_invalid_argument_and_change_nothing(served, change, field):
    srv, core = served
    with RobotClient(srv.grpc_address) as robot:
        robot.reset(seed=0, object_names=[BRICK])
        before = robot.state()
        plan = topdown_grasp_on(core.sim, before.objects[0].id)
        msg = _plan_msg(before.joint_state.names, plan)
        del msg.grasp_joints.positions_rad[:]
        msg.grasp_joints.positions_rad.extend(change(np.asarray(plan.grasp_joints)).tolist())
        if len(msg.grasp_joints.positions_rad) != 7:
            del msg.grasp_joints.names[:]
        with pytest.raises(GraspdError) as info:
            robot.execute(msg)
        assert info.value.code == "INVALID_ARGUMENT"
        assert info.value.field == field
        after = robot.state()
        assert [o.pose.position.x for o in after.objects] == [
            o.pose.position.x for o in before.objects
        ]
        assert list(after.joint_state.positions_rad) == list(before.joint_state.positions_rad)


def test_unknown_object_name_and_mode(served):
    srv, _ = served
    with RobotClient(srv.grpc_address) as robot:
        with pytest.raises(GraspdError) as info:
            robot.reset(seed=0, object_names=["no_such_object"])
        assert info.value.code == "INVALID_ARGUMENT" and "object_names" in info.value.field
        robot.reset(seed=0, object_names=[BRICK])
        req = robot_pb2.CaptureRequest(session_id=robot.session_id, mode=7)
        with pytest.raises(GraspdError) as info:
            robot._call("Capture", req, robot_pb2.CaptureResponse)
        assert info.value.field == "mode"


def test_the_clutter_runner_waits_out_a_call_its_killed_predecessor_left_running(served, tmp_path):
    # A SIGKILLed runner's last Execute goes on running on the robot; the restarted runner's
    # ResetScene found it busy and the run failed (seen in CI). It must wait for it instead.
    import threading

    from graspd.clutter import ClutterConfig, ClutterRunner

    srv, core = served
    cfg = ClutterConfig(
        scenario="passive", rounds=1, seed=0, out=str(tmp_path), robot=srv.grpc_address
    )
    runner = ClutterRunner(cfg)
    try:
        assert core.changing.acquire(blocking=False)  # the predecessor's call, in flight
        threading.Timer(1.5, core.changing.release).start()
        t0 = time.monotonic()
        reset = runner._retry("robot", runner.robot.reset, 5, robot_state_lost_ok=True)
        assert time.monotonic() - t0 >= 1.4 and reset.session_id
        assert not runner._robot_interrupted  # the scene was never lost
        # Other refusals still fail at once.
        with pytest.raises(GraspdError) as info:
            runner._retry("robot", runner.robot.execute, planning_pb2.GraspPlan())
        assert info.value.code == "INVALID_ARGUMENT"
        with pytest.raises(GraspdError) as info:
            runner.robot.capture("no-such-mode")
        assert info.value.code == "INVALID_ARGUMENT" and info.value.field == "mode"
    finally:
        runner.close()
