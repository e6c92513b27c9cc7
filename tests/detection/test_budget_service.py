"""The detection service under its worst legal request: bounded memory, bounded time, and it
keeps serving."""

from __future__ import annotations

import time

import httpx
import numpy as np
import pytest

from graspd.client import DetectionClient, GraspdError, build_detect_request
from graspd.processes import peak_rss_bytes, rss_bytes
from services.detection.settings import DetectionSettings, build_server
from tests.paths import SCANS

BUDGET_MB = 768


def _dense_cube(n: int = 300_000) -> np.ndarray:
    rng = np.random.default_rng(0)
    pts = rng.uniform(-0.2, 0.2, (n, 3)).astype(np.float32)
    pts[:, 2] += 0.8
    return pts


def test_the_worst_legal_request_stays_in_budget_and_time_and_the_service_keeps_serving(
    service,
):
    det = service(
        "detection",
        "--max-request-memory-mb",
        str(BUDGET_MB),
        "--max-request-s",
        "8",
        "--representations",
        "15",
    )
    idle = rss_bytes(det.pid)
    with DetectionClient(det.grpc_address, timeout_s=None) as client:
        # 300,000 points in a 40 cm cube, the most samples and orientations, no deadline of
        # its own: the service's maximum applies.
        t0 = time.monotonic()
        with pytest.raises(GraspdError) as info:
            client.detect(
                _dense_cube(), viewpoints=[[0, 0, 0]], num_samples=20_000, num_orientations=64
            )
        assert info.value.code in ("DEADLINE_EXCEEDED", "RESOURCE_EXHAUSTED")
        assert time.monotonic() - t0 < 30
        above = peak_rss_bytes(det.pid) - idle
        assert above < BUDGET_MB * 2**20, f"{above / 2**20:.0f} MiB above the idle process"
        # Still serving: health, and a light request answered.
        assert httpx.get(det.http_url + "/readyz", timeout=5).status_code == 200
        light = _dense_cube(3000)
        assert len(client.detect(light, viewpoints=[[0, 0, 0]], num_samples=20).scores) >= 0


@pytest.fixture(scope="module")
def small_budget_server():
    srv = build_server(
        DetectionSettings(grpc_port=0, http_port=0, representations="15", max_request_memory_mb=60)
    )
    try:
        srv.start(wait_ready=True)
        yield srv
    finally:
        srv.stop(1.0)


@pytest.mark.parametrize("transport", ["grpc", "http"])
def test_a_batch_item_too_big_for_the_budget_is_named(small_budget_server, transport):
    srv = small_budget_server
    address = srv.grpc_address if transport == "grpc" else srv.http_url
    pts = _dense_cube(3000)
    ok = build_detect_request(pts, [[0, 0, 0]], num_samples=20)
    big = build_detect_request(pts, [[0, 0, 0]], num_samples=20_000, num_orientations=64)
    with DetectionClient(address) as client:
        with pytest.raises(GraspdError) as info:
            client.batch_detect([ok, big])
        assert info.value.code == "RESOURCE_EXHAUSTED"
        assert info.value.field == "requests[1].params.num_samples"
        assert len(client.batch_detect([ok])) == 1  # and it goes on serving


def test_a_light_request_is_answered_while_a_heavy_one_holds_the_slot():
    import threading

    from services.detection.cloud_files import read_points

    srv = build_server(
        DetectionSettings(
            grpc_port=0, http_port=0, representations="15", max_concurrent=1, max_request_s=10
        )
    )
    try:
        srv.start(wait_ready=True)
        heavy_done = threading.Event()
        outcome = {}

        def heavy() -> None:
            with DetectionClient(srv.grpc_address, timeout_s=None) as c:
                try:
                    c.detect(_dense_cube(), viewpoints=[[0, 0, 0]], num_samples=20_000)
                    outcome["heavy"] = "OK"
                except GraspdError as exc:
                    outcome["heavy"] = exc.code
            heavy_done.set()

        threading.Thread(target=heavy, daemon=True).start()
        time.sleep(2.0)  # the heavy request holds the only regular slot
        assert not heavy_done.is_set()
        krylon = read_points(SCANS / "krylon.pcd")
        t0 = time.monotonic()
        with DetectionClient(srv.http_url, timeout_s=10.0) as c:
            light = c.detect(krylon, num_samples=30)
        assert time.monotonic() - t0 < 10.0 and len(light.scores) > 0
        assert not heavy_done.is_set()  # answered beside it, not after it
        assert heavy_done.wait(30) and outcome["heavy"] == "DEADLINE_EXCEEDED"
    finally:
        srv.stop(1.0)


def test_the_planner_refuses_what_its_budget_cannot_hold_and_bounds_what_it_runs(service):
    from graspd.client import PlannerClient
    from graspd.schema import wire
    from graspd.schema.transforms import quaternions_from_rotations
    from graspd.v1 import joints_pb2, planning_pb2
    from services.planner.api import BYTES_PER_GRASP, BYTES_PER_POINT
    from services.planner.robot_model import joint_names, right_arm
    from services.planner.scenes import box_grasps, tray_scene

    planner = service("planner", "--max-request-memory-mb", "512", "--max-request-s", "6")
    idle = rss_bytes(planner.pid)
    scene = tray_scene(num_points=200_000, num_boxes=8, seed=1)
    arm = right_arm()

    def request(n: int) -> planning_pb2.PlanGraspsRequest:
        g = box_grasps(scene, n, seed=2)
        return planning_pb2.PlanGraspsRequest(
            grasps=wire.grasp_messages(
                g.positions, quaternions_from_rotations(g.rotations), g.widths, g.scores
            ),
            cloud=wire.encode_point_cloud(scene.points),
            joint_state=joints_pb2.JointState(
                names=list(joint_names()), positions_rad=(0.5 * (arm.lower + arm.upper)).tolist()
            ),
        )

    with PlannerClient(planner.grpc_address, timeout_s=None) as client:
        with pytest.raises(GraspdError) as info:
            client.plan(request(20_000))  # the most grasps the schema allows
        assert info.value.code == "RESOURCE_EXHAUSTED" and info.value.field == "grasps"
        most = int((512 * 2**20 - len(scene.points) * BYTES_PER_POINT) // BYTES_PER_GRASP)
        try:  # the most this budget allows: answered, or stopped at the service's maximum
            client.plan(request(most))
        except GraspdError as exc:
            assert exc.code == "DEADLINE_EXCEEDED"
        above = peak_rss_bytes(planner.pid) - idle
        assert above < 512 * 2**20, f"{above / 2**20:.0f} MiB above the idle planner"
        assert len(client.plan(request(20)).plans) > 0  # and it goes on serving


def test_the_robot_under_its_heaviest_calls_stays_in_budget(service, robot_driver):
    from services.common.objects import TEST_OBJECTS
    from services.robot.sim import MAX_SCENE_OBJECTS

    robot_svc = service("robot", "--max-request-memory-mb", "1024")
    idle = rss_bytes(robot_svc.pid)
    robot = robot_driver(robot_svc.grpc_address, timeout_s=120)
    reset = robot.reset(seed=3, object_names=list(TEST_OBJECTS)[:MAX_SCENE_OBJECTS])
    assert 0 < len(reset.objects) <= MAX_SCENE_OBJECTS
    robot.capture("active")
    assert robot.render(width_px=1920, height_px=1080)[:4] == b"\x89PNG"
    with pytest.raises(GraspdError) as info:
        robot.render(width_px=4096, height_px=4096)
    assert info.value.code == "INVALID_ARGUMENT"
    above = peak_rss_bytes(robot_svc.pid) - idle
    assert above < 1024 * 2**20, f"{above / 2**20:.0f} MiB above the idle robot"
    assert httpx.get(robot_svc.http_url + "/readyz", timeout=5).status_code == 200


def test_calls_beyond_the_in_flight_limit_are_shed_before_parsing():
    import threading

    from services.planner.api import PlannerSettings
    from services.planner.api import build_server as build_planner

    # A limit below any body: the first call is admitted (none in flight), the next is not.
    srv = build_planner(PlannerSettings(grpc_port=0, http_port=0, max_in_flight_mb=1e-9))
    try:
        srv.start(wait_ready=True)
        from graspd.client import PlannerClient
        from graspd.v1 import joints_pb2, planning_pb2

        req = planning_pb2.PlanGraspsRequest(
            joint_state=joints_pb2.JointState(positions_rad=[0.0] * 7)
        )

        core_lock = srv.service.methods[0].handler.__self__.lock  # the planner's one lock
        core_lock.acquire()  # the call in flight waits for the planner ...
        first = {}

        def in_flight() -> None:
            with PlannerClient(srv.grpc_address) as c:
                try:
                    c.plan(req, timeout_s=5)
                except GraspdError as exc:
                    first["code"] = exc.code

        t = threading.Thread(target=in_flight)
        t.start()
        deadline = time.monotonic() + 5
        while srv.calls_in_flight < 1 and time.monotonic() < deadline:
            time.sleep(0.01)
        with PlannerClient(srv.http_url) as c, pytest.raises(GraspdError) as info:
            c.plan(req)  # ... so this one is shed
        assert info.value.code == "UNAVAILABLE" and "in flight" in str(info.value)
        assert "--max-in-flight-mb" in str(info.value)
        core_lock.release()
        t.join(10)
    finally:
        srv.stop(1.0)
