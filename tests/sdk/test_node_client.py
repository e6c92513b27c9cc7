"""The Node.js client (clients/node) against a live detection service over gRPC and HTTP."""

from __future__ import annotations

import json
import shutil
import subprocess

import pytest

from services.detection.settings import DetectionSettings, build_server
from tests.paths import ROOT

pytestmark = pytest.mark.processes  # starts child processes

NODE_DIR = ROOT / "clients" / "node"


@pytest.fixture(scope="module")
def server():
    srv = build_server(DetectionSettings(grpc_port=0, http_port=0, representations="15"))
    srv.start(wait_ready=True)
    yield srv
    srv.stop(1.0)


def test_node_client_over_grpc_and_http(server):
    node = shutil.which("node")
    assert node, "node is required (CI installs it; see .ci/run)"
    if not (NODE_DIR / "node_modules" / "@grpc" / "grpc-js").is_dir():
        subprocess.run(
            ["npm", "ci", "--no-audit", "--no-fund"], cwd=NODE_DIR, check=True, timeout=300
        )
    out = subprocess.run(
        [node, "test/detect_test.js", server.grpc_address, server.http_url],
        cwd=NODE_DIR,
        capture_output=True,
        text=True,
        timeout=120,
    )
    assert out.returncode == 0, out.stderr[-3000:]
    doc = json.loads(out.stdout.strip().splitlines()[-1])
    assert doc["ok"] and doc["grasps"] > 0
