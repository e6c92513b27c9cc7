"""The shared fixtures clean up after a failing test: a test that starts a service process,
takes the robot's lease and then fails leaves neither behind."""

from __future__ import annotations

import os
import subprocess
import sys
import time
from pathlib import Path

import pytest

from graspd.client import RobotClient
from tests.paths import ROOT

pytestmark = pytest.mark.processes  # starts child processes

FAILING_TEST = """
import os
from pathlib import Path


def test_fails_while_holding_a_process_and_the_lease(service, robot_driver):
    planner = service("planner")
    Path(os.environ["PID_FILE"]).write_text(str(planner.pid))
    robot = robot_driver(os.environ["ROBOT_ADDRESS"])
    robot.reset(seed=0, object_names=["061_foam_brick"])
    assert robot.session_id
    assert False, "this test fails on purpose"
"""


def _alive(pid: int) -> bool:
    try:
        state = Path(f"/proc/{pid}/stat").read_text().split(")")[-1].split()[0]
    except OSError:
        return False
    return state != "Z"


def test_a_failing_test_leaves_no_process_and_no_lease(robot_server, tmp_path):
    srv, _ = robot_server
    test_file = tmp_path / "test_inner.py"
    test_file.write_text(FAILING_TEST)
    pid_file = tmp_path / "pid"
    env = {**os.environ, "PID_FILE": str(pid_file), "ROBOT_ADDRESS": srv.grpc_address}
    out = subprocess.run(
        [
            sys.executable,
            "-m",
            "pytest",
            "-q",
            "-p",
            "tests.conftest",
            "-p",
            "no:randomly",
            "-p",
            "no:cacheprovider",
            str(test_file),
        ],
        cwd=ROOT,
        env=env,
        capture_output=True,
        text=True,
        timeout=300,
    )
    assert out.returncode == 1 and "this test fails on purpose" in out.stdout, out.stdout
    pid = int(pid_file.read_text())
    deadline = time.monotonic() + 10
    while _alive(pid) and time.monotonic() < deadline:
        time.sleep(0.1)
    assert not _alive(pid), f"the planner process {pid} outlived its failed test"
    with RobotClient(srv.http_url) as reader:
        assert reader.state().session_id == ""  # the lease was given back
