"""Files straight over HTTP (services/detection/http_files.py): a PCD, PLY, NPY or XYZ cloud or
a depth PNG as the body of POST /v1/grasps:detect, or a multipart body with a file, the
options as JSON and a mask; options as query parameters; a real server on 127.0.0.1."""

from __future__ import annotations

import io
import json

import httpx
import numpy as np
import pytest

from graspd.client import DetectionClient, build_detect_request
from graspd.schema.cloud_files import read_points
from services.detection.settings import DetectionSettings, build_server
from tests.paths import SCANS
from tests.scenes import INTRINSICS, TABLE_BOXES, render_depth, table_cameras, table_scene
from tests.sdk.test_cloud_files import write_pcd

KRYLON = SCANS / "krylon.pcd"
PATH = "/v1/grasps:detect"
MAX_POINTS = 100_000
MAX_BODY = 2 * 1024 * 1024
NAMES = list(table_scene())


@pytest.fixture(scope="module")
def server():
    settings = DetectionSettings(
        grpc_port=0, http_port=0, max_points=MAX_POINTS, max_message_bytes=MAX_BODY
    )
    srv = build_server(settings)
    srv.start(wait_ready=True)
    yield srv
    srv.stop(1.0)


@pytest.fixture(scope="module")
def http(server):
    with httpx.Client(base_url=server.http_url, timeout=120.0, trust_env=False) as c:
        yield c


@pytest.fixture(scope="module")
def view():
    pose = table_cameras()[0]
    depth, points, which = render_depth(table_scene(), pose)
    return pose, depth, points, which


def _png(array: np.ndarray) -> bytes:
    from PIL import Image

    buf = io.BytesIO()
    Image.fromarray(array).save(buf, format="PNG")
    return buf.getvalue()


def _ok(resp: httpx.Response) -> dict:
    assert resp.status_code == 200, resp.text
    return resp.json()


def _violation(resp: httpx.Response) -> str:
    """The field a 400/413 names (BadRequest's field violation)."""
    doc = resp.json()["error"]
    for d in doc["details"]:
        if "fieldViolations" in d:
            return d["fieldViolations"][0]["field"]
    raise AssertionError(doc)


def _samples(doc: dict) -> np.ndarray:
    return np.array(
        [[g["samplePoint"].get(k, 0.0) for k in "xyz"] for g in doc.get("grasps", [])]
    ).reshape(-1, 3)


def _on_box(points: np.ndarray, name: str, margin: float = 0.01) -> np.ndarray:
    x, y, sx, sy, h = TABLE_BOXES[name]
    lo = np.array([x - sx / 2, y - sy / 2, 0.0]) - margin
    hi = np.array([x + sx / 2, y + sy / 2, h]) + margin
    return np.all((points >= lo) & (points <= hi), axis=1)


def _krylon_files(tmp_path) -> dict[str, bytes]:
    """krylon.pcd as each format (open3d writes the PLY)."""
    o3d = pytest.importorskip("open3d")
    pts = read_points(KRYLON)
    pcd = o3d.geometry.PointCloud(o3d.utility.Vector3dVector(pts))
    o3d.io.write_point_cloud(str(tmp_path / "k.ply"), pcd)
    buf = io.BytesIO()
    np.save(buf, pts)
    return {
        "pcd": KRYLON.read_bytes(),
        "ply": (tmp_path / "k.ply").read_bytes(),
        "npy": buf.getvalue(),
        "xyz": "\n".join(" ".join(f"{v:.6f}" for v in p) for p in pts).encode(),
    }


def test_a_pcd_body_gives_the_grasps_of_the_same_protobuf_request(http, server):
    """What `curl --data-binary @krylon.pcd -H 'content-type: application/x-pcd'` sends."""
    doc = _ok(
        http.post(
            PATH,
            params={"num_samples": 30, "seed": 3},
            content=KRYLON.read_bytes(),
            headers={"content-type": "application/x-pcd"},
        )
    )
    req = build_detect_request(read_points(KRYLON), num_samples=30, seed=3)
    with DetectionClient(server.grpc_address) as client:
        want = client.detect_request(req)
    assert len(doc["grasps"]) == len(want.grasps) > 0
    got = _samples(doc)
    mine = np.array([[g.sample_point.x, g.sample_point.y, g.sample_point.z] for g in want.grasps])
    np.testing.assert_allclose(got, mine, atol=1e-7)
    assert doc["stats"]["regionPoints"] == want.stats.region_points


@pytest.mark.parametrize(
    "fmt, content_type, params",
    [
        ("ply", "application/x-ply", {}),
        ("npy", "application/x-npy", {}),
        ("xyz", "text/plain", {}),
        ("pcd", "application/octet-stream", {"format": "pcd"}),
        ("ply", "application/octet-stream", {}),  # sniffed
        ("pcd", "application/x-www-form-urlencoded", {}),  # curl --data-binary without -H
    ],
)
def test_every_cloud_format_reads_the_same(http, tmp_path, fmt, content_type, params):
    files = _krylon_files(tmp_path)
    query = {"num_samples": 20, **params}
    pcd = {"content-type": "application/x-pcd"}
    ref = _ok(http.post(PATH, params={"num_samples": 20}, content=files["pcd"], headers=pcd))
    doc = _ok(
        http.post(PATH, params=query, content=files[fmt], headers={"content-type": content_type})
    )
    assert len(doc["grasps"]) == len(ref["grasps"]) > 0
    np.testing.assert_allclose(_samples(doc), _samples(ref), atol=1e-6)


def test_an_organized_compressed_pcd_with_rgba_and_tabletop(http, view):
    pose, _, world, _ = view
    inv = np.linalg.inv(pose)
    cam = world @ inv[:3, :3].T + inv[:3, 3]
    rgba = np.random.default_rng(0).integers(0, 256, (cam.shape[0] * cam.shape[1], 4), np.uint8)
    body = write_pcd(cam, rgba)
    doc = _ok(
        http.post(
            PATH,
            params={"num_samples": 30, "tabletop": "true", "frame_id": "camera"},
            content=body,
            headers={"content-type": "application/x-pcd"},
        )
    )
    assert doc["frameId"] == "camera"
    assert len(doc["tabletop"]["clusters"]) >= 2
    world_samples = _samples(doc) @ pose[:3, :3].T + pose[:3, 3]
    assert (_on_box(world_samples, "tall_box") | _on_box(world_samples, "cube")).all()


def test_a_depth_png_body_with_intrinsics_and_a_camera_pose(http, view):
    pose, depth, _, _ = view
    body = _png(np.round(depth * 1000).astype(np.uint16))
    fx, fy, cx, cy = INTRINSICS
    params = {
        "fx": fx, "fy": fy, "cx": cx, "cy": cy, "depth_scale": 0.001,
        "camera_pose": ",".join(f"{v:.12g}" for v in pose.reshape(-1)),
        "num_samples": 30, "sample_above_plane_m": 0.01,
    }  # fmt: skip
    doc = _ok(http.post(PATH, params=params, content=body, headers={"content-type": "image/png"}))
    samples = _samples(doc)  # in the pose's (world) frame
    assert len(samples) and (samples[:, 2] > 0.009).all(), samples
    assert doc["tabletop"]["plane"]["normal"]["z"] == pytest.approx(1.0, abs=1e-3)


def test_a_multipart_body_with_options_and_a_mask(http, view):
    pose, depth, _, which = view
    mask = _png(np.where(which == NAMES.index("cube"), 255, 0).astype(np.uint8))
    fx, fy, cx, cy = INTRINSICS
    options = {"params": {"numSamples": 30, "seed": 1}, "frameId": "table"}
    resp = http.post(
        PATH,
        params={"fx": fx, "fy": fy, "cx": cx, "cy": cy, "max_grasps": 5},
        files={
            "file": ("depth.png", _png(np.round(depth * 1000).astype(np.uint16)), "image/png"),
            "request": (None, json.dumps(options), "application/json"),
            "mask": ("mask.png", mask, "image/png"),
        },
    )
    doc = _ok(resp)
    assert 0 < len(doc["grasps"]) <= 5
    cam = _samples(doc)
    world = cam @ pose[:3, :3].T + pose[:3, 3]
    assert _on_box(world, "cube").all(), world
    assert doc["frameId"] == "table"


def test_a_multipart_cloud_file_as_curl_F_sends_it(http):
    """`curl -F file=@krylon.pcd`: the part is application/octet-stream, named by its file."""
    doc = _ok(
        http.post(
            PATH,
            params={"num_samples": 20},
            files={"file": ("krylon.pcd", KRYLON.read_bytes(), "application/octet-stream")},
        )
    )
    assert doc["grasps"]


@pytest.mark.parametrize(
    "params, content_type, body, field",
    [
        ({"num_sample": "5"}, "application/x-pcd", "krylon", "num_sample"),
        ({"num_samples": "many"}, "application/x-pcd", "krylon", "num_samples"),
        ({"tabletop": "maybe"}, "application/x-pcd", "krylon", "tabletop"),
        ({"format": "ply"}, "application/x-pcd", "krylon", "format"),
        ({"format": "las"}, "application/octet-stream", "krylon", "format"),
        ({"fx": "300"}, "application/x-pcd", "krylon", "fx"),
        ({"fx": "300", "fy": "300", "cx": "160"}, "image/png", "png", "cy"),
        ({"fx": "a", "fy": "300", "cx": "160", "cy": "120"}, "image/png", "png", "fx"),
        ({"fx": "300", "fy": "300", "cx": "160", "cy": "120", "camera_pose": "1,0,0"},
         "image/png", "png", "camera_pose"),
        ({"viewpoint": "0,0"}, "application/x-pcd", "krylon", "viewpoint"),
        ({}, "application/x-pcd", "truncated", "body"),
        ({}, "application/xml", "krylon", "content-type"),
        ({"mask": "x"}, "application/x-pcd", "krylon", "mask"),
    ],
)  # fmt: skip
def test_bad_input_is_a_400_naming_the_parameter(http, view, params, content_type, body, field):
    data = {
        "krylon": KRYLON.read_bytes(),
        "png": _png(np.round(view[1] * 1000).astype(np.uint16)),
        "truncated": write_pcd(np.random.default_rng(0).random((50, 3)), data="binary")[:-20],
    }[body]
    resp = http.post(PATH, params=params, content=data, headers={"content-type": content_type})
    assert resp.status_code == 400, resp.text
    assert _violation(resp) == field, resp.text


def test_the_servers_own_checks_name_the_field_too(http, view):
    """A depth scale that puts the median depth at 637 m: the decoder's message, as JSON's."""
    fx, fy, cx, cy = INTRINSICS
    resp = http.post(
        PATH,
        params={"fx": fx, "fy": fy, "cx": cx, "cy": cy, "depth_scale": 1},
        content=_png(np.round(view[1] * 1000).astype(np.uint16)),
        headers={"content-type": "image/png"},
    )
    assert resp.status_code == 400 and _violation(resp) == "depth_images[0].depth_scale"


def test_multipart_errors_name_the_part(http):
    pcd = KRYLON.read_bytes()
    cases = [
        ({"request": (None, "{}", "application/json")}, "file"),
        ({"file": ("k.pcd", pcd, "application/x-pcd"), "extra": (None, "1")}, "extra"),
        ({"file": ("k.pcd", pcd, "application/x-pcd"), "request": (None, "{not json")}, "request"),
        (
            {
                "file": ("k.pcd", pcd, "application/x-pcd"),
                "request": (None, json.dumps({"cloud": {"cloud": {"pointCount": 1}}})),
            },
            "request",
        ),
    ]
    for files, field in cases:
        resp = http.post(PATH, files=files)
        assert resp.status_code == 400, resp.text
        assert _violation(resp) == field, resp.text


def test_the_size_limits_apply(http):
    big = write_pcd(np.random.default_rng(1).random((MAX_POINTS + 10_000, 3)), data="binary")
    assert len(big) < MAX_BODY
    resp = http.post(PATH, content=big, headers={"content-type": "application/x-pcd"})
    assert resp.status_code == 413 and _violation(resp) == "body", resp.text
    huge = (SCANS / "table_mug.pcd").read_bytes()
    assert len(huge) > MAX_BODY
    resp = http.post(PATH, content=huge, headers={"content-type": "application/x-pcd"})
    assert resp.status_code == 413 and _violation(resp) == "body", resp.text


def test_the_openapi_document_describes_file_bodies(http):
    doc = http.get("/openapi.json").json()
    op = doc["paths"][PATH]["post"]
    content = op["requestBody"]["content"]
    for t in ("application/json", "application/x-pcd", "application/x-ply", "application/x-npy",
              "application/octet-stream", "image/png", "multipart/form-data"):  # fmt: skip
        assert t in content, t
    assert content["multipart/form-data"]["schema"]["required"] == ["file"]
    names = {p["name"] for p in op["parameters"]}
    assert {
        "num_samples",
        "tabletop",
        "sample_above_plane_m",
        "hand_depth_m",
        "region_box",
    } <= names
    assert {"fx", "fy", "cx", "cy", "depth_scale", "camera_pose", "format", "viewpoint"} <= names
    # the JSON body is unchanged, and other methods take no files
    batch = doc["paths"]["/v1/grasps:batchDetect"]["post"]["requestBody"]["content"]
    assert set(batch) == {"application/json", "application/x-protobuf"}


def test_a_float_tiff_depth_body(http, view):
    from io import BytesIO

    from PIL import Image

    pose, depth, _, _ = view
    buf = BytesIO()
    Image.fromarray(depth.astype(np.float32), mode="F").save(buf, format="TIFF")
    fx, fy, cx, cy = INTRINSICS
    params = {
        "fx": fx, "fy": fy, "cx": cx, "cy": cy,
        "camera_pose": ",".join(f"{v:.12g}" for v in pose.reshape(-1)),
        "num_samples": 30, "sample_above_plane_m": 0.01,
    }  # fmt: skip
    headers = {"content-type": "image/tiff"}
    doc = _ok(http.post(PATH, params=params, content=buf.getvalue(), headers=headers))
    samples = _samples(doc)
    assert len(samples) and (samples[:, 2] > 0.009).all(), samples
