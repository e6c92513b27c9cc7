"""Access control and start-up integrity: bearer tokens, the robot beyond loopback, rate limits,
tampered weights."""

from __future__ import annotations

import shutil

import pytest

from graspd.client import PlannerClient, RobotClient
from graspd.rpc import GraspdError
from graspd.v1 import planning_pb2
from services.common.server import ServiceServer
from services.detection.classifier import (
    DEFAULT_WEIGHTS,
    WeightsIntegrityError,
    model_card_sha256,
    verify_weights,
)
from services.detection.settings import DetectionSettings
from services.detection.settings import build_server as build_detection
from services.planner.api import PlannerSettings
from services.planner.api import build_server as build_planner
from services.robot.api import RobotCore, RobotSettings, robot_service


def test_robot_calls_without_the_token_are_refused():
    core = RobotCore()
    srv = ServiceServer(robot_service(core), RobotSettings(grpc_port=0, http_port=0, token="s3"))
    srv.on_stop = core.close
    srv.start(wait_ready=True)
    try:
        for address in (srv.grpc_address, srv.http_url):
            with RobotClient(address) as anonymous:
                with pytest.raises(GraspdError) as info:
                    anonymous.reset(seed=0, object_names=["061_foam_brick"])
                assert info.value.code == "UNAUTHENTICATED"
                if address.startswith("http"):
                    assert info.value.http_status == 401
            with RobotClient(address, token="wrong") as wrong, pytest.raises(GraspdError) as info:
                wrong.state()
            assert info.value.code == "UNAUTHENTICATED"
            with RobotClient(address, token="s3") as robot:
                robot.reset(seed=0, object_names=["061_foam_brick"])
                assert len(robot.state().objects) == 1
    finally:
        srv.stop(1.0)


def test_robot_refuses_to_listen_beyond_loopback_without_a_token():
    core = RobotCore()
    srv = ServiceServer(
        robot_service(core), RobotSettings(host="0.0.0.0", grpc_port=0, http_port=0)
    )
    with pytest.raises(PermissionError, match="token"):
        srv.start()  # refused before anything is bound


def test_rate_limit_answers_resource_exhausted():
    srv = build_planner(PlannerSettings(grpc_port=0, http_port=0, rate_limit_rps=0.5))
    srv.start(wait_ready=True)
    try:
        with PlannerClient(srv.http_url) as client:
            codes = []
            for _ in range(3):  # burst: 1 request (2 s at 0.5/s)
                try:
                    client.plan(planning_pb2.PlanGraspsRequest())
                    codes.append("OK")
                except GraspdError as exc:
                    codes.append((exc.code, exc.http_status))
        # The first call gets through (and is judged on its content: this one has no joint
        # state); the ones past the burst are refused before they are read.
        assert codes[0] == ("INVALID_ARGUMENT", 400)
        assert ("RESOURCE_EXHAUSTED", 429) in codes[1:]
    finally:
        srv.stop(1.0)


def test_tampered_weights_are_refused_at_start_up(tmp_path):
    shipped = DEFAULT_WEIGHTS["15"]
    assert verify_weights(shipped) == model_card_sha256()[shipped.name]
    tampered = tmp_path / "lenet_15.pt"
    shutil.copy(shipped, tampered)
    data = bytearray(tampered.read_bytes())
    data[len(data) // 2] ^= 0xFF
    tampered.write_bytes(bytes(data))
    with pytest.raises(WeightsIntegrityError, match="refusing"):
        verify_weights(tampered, model_card_sha256()[shipped.name])
    srv = build_detection(
        DetectionSettings(
            grpc_port=0,
            http_port=0,
            representations="15",
            weights_15=str(tampered),
            weights_15_sha256=model_card_sha256()[shipped.name],
        )
    )
    srv.start()
    try:
        with pytest.raises(RuntimeError, match=r"start-up failed: weights file .* has sha256"):
            srv.wait_ready(60)
    finally:
        srv.stop(1.0)
