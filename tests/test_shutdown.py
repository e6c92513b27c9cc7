"""SIGTERM drains: health turns NOT_SERVING first, the call in flight still gets its answer."""

from __future__ import annotations

import os
import signal
import threading
import time

import grpc
import numpy as np
from grpc_health.v1 import health_pb2, health_pb2_grpc

from graspd.client import DetectionClient
from graspd.processes import service_process
from tests.scenes import box_mesh, stereo_cloud


def test_sigterm_drains_in_flight_calls(tmp_path):
    cloud = stereo_cloud(box_mesh((0.05, 0.07, 0.10)), np.array([0.0, 0.0, 0.05]))
    camera = np.argmax(cloud.seen_by, axis=1)
    with service_process(
        "detection",
        "--representations",
        "15",
        "--shutdown-grace-s",
        "60",
        log_path=tmp_path / "d.log",
    ) as svc:
        result = {}

        def call() -> None:
            try:
                with DetectionClient(svc.grpc_address, timeout_s=120) as c:
                    result["grasps"] = c.detect(
                        cloud.points, cloud.viewpoints, camera, num_samples=800, seed=1
                    )
                    result["done"] = time.monotonic()
            except Exception as exc:  # reported by the assertions below
                result["error"] = exc

        t = threading.Thread(target=call)
        t.start()
        time.sleep(1.0)  # the detection is running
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
