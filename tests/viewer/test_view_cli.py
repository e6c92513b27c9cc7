"""``graspd view``'s refusals: a clear error naming what is wrong and exit code 2, never a
traceback; and the page's own refusal of a request without the viewer's token."""

from __future__ import annotations

import socket
import subprocess
import sys

import numpy as np

from tests.paths import SCANS


def _view(*args: str, timeout: float = 120) -> subprocess.CompletedProcess:
    return subprocess.run(
        [sys.executable, "-m", "graspd.cli", "view", *args],
        capture_output=True,
        text=True,
        timeout=timeout,
    )


def _refused(done: subprocess.CompletedProcess, *words: str) -> None:
    assert done.returncode == 2, (done.returncode, done.stderr)
    assert "Traceback" not in done.stderr, done.stderr
    assert done.stderr.startswith("graspd: error: ") or "\ngraspd: error: " in done.stderr
    for w in words:
        assert w in done.stderr, done.stderr


def test_a_missing_file_is_refused(tmp_path):
    _refused(_view(str(tmp_path / "nothing.pcd"), "--port", "0"), "no such file", "nothing.pcd")


def test_a_cloud_with_no_points_is_refused(tmp_path):
    empty = tmp_path / "empty.npy"
    np.save(empty, np.full((20, 3), np.nan))
    _refused(_view(str(empty), "--port", "0"), "target", "holds no points")
    xyz = tmp_path / "empty.xyz"
    xyz.write_text("")
    done = _view(str(xyz), "--html", str(tmp_path / "out.html"))
    _refused(done)
    assert not (tmp_path / "out.html").exists()


def test_a_busy_port_is_refused_before_any_detection():
    with socket.socket() as taken:
        taken.bind(("127.0.0.1", 0))
        taken.listen()
        port = taken.getsockname()[1]
        # no detection server is given or needed: the port is checked first
        done = _view(str(SCANS / "krylon.pcd"), "--port", str(port), "--server", "127.0.0.1:9")
    _refused(done, "--port", f"127.0.0.1:{port} is in use")


def test_listening_beyond_loopback_needs_a_token():
    done = _view(str(SCANS / "krylon.pcd"), "--host", "0.0.0.0", "--port", "0")
    _refused(done, "--host", "--token")


def test_a_folder_that_is_not_a_run_is_refused(tmp_path):
    _refused(_view(str(tmp_path), "--port", "0"), "run_dir")


def test_an_unreachable_detection_server_is_a_clear_error(tmp_path):
    done = _view(
        str(SCANS / "krylon.pcd"),
        "--server",
        "127.0.0.1:9",
        "--timeout",
        "5",
        "--html",
        str(tmp_path / "out.html"),
    )
    _refused(done, "UNAVAILABLE")
    assert not (tmp_path / "out.html").exists()


def test_a_scan_planned_for_a_panda_exports_each_grasps_verdict(
    detection_server, planner_server, tmp_path
):
    import json
    import re

    pose = tmp_path / "T_base_scan.txt"
    pose.write_text("1 0 0 0.5\n0 1 0 0\n0 0 1 0.1\n0 0 0 1\n")  # in front of the Panda
    out = tmp_path / "panda.html"
    base = [str(SCANS / "krylon.pcd"), "--server", detection_server.grpc_address]
    base += ["--planner", planner_server.grpc_address, "--robot", "panda", "--html", str(out)]
    _refused(_view(*base), "--joints")  # another arm's joints must be given
    home = ["0", "-0.785398", "0", "-2.35619", "0", "1.5707", "0.785398"]
    done = _view(*base, "--base-from-scan", str(pose), "--joints", *home)
    assert done.returncode == 0, done.stderr
    assert "grasps planned" in done.stderr
    data = re.search(r'id="graspd-scenes">(.*?)</script>', out.read_text()).group(1)
    scene = json.loads(data)["scenes"][0]["scene"]
    reasons = scene["grasps"]["reason"]
    assert len(reasons) == len(scene["grasps"]["score"]) and "planned" in reasons
