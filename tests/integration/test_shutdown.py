"""SIGTERM drains: health turns NOT_SERVING first, the call in flight still gets its answer."""

from __future__ import annotations

import os
import signal
import threading
import time
from contextlib import contextmanager

import grpc
import numpy as np
import pytest
from grpc_health.v1 import health_pb2, health_pb2_grpc

from graspd.client import DetectionClient
from graspd.processes import service_process
from tests.scenes import box_mesh, stereo_cloud

pytestmark = pytest.mark.processes  # starts child processes


@contextmanager
def detection_in_flight(tmp_path, grace_s: str, num_samples: int):
    """A detection service with ``--shutdown-grace-s grace_s`` and one detection of
    ``num_samples`` running on it (started a second ago): yields (service, thread, result)."""
    cloud = stereo_cloud(box_mesh((0.05, 0.07, 0.10)), np.array([0.0, 0.0, 0.05]))
    camera = np.argmax(cloud.seen_by, axis=1)
    with service_process(
        "detection",
        "--representations",
        "15",
        "--shutdown-grace-s",
        grace_s,
        log_path=tmp_path / "d.log",
    ) as svc:
        result = {}

        def call() -> None:
            try:
                with DetectionClient(svc.grpc_address, timeout_s=120) as c:
                    result["grasps"] = c.detect(
                        cloud.points, cloud.viewpoints, camera, num_samples=num_samples, seed=1
                    )
                    result["done"] = time.monotonic()
            except Exception as exc:  # reported by the callers' assertions
                result["error"] = exc

        t = threading.Thread(target=call)
        t.start()
        time.sleep(1.0)  # the detection is running
        yield svc, t, result


def test_sigterm_drains_in_flight_calls(tmp_path):
    with detection_in_flight(tmp_path, "60", 800) as (svc, t, result):
        killed = time.monotonic()
        os.kill(svc.pid, signal.SIGTERM)
        with grpc.insecure_channel(svc.grpc_address) as ch:
            status = None
            for _ in range(50):
                try:
                    status = (
                        health_pb2_grpc.HealthStub(ch)
                        .Check(health_pb2.HealthCheckRequest(service=""), timeout=1)
                        .status
                    )
                    break
                except grpc.RpcError:
                    time.sleep(0.05)
        t.join(120)
        assert status == health_pb2.HealthCheckResponse.NOT_SERVING
        assert "error" not in result, result.get("error")
        assert len(result["grasps"]) > 0
        assert result["done"] > killed, "the call ended before SIGTERM: nothing was drained"


def _exited(pid: int) -> bool:
    """Gone or a zombie (its parent, service_process, reaps it on exit)."""
    try:
        with open(f"/proc/{pid}/status") as f:
            return any(line.startswith("State:") and "Z" in line for line in f)
    except FileNotFoundError:
        return True


def test_a_call_outliving_the_grace_period_does_not_keep_the_process_alive(tmp_path):
    # 20,000 samples run for longer than the 0.5 s grace and the 1 s delay before it.
    with detection_in_flight(tmp_path, "0.5", 20000) as (svc, t, result):
        killed = time.monotonic()
        os.kill(svc.pid, signal.SIGTERM)
        while not _exited(svc.pid) and time.monotonic() - killed < 60:
            time.sleep(0.1)
        gone = time.monotonic() - killed
        t.join(120)
    assert gone < 15, f"the process took {gone:.1f} s to exit after SIGTERM"
    assert "done" not in result or result["done"] > killed + gone
    assert "exiting anyway" in (tmp_path / "d.log").read_text()


def test_free_ports_lie_below_the_ephemeral_range_and_are_not_repeated():
    """An outgoing connection's local port comes from the ephemeral range; a port chosen
    there for a child service can be taken before the child binds it (seen in CI)."""
    import socket

    from graspd.processes import _ephemeral_range, free_port

    low, _ = _ephemeral_range()
    ports = [free_port() for _ in range(20)]
    assert len(set(ports)) == len(ports)
    assert all(p < low for p in ports)
    for port in ports:
        with socket.socket() as s:
            s.bind(("127.0.0.1", port))  # free, as promised
