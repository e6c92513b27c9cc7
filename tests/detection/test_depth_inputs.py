"""Depth images, organized clouds, masks and tabletop scenes, on a raycast table scene whose
answers are known (tests/scenes.py: a table with two boxes, a floor and a pillar beyond it,
two cameras with known poses)."""

from __future__ import annotations

import numpy as np
import pytest

from graspd.client import DepthCamera, DetectionClient, GraspdError, build_detect_request
from graspd.schema import wire
from graspd.schema.errors import InvalidArgumentError
from services.detection.candidates import region_pool
from services.detection.tabletop import find_tabletop
from services.detection.wire import decode_request
from tests.scenes import (
    INTRINSICS,
    TABLE_BOXES,
    render_depth,
    table_cameras,
    table_scene,
)

SAMPLES = 30
NAMES = list(table_scene())


@pytest.fixture(scope="module")
def views():
    """Per camera: (pose, depth in metres, world points hit, name index hit)."""
    meshes = table_scene()
    return [(pose, *render_depth(meshes, pose)) for pose in table_cameras()]


@pytest.fixture(scope="module", params=["grpc", "http"])
def client(request, detection_server):
    address = (
        detection_server.grpc_address if request.param == "grpc" else detection_server.http_url
    )
    with DetectionClient(address) as c:
        yield c


def _mm(depth: np.ndarray) -> np.ndarray:
    return np.round(depth * 1000.0).astype(np.uint16)


def _cameras(views, encoding: str = "float") -> list[DepthCamera]:
    out = []
    for pose, depth, _, _ in views:
        d = depth.astype(np.float32) if encoding == "float" else _mm(depth)
        out.append(DepthCamera(d, INTRINSICS, camera_pose=pose))
    return out


def _on_box(points: np.ndarray, name: str, margin: float = 0.005) -> np.ndarray:
    x, y, sx, sy, h = TABLE_BOXES[name]
    lo = np.array([x - sx / 2, y - sy / 2, 0.0]) - margin
    hi = np.array([x + sx / 2, y + sy / 2, h]) + margin
    return np.all((points >= lo) & (points <= hi), axis=1)


@pytest.mark.parametrize("encoding", ["float", "uint16"])
def test_points_from_depth_match_the_raycast(views, encoding):
    req = decode_request(build_detect_request(None, depth_images=_cameras(views, encoding)), 10**6)
    pts = req.cloud.points
    start = 0
    for i, (pose, depth, hit, _) in enumerate(views):
        n = depth.size
        mine, truth = pts[start : start + n], hit.reshape(-1, 3)
        assert np.array_equal(np.isnan(mine).any(axis=1), np.isnan(truth).any(axis=1))
        ok = ~np.isnan(truth).any(axis=1)
        # float32 depth: float rounding; millimetres: half a millimetre along the ray at most.
        assert np.abs(mine[ok] - truth[ok]).max() < (1e-4 if encoding == "float" else 1e-3)
        # Each image is one more camera, at its pose's origin, and sees its own pixels.
        assert np.allclose(req.cloud.viewpoints[i], pose[:3, 3])
        assert req.cloud.seen_by[start : start + n, i].all()
        assert not np.delete(req.cloud.seen_by[start : start + n], i, axis=1).any()
        start += n


def test_png_depth_decodes_as_the_array(views):
    from io import BytesIO

    from PIL import Image

    depth = views[0][1]
    buf = BytesIO()
    Image.fromarray(_mm(depth)).save(buf, format="PNG")
    as_png = build_detect_request(None, depth_images=[DepthCamera(buf.getvalue(), INTRINSICS)])
    as_array = build_detect_request(None, depth_images=[DepthCamera(_mm(depth), INTRINSICS)])
    a = decode_request(as_png, 10**6).cloud.points
    b = decode_request(as_array, 10**6).cloud.points
    assert np.array_equal(a, b, equal_nan=True)


@pytest.mark.parametrize("kind", ["float32", "uint16"])
def test_tiff_depth_decodes_as_the_array(views, kind):
    from io import BytesIO

    from PIL import Image

    depth = views[0][1].astype(np.float32) if kind == "float32" else _mm(views[0][1])
    buf = BytesIO()
    Image.fromarray(depth).save(buf, format="TIFF")
    as_tiff = build_detect_request(None, depth_images=[DepthCamera(buf.getvalue(), INTRINSICS)])
    assert as_tiff.depth_images[0].depth.encoding == as_tiff.depth_images[0].depth.ENCODING_TIFF
    as_array = build_detect_request(None, depth_images=[DepthCamera(depth, INTRINSICS)])
    a = decode_request(as_tiff, 10**6).cloud.points
    b = decode_request(as_array, 10**6).cloud.points
    assert np.array_equal(a, b, equal_nan=True)


def test_cloud_and_depth_image_fuse_as_two_cameras(views):
    pose, depth, _, _ = views[1]
    cloud = views[0][2].reshape(-1, 3)
    cloud = cloud[~np.isnan(cloud).any(axis=1)]
    eye = views[0][0][:3, 3]
    req = build_detect_request(
        cloud, [eye], depth_images=[DepthCamera(depth.astype(np.float32), INTRINSICS, None, pose)]
    )
    dec = decode_request(req, 10**6)
    assert len(dec.cloud.points) == len(cloud) + depth.size
    assert np.allclose(dec.cloud.viewpoints, [eye, pose[:3, 3]])
    assert dec.cloud.seen_by[: len(cloud), 0].all() and dec.cloud.seen_by[len(cloud) :, 1].all()


def test_tabletop_finds_the_plane_and_the_objects_on_it(views):
    req = decode_request(build_detect_request(None, depth_images=_cameras(views)), 10**6)
    from services.detection.params import CandidateParams
    from services.detection.preprocess import prepare_cloud

    prepared = prepare_cloud(req.cloud, CandidateParams())
    scene = find_tabletop(prepared.points, prepared.viewpoints, normals=prepared.normals)
    angle = np.degrees(np.arccos(min(1.0, scene.plane.normal @ [0.0, 0.0, 1.0])))
    assert angle < 1.0
    assert abs(scene.plane.offset) < 0.002
    assert len(scene.clusters) == 2
    for cluster in scene.clusters:
        pts = prepared.points[cluster.indices]
        assert _on_box(pts, "tall_box").all() or _on_box(pts, "cube").all()
    # Sampling above the plane alone keeps the pillar beyond the table; tabletop does not.
    above = region_pool(prepared, None, 0, above_plane=0.01).points
    table = region_pool(prepared, None, 0, tabletop=True).points
    assert (above[:, 0] < -0.41).sum() > 200
    assert len(table) and (_on_box(table, "tall_box") | _on_box(table, "cube")).all()


def test_mask_restricts_the_grasps_to_the_masked_object(views, client):
    pose, depth, _, which = views[0]
    mask = which == NAMES.index("tall_box")
    grasps = client.detect_depth(
        depth.astype(np.float32),
        INTRINSICS,
        camera_pose=pose,
        mask=mask,
        num_samples=SAMPLES,
        seed=3,
    )
    assert len(grasps) > 0
    assert _on_box(grasps.sample_points, "tall_box").all()
    # The whole scene still counts for collisions: the same request without the mask
    # samples elsewhere too.
    everywhere = client.detect_depth(
        depth.astype(np.float32), INTRINSICS, camera_pose=pose, num_samples=SAMPLES, seed=3
    )
    assert not _on_box(everywhere.sample_points, "tall_box").all()


def test_two_cameras_and_a_mask_on_the_second(views, client):
    mask = views[1][3] == NAMES.index("cube")
    req = build_detect_request(
        None, depth_images=_cameras(views), mask=mask, mask_camera=1, num_samples=SAMPLES
    )
    resp = client.detect_request(req)
    assert 0 < resp.stats.region_points <= mask.sum()
    sample_points = wire.vectors_from(g.sample_point for g in resp.grasps)
    assert len(sample_points) and _on_box(sample_points, "cube").all()


def test_tabletop_over_the_wire(views, client):
    req = build_detect_request(
        None, depth_images=_cameras(views, "uint16"), tabletop=True, num_samples=SAMPLES
    )
    resp = client.detect_request(req)
    scene = resp.tabletop
    assert len(scene.clusters) == 2
    assert abs(scene.plane.normal.z) > np.cos(np.radians(1.0))
    assert abs(scene.plane.offset_m) < 0.002
    pts = wire.vectors_from(g.sample_point for g in resp.grasps)
    assert len(pts) and (_on_box(pts, "tall_box") | _on_box(pts, "cube")).all()
    # sample_above_plane alone also samples the pillar beyond the table.
    above = build_detect_request(
        None, depth_images=_cameras(views, "uint16"), sample_above_plane_m=0.01, num_samples=5
    )
    resp_above = client.detect_request(above)
    assert len(resp_above.tabletop.clusters) == 0 and resp_above.tabletop.HasField("plane")
    assert resp_above.stats.region_points > resp.stats.region_points + 200


def test_organized_cloud_with_holes_and_a_mask(views, client):
    pose, _, hit, which = views[0]
    mask = which == NAMES.index("cube")
    resp = client.detect_request(
        build_detect_request(hit, [pose[:3, 3]], mask=mask, num_samples=SAMPLES, seed=1)
    )
    pts = wire.vectors_from(g.sample_point for g in resp.grasps)
    assert len(pts) and _on_box(pts, "cube").all()


def _depth_req(views, mutate=None, **kw):
    pose, depth = views[0][0], views[0][1]
    req = build_detect_request(
        None, depth_images=[DepthCamera(_mm(depth), INTRINSICS, camera_pose=pose)], **kw
    )
    if mutate:
        mutate(req.depth_images[0])
    return req


BAD = {
    "no intrinsics": (lambda d: d.ClearField("intrinsics"), {}, "depth_images[0].intrinsics"),
    "fx zero": (lambda d: setattr(d.intrinsics, "fx", 0.0), {}, "depth_images[0].intrinsics.fx"),
    "fy negative": (
        lambda d: setattr(d.intrinsics, "fy", -300.0),
        {},
        "depth_images[0].intrinsics.fy",
    ),
    "scale zero": (lambda d: setattr(d, "depth_scale", 0.0), {}, "depth_images[0].depth_scale"),
    "scale metres on mm": (
        lambda d: setattr(d, "depth_scale", 1.0),
        {},
        "depth_images[0].depth_scale",
    ),
    "no valid depth": (
        lambda d: setattr(d.depth, "data", bytes(len(d.depth.data))),
        {},
        "depth_images[0].depth.data",
    ),
    "truncated": (
        lambda d: setattr(d.depth, "data", d.depth.data[:-2]),
        {},
        "depth_images[0].depth.data",
    ),
    "not rigid": (
        lambda d: setattr(d.camera_pose.orientation, "w", 2.0),
        {},
        "depth_images[0].camera_pose.orientation",
    ),
    "mask size": (None, {"mask": np.ones((10, 10), bool)}, "region.mask.mask"),
    "mask empty": (None, {"mask": np.zeros((240, 320), bool)}, "region.mask.mask"),
    "mask camera": (
        None,
        {"mask": np.ones((240, 320), bool), "mask_camera": 3},
        "region.mask.depth_image_index",
    ),
    "colour size": (
        lambda d: d.color.CopyFrom(wire.encode_image(np.zeros((4, 4, 3), np.uint8))),
        {},
        "depth_images[0].color",
    ),
}


@pytest.mark.parametrize("case", sorted(BAD))
def test_bad_depth_input_names_the_field(views, client, case):
    mutate, kw, field = BAD[case]
    with pytest.raises(GraspdError) as info:
        client.detect_request(_depth_req(views, mutate, num_samples=5, **kw))
    assert info.value.code == "INVALID_ARGUMENT", info.value
    assert info.value.field == field, info.value
    # ... and the service keeps serving.
    assert len(client.detect_request(_depth_req(views, num_samples=5)).grasps) >= 0


def test_mask_on_an_unorganized_cloud_is_refused(views):
    cloud = views[0][2].reshape(-1, 3)
    req = build_detect_request(cloud[~np.isnan(cloud).any(axis=1)], mask=np.ones((4, 4), bool))
    with pytest.raises(InvalidArgumentError) as info:
        decode_request(req, 10**6)
    assert info.value.field == "region.mask.depth_image_index"


def test_sdk_refuses_a_camera_pose_that_is_not_rigid(views):
    pose = views[0][0].copy()
    pose[:3, :3] *= 1.1
    with pytest.raises(InvalidArgumentError) as info:
        build_detect_request(
            None, depth_images=[DepthCamera(_mm(views[0][1]), INTRINSICS, None, pose)]
        )
    assert info.value.field == "depth_images[0].camera_pose"


def test_region_points_are_reported(views, client):
    resp = client.detect_request(_depth_req(views, num_samples=5))
    assert resp.stats.region_points == resp.stats.points_used
    assert not resp.HasField("tabletop")


def test_tabletop_takes_the_table_over_a_larger_floor():
    """At 640 x 480 the floor beyond the table holds more voxels than the table: the dominant
    plane is the floor, and the table, a large parallel plane above it, is the support."""
    from services.detection.params import CandidateParams
    from services.detection.preprocess import prepare_cloud
    from services.detection.support_plane import fit_support_plane

    k = (600.0, 600.0, 319.5, 239.5)
    meshes = table_scene()
    cams = [
        DepthCamera(_mm(render_depth(meshes, pose, k, (480, 640))[0]), k, None, pose)
        for pose in table_cameras()
    ]
    cloud = decode_request(build_detect_request(None, depth_images=cams), 10**6).cloud
    prepared = prepare_cloud(cloud, CandidateParams())
    assert fit_support_plane(prepared.points, prepared.viewpoints).offset < -0.6
    scene = find_tabletop(prepared.points, prepared.viewpoints, normals=prepared.normals)
    assert abs(scene.plane.offset) < 0.002
    assert len(scene.clusters) == 2
