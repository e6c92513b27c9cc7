"""The detection service on loopback: both transports, the SDK, errors, deadlines, limits."""

from __future__ import annotations

import concurrent.futures as cf
import json

import grpc
import httpx
import numpy as np
import pytest
from grpc_health.v1 import health_pb2, health_pb2_grpc
from grpc_reflection.v1alpha import reflection_pb2, reflection_pb2_grpc

from graspd.client import DetectionClient, GraspdError, build_detect_request
from graspd.grasps import GraspSet
from graspd.schema import wire
from graspd.v1 import detection_pb2, point_cloud_pb2
from services.detection.detector import Detector, DetectorConfig
from services.detection.settings import DetectionSettings, build_server
from services.detection.wire import decode_request, encode_result
from tests.paths import SCANS
from tests.scenes import box_mesh, floor_scene, stereo_cloud

SAMPLES = 40


@pytest.fixture(scope="module")
def scene():
    cloud = stereo_cloud(box_mesh((0.05, 0.07, 0.10)), np.array([0.0, 0.0, 0.05]))
    camera = np.argmax(cloud.seen_by, axis=1)
    return cloud.points, cloud.viewpoints, camera


@pytest.fixture(scope="module")
def server():
    # Four detections at once, so the parallel test really runs them together.
    srv = build_server(
        DetectionSettings(grpc_port=0, http_port=0, max_points=200_000, max_concurrent=4)
    )
    srv.start(wait_ready=True)
    yield srv
    srv.stop(1.0)


@pytest.fixture(scope="module")
def grpc_client(server):
    with DetectionClient(server.grpc_address) as c:
        yield c


@pytest.fixture(scope="module")
def http_client(server):
    with DetectionClient(server.http_url) as c:
        yield c


def _request(scene, **kw):
    pts, vps, cam = scene
    kw.setdefault("num_samples", SAMPLES)
    kw.setdefault("seed", 3)
    return build_detect_request(pts, vps, cam, **kw)


def _same(a: GraspSet, b: GraspSet) -> None:
    assert len(a) == len(b) > 0
    np.testing.assert_allclose(a.positions, b.positions, atol=1e-9)
    np.testing.assert_allclose(a.quaternions, b.quaternions, atol=1e-9)
    np.testing.assert_allclose(a.scores, b.scores, atol=1e-9)
    np.testing.assert_allclose(a.widths_m, b.widths_m, atol=1e-9)


def _still_serving(client: DetectionClient, scene) -> None:
    resp = client.detect_request(_request(scene, num_samples=5))
    assert resp.stats.candidate_count > 0


def test_health_reflection_and_http_probes(server):
    with grpc.insecure_channel(server.grpc_address) as ch:
        h = health_pb2_grpc.HealthStub(ch).Check(
            health_pb2.HealthCheckRequest(service="graspd.v1.DetectionService"), timeout=5
        )
        assert h.status == health_pb2.HealthCheckResponse.SERVING
        stub = reflection_pb2_grpc.ServerReflectionStub(ch)
        replies = stub.ServerReflectionInfo(
            iter([reflection_pb2.ServerReflectionRequest(list_services="")]), timeout=5
        )
        names = {s.name for r in replies for s in r.list_services_response.service}
        assert "graspd.v1.DetectionService" in names
    with httpx.Client(base_url=server.http_url, trust_env=False) as h:
        assert h.get("/healthz").status_code == 200
        assert h.get("/readyz").json()["status"] == "ready"
        doc = h.get("/openapi.json").json()
        assert "/v1/grasps:detect" in doc["paths"]
        assert "graspd.v1.DetectGraspsRequest" in doc["components"]["schemas"]
        metrics = h.get("/metrics").text
        assert "graspd_requests_total" in metrics and "graspd_ready" in metrics


def test_same_grasps_over_grpc_http_json_and_in_process(server, grpc_client, http_client, scene):
    req = _request(scene)
    via_grpc = GraspSet.from_response(grpc_client.detect_request(req))
    via_http = GraspSet.from_response(http_client.detect_request(req))
    with httpx.Client(base_url=server.http_url, trust_env=False) as h:
        from google.protobuf import json_format

        r = h.post(
            "/v1/grasps:detect",
            content=json_format.MessageToJson(req),
            headers={"content-type": "application/json"},
        )
        assert r.status_code == 200, r.text
        via_json = GraspSet.from_response(
            json_format.Parse(r.text, detection_pb2.DetectGraspsResponse())
        )
    det = Detector(DetectorConfig(representations=("15",)))
    det.load()
    in_process = GraspSet.from_response(encode_result(det.detect(decode_request(req, 10**6))))
    for other in (via_http, via_json, in_process):
        _same(via_grpc, other)
    assert np.all(np.diff(via_grpc.scores) <= 0), "best first"
    r = via_grpc.rotations
    np.testing.assert_allclose(
        np.einsum("nij,nik->njk", r, r), np.tile(np.eye(3), (len(r), 1, 1)), atol=1e-9
    )


def test_sample_above_plane_reaches_the_sampler(grpc_client, http_client):
    # A box and a can on a floor: sampling off the floor changes the grasps, the same way on
    # both transports.
    cloud, _ = floor_scene()
    scene = (cloud.points, cloud.viewpoints, np.argmax(cloud.seen_by, axis=1))
    req = _request(scene, sample_above_plane_m=0.01)
    above = [GraspSet.from_response(c.detect_request(req)) for c in (grpc_client, http_client)]
    _same(*above)
    everywhere = GraspSet.from_response(grpc_client.detect_request(_request(scene)))
    assert len(above[0]) != len(everywhere) or not np.allclose(
        above[0].positions, everywhere.positions
    )


def test_mirror_average_rescores_the_same_candidates(grpc_client, http_client, scene):
    # The option changes the scores, so the order, and nothing else; both transports agree
    # and the stats say how the grasps were scored.
    one = grpc_client.detect_request(_request(scene, seed=3))
    avg = [
        c.detect_request(_request(scene, seed=3, mirror_average=True))
        for c in (grpc_client, http_client)
    ]
    _same(*(GraspSet.from_response(a) for a in avg))
    assert avg[0].stats.model == one.stats.model + ", mirror-averaged"
    g1, ga = GraspSet.from_response(one), GraspSet.from_response(avg[0])
    assert np.all(np.diff(ga.scores) <= 0), "best first"

    def order(g: GraspSet) -> np.ndarray:
        return np.lexsort(np.c_[g.positions, g.quaternions].T)

    o1, oa = order(g1), order(ga)
    np.testing.assert_allclose(g1.positions[o1], ga.positions[oa], atol=1e-9)
    np.testing.assert_allclose(g1.quaternions[o1], ga.quaternions[oa], atol=1e-9)
    assert not np.allclose(g1.scores[o1], ga.scores[oa])


def test_sdk_detect_options_and_batch(grpc_client, http_client, scene):
    pts, vps, cam = scene
    top = grpc_client.detect(pts, vps, cam, num_samples=SAMPLES, seed=3, max_grasps=5)
    assert len(top) == 5
    assert top.approaches.shape == (5, 3) and top.binormals.shape == (5, 3)
    good = http_client.detect(pts, vps, cam, num_samples=SAMPLES, seed=3, min_score=0.5)
    assert np.all(good.scores >= 0.5)
    clustered = grpc_client.detect(pts, vps, cam, num_samples=SAMPLES, seed=3, cluster=True)
    everything = grpc_client.detect(pts, vps, cam, num_samples=SAMPLES, seed=3)
    assert 0 < len(clustered) < len(everything)
    reqs = [_request(scene, seed=s) for s in (1, 2)]
    for client in (grpc_client, http_client):
        batch = client.batch_detect(reqs)
        assert len(batch) == 2
        for req, resp in zip(reqs, batch, strict=True):
            _same(GraspSet.from_response(resp), GraspSet.from_response(client.detect_request(req)))


def test_eight_parallel_requests_match_eight_serial(grpc_client, http_client, scene):
    reqs = [_request(scene, seed=s, num_samples=20) for s in range(8)]
    serial = [GraspSet.from_response(grpc_client.detect_request(r)) for r in reqs]
    with cf.ThreadPoolExecutor(8) as pool:
        clients = [grpc_client, http_client] * 4
        parallel = list(
            pool.map(
                lambda a: GraspSet.from_response(a[0].detect_request(a[1])),
                zip(clients, reqs, strict=True),
            )
        )
    for a, b in zip(serial, parallel, strict=True):
        _same(a, b)


def _raw_cloud(scene, mutate) -> detection_pb2.DetectGraspsRequest:
    req = _request(scene)
    mutate(req)
    return req


def _drop_z(req):
    keep = [f for f in req.cloud.cloud.fields if f.name != "z"]
    del req.cloud.cloud.fields[:]
    req.cloud.cloud.fields.extend(keep)


def _all_nan(req):
    n = req.cloud.cloud.point_count
    req.cloud.cloud.CopyFrom(wire.encode_point_cloud(np.full((n, 3), np.nan)))


def _bad_camera(req):
    pts = np.tile([0.0, 0.0, 0.05], (10, 1))
    req.cloud.cloud.CopyFrom(wire.encode_point_cloud(pts, camera_index=np.full(10, 7)))


BAD_INPUTS = {
    "stride": (
        lambda r: setattr(r.cloud.cloud, "data", r.cloud.cloud.data[:-5]),
        "cloud.cloud.data",
        "multiple of the point stride",
    ),
    "missing_z": (_drop_z, "cloud.cloud.fields", "no 'z' field"),
    "all_nonfinite": (_all_nan, "cloud.cloud.data", "none of the"),
    "camera_index": (_bad_camera, "cloud.cloud.data", "out of range"),
    "point_index": (
        lambda r: r.region.point_indices.indices.extend([10**7]),
        "region.point_indices.indices[0]",
        "out of range",
    ),
    "hand": (
        lambda r: setattr(r.hand, "outer_diameter_m", 0.01),
        "hand.outer_diameter_m",
        "two finger widths",
    ),
    "aperture": (
        lambda r: (
            setattr(r.params, "min_aperture_m", 0.06),
            setattr(r.params, "max_aperture_m", 0.05),
        ),
        "params.min_aperture_m",
        "must not exceed max_aperture",
    ),
    "above_plane": (
        lambda r: setattr(r.params, "sample_above_plane_m", -0.01),
        "params.sample_above_plane_m",
        "must lie in [0, 1] m",
    ),
    "representation": (
        lambda r: setattr(r.params, "representation", detection_pb2.IMAGE_REPRESENTATION_KAPPLER),
        "params.representation",
        "no model",
    ),
}


@pytest.mark.parametrize("case", sorted(BAD_INPUTS))
def test_bad_input_is_invalid_argument_on_both_transports(case, grpc_client, http_client, scene):
    mutate, field, text = BAD_INPUTS[case]
    req = _raw_cloud(scene, mutate)
    for client, code in ((grpc_client, "INVALID_ARGUMENT"), (http_client, "INVALID_ARGUMENT")):
        with pytest.raises(GraspdError) as info:
            client.detect_request(req)
        assert info.value.code == code
        assert info.value.field == field, info.value
        assert text in info.value.message
        if client is http_client:
            assert info.value.http_status == 400
        _still_serving(client, scene)


def test_malformed_bodies_are_400(server):
    with httpx.Client(base_url=server.http_url, trust_env=False) as h:
        r = h.post(
            "/v1/grasps:detect", content=b"{not json", headers={"content-type": "application/json"}
        )
        assert r.status_code == 400 and r.json()["error"]["status"] == "INVALID_ARGUMENT"
        r = h.post(
            "/v1/grasps:detect",
            content=json.dumps({"cloud": {"cloud": {"bogus": 1}}}),
            headers={"content-type": "application/json"},
        )
        assert r.status_code == 400 and "bogus" in r.json()["error"]["message"]
        r = h.post(
            "/v1/grasps:detect",
            content=b"\xff\xff\xff",
            headers={"content-type": "application/x-protobuf"},
        )
        assert r.status_code == 400
    with grpc.insecure_channel(server.grpc_address) as ch:
        call = ch.unary_unary("/graspd.v1.DetectionService/DetectGrasps")
        with pytest.raises(grpc.RpcError) as info:
            call(b"\xff\xff\xff", timeout=5)
        assert info.value.code() == grpc.StatusCode.INVALID_ARGUMENT


def test_too_many_points_is_resource_exhausted(grpc_client, http_client):
    pts = np.random.default_rng(0).random((200_001, 3))
    req = build_detect_request(pts, [[0, 0, 1]])
    for client in (grpc_client, http_client):
        with pytest.raises(GraspdError) as info:
            client.detect_request(req)
        assert info.value.code == "RESOURCE_EXHAUSTED"
        assert info.value.field == "cloud.cloud.point_count"
    with pytest.raises(GraspdError) as info:
        http_client.detect_request(req)
    assert info.value.http_status == 413


def test_deadline_shorter_than_the_work(grpc_client, http_client, scene):
    req = _request(scene, num_samples=400)
    for client in (grpc_client, http_client):
        with pytest.raises(GraspdError) as info:
            client.detect_request(req, timeout_s=0.05)
        assert info.value.code == "DEADLINE_EXCEEDED"
        if client is http_client:
            assert info.value.http_status == 504
        _still_serving(client, scene)


def test_message_over_the_grpc_limit_is_refused_and_server_keeps_serving(scene):
    srv = build_server(
        DetectionSettings(grpc_port=0, http_port=0, max_message_bytes=200_000, representations="3")
    )
    srv.start(wait_ready=True)
    try:
        pts = np.random.default_rng(0).random((30_000, 3))  # 360 kB
        req = build_detect_request(pts, [[0, 0, 1]], representation="3")
        for address in (srv.grpc_address, srv.http_url):
            with DetectionClient(address) as c:
                with pytest.raises(GraspdError) as info:
                    c.detect_request(req)
                assert info.value.code == "RESOURCE_EXHAUSTED"
                c.detect_request(_request(scene, num_samples=5, representation="3"))
    finally:
        srv.stop(1.0)


def test_viewpoints_must_be_finite(grpc_client, scene):
    req = _request(scene)
    req.cloud.viewpoints.append(point_cloud_pb2.Viewpoint())
    req.cloud.viewpoints[-1].position.x = float("nan")
    with pytest.raises(GraspdError) as info:
        grpc_client.detect_request(req)
    assert info.value.field == "cloud.viewpoints"


def test_cli_detect_in_process_and_via_server_agree(server, tmp_path):
    from graspd.cli import main

    scan = SCANS / "table_mug.pcd"
    docs = []
    for where in (None, server.grpc_address, server.http_url):
        out = tmp_path / f"grasps_{len(docs)}.json"
        png = tmp_path / f"grasps_{len(docs)}.png"
        argv = ["detect", str(scan), "--num-samples", "30", "--json", str(out), "--png", str(png)]
        assert main(argv + (["--server", where] if where else [])) == 0
        assert png.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
        docs.append(json.loads(out.read_text()))
    first = docs[0]["grasps"]
    assert first and set(first[0]) >= {
        "position",
        "quaternion",
        "approach",
        "binormal",
        "axis",
        "width_m",
        "score",
    }
    assert [g["score"] for g in first] == sorted((g["score"] for g in first), reverse=True)
    for other in docs[1:]:
        assert len(other["grasps"]) == len(first)
        for a, b in zip(first, other["grasps"], strict=True):
            np.testing.assert_allclose(a["position"], b["position"], atol=1e-9)
            assert a["score"] == pytest.approx(b["score"], abs=1e-9)
