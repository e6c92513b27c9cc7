"""Fixtures shared by the tests: services in-process and as processes, and robot drivers.

Each fixture ends what it started in its teardown, which pytest runs also when the test
failed: processes are terminated, servers stopped, robot sessions ended (EndSession), so a
failing test cannot leave a lease or a process behind for the next one
(tests/test_fixtures.py shows it).
"""

from __future__ import annotations

from contextlib import ExitStack

import pytest

from graspd.client import RobotClient
from graspd.processes import service_process
from services.common.server import ServiceServer
from services.robot.api import RobotCore, RobotSettings, robot_service


@pytest.fixture
def service(tmp_path):
    """``service(name, *flags, **kwargs)`` starts ``python -m services.<name>`` on loopback
    (graspd.processes.service_process) and returns its ServiceProcess; every process started
    is terminated at teardown."""
    with ExitStack() as stack:

        def start(name: str, *flags: str, **kwargs):
            kwargs.setdefault("log_path", tmp_path / f"{name}.log")
            return stack.enter_context(service_process(name, *flags, **kwargs))

        yield start


@pytest.fixture
def robot_driver():
    """``robot_driver(address, **kwargs)`` opens a RobotClient; every one is closed at
    teardown, which ends the session it drives."""
    with ExitStack() as stack:

        def open_client(address: str, **kwargs) -> RobotClient:
            return stack.enter_context(RobotClient(address, **kwargs))

        yield open_client


@pytest.fixture(scope="module")
def detection_server():
    """The detection service in this process on free loopback ports, for clouds and depth
    images of up to 400,000 points."""
    from services.detection.settings import DetectionSettings, build_server

    srv = build_server(DetectionSettings(grpc_port=0, http_port=0, max_points=400_000))
    try:
        srv.start(wait_ready=True)
        yield srv
    finally:
        srv.stop(1.0)


@pytest.fixture(scope="module")
def planner_server():
    """The planner service in this process on free loopback ports."""
    from services.planner.api import PlannerSettings, build_server

    srv = build_server(PlannerSettings(grpc_port=0, http_port=0))
    try:
        srv.start(wait_ready=True)
        yield srv
    finally:
        srv.stop(1.0)


@pytest.fixture(scope="module")
def robot_server():
    """The robot service in this process on free loopback ports: (server, core)."""
    core = RobotCore(lease_s=60.0)
    srv = ServiceServer(robot_service(core), RobotSettings(grpc_port=0, http_port=0))
    srv.on_stop = core.close
    try:
        srv.start(wait_ready=True)
        yield srv, core
    finally:
        srv.stop(1.0)


def end_any_session(address: str) -> None:
    """End whatever session holds the robot at ``address`` (a test's own cleanup)."""
    with RobotClient(address) as client:
        sid = client.state().session_id
        if sid:
            client.end_session(sid)


def pytest_terminal_summary(terminalreporter, config) -> None:
    """Name the random order's seed at the end, where `pytest -q` still shows it."""
    seed = getattr(config.option, "randomly_seed", None)
    if isinstance(seed, int):
        terminalreporter.write_line(
            f"test order: pytest-randomly seed {seed} (replay it with --randomly-seed={seed})"
        )


def pytest_collection_modifyitems(config, items) -> None:
    """A test that starts services through the ``service`` fixture starts processes."""
    for item in items:
        if "service" in getattr(item, "fixturenames", ()):
            item.add_marker(pytest.mark.processes)
