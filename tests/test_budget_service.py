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
