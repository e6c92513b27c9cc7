"""``graspd detect`` on the inputs users have: an organized, NaN-holding, binary_compressed PCD
with an rgba field, depth images (PNG and NPY) with intrinsics, a camera pose and a mask, every
request option as a flag; in this process and through a server (gRPC and HTTP). The scene is
tests/scenes.py's raycast table with two boxes."""

from __future__ import annotations

import argparse
import io
import json

import numpy as np
import pytest

from graspd.cli import build_parser, main
from graspd.cli.detect import build_scan_request
from graspd.schema.request_options import OPTIONS
from graspd.v1 import detection_pb2, image_pb2
from tests.scenes import INTRINSICS, TABLE_BOXES, render_depth, table_cameras, table_scene
from tests.sdk.test_cloud_files import write_pcd

SAMPLES = "30"
NAMES = list(table_scene())


@pytest.fixture(scope="module")
def view():
    """(T_world_camera, depth (H, W) metres, world points (H, W, 3), name index (H, W))."""
    pose = table_cameras()[0]
    depth, points, which = render_depth(table_scene(), pose)
    return pose, depth, points, which


def _camera_frame(pose: np.ndarray, world: np.ndarray) -> np.ndarray:
    inv = np.linalg.inv(pose)
    return world @ inv[:3, :3].T + inv[:3, 3]


def _world(pose: np.ndarray, cam: np.ndarray) -> np.ndarray:
    return cam @ pose[:3, :3].T + pose[:3, 3]


def _on_box(points: np.ndarray, name: str, margin: float = 0.01) -> np.ndarray:
    x, y, sx, sy, h = TABLE_BOXES[name]
    lo = np.array([x - sx / 2, y - sy / 2, 0.0]) - margin
    hi = np.array([x + sx / 2, y + sy / 2, h]) + margin
    return np.all((points >= lo) & (points <= hi), axis=1)


@pytest.fixture(scope="module")
def organized_pcd(view, tmp_path_factory):
    """The camera's organized cloud in its optical frame as a binary_compressed PCD with an
    rgba field; NaN where it saw nothing and (0, 0, 0) at a few pixels more (a driver's
    'no return')."""
    pose, _, world, _ = view
    cam = _camera_frame(pose, world.reshape(-1, 3)).reshape(world.shape)
    rng = np.random.default_rng(5)
    cam[rng.random(cam.shape[:2]) < 0.02] = 0.0
    rgba = rng.integers(0, 256, size=(cam.shape[0] * cam.shape[1], 4), dtype=np.uint8)
    path = tmp_path_factory.mktemp("scans") / "organized.pcd"
    path.write_bytes(write_pcd(cam, rgba))
    assert b"DATA binary_compressed" in path.read_bytes()[:400]
    return path


def _png(array: np.ndarray) -> bytes:
    from PIL import Image

    buf = io.BytesIO()
    Image.fromarray(array).save(buf, format="PNG")
    return buf.getvalue()


def _detect_json(tmp_path, capsys, *argv: str) -> dict:
    out = tmp_path / "out.json"
    rc = main(["detect", *argv, "--num-samples", SAMPLES, "--json", str(out)])
    err = capsys.readouterr().err
    assert rc == 0, err
    return json.loads(out.read_text())


def _samples(doc: dict) -> np.ndarray:
    """Where each grasp was sampled (its position lies up to a hand's depth away)."""
    return np.array([g["sample_point"] for g in doc["grasps"]]).reshape(-1, 3)


# --- the organized PCD, in this process ---------------------------------------------------


def test_organized_pcd_above_the_plane_in_process(tmp_path, capsys, view, organized_pcd):
    pose = view[0]
    doc = _detect_json(tmp_path, capsys, str(organized_pcd), "--sample-above-plane-m", "0.01")
    assert doc["input"] == "organized cloud"
    assert doc["grasps"], "grasps on the boxes"
    assert 0 < doc["region_points"] < doc["points_used"]
    # The plane found is the table's, in the camera's frame.
    normal = np.array(doc["tabletop"]["plane"]["normal"])
    table_up = pose[:3, :3].T @ np.array([0.0, 0.0, 1.0])
    assert abs(normal @ table_up) > np.cos(np.radians(2.0))
    # Samples lie above the table (on the boxes, or on the pillar beyond the table, which
    # --tabletop leaves out), none on its top.
    world = _world(pose, _samples(doc))
    assert (world[:, 2] > 0.009).all(), world


def test_organized_pcd_tabletop_in_process(tmp_path, capsys, view, organized_pcd):
    pose = view[0]
    doc = _detect_json(tmp_path, capsys, str(organized_pcd), "--tabletop")
    clusters = doc["tabletop"]["clusters"]
    assert len(clusters) >= 2, clusters
    world = _world(pose, _samples(doc))
    assert doc["grasps"]
    assert (_on_box(world, "tall_box") | _on_box(world, "cube")).all(), world


# --- through a server ---------------------------------------------------------------------


def test_depth_png_with_a_mask_and_a_camera_pose_over_http(
    tmp_path, capsys, view, detection_server
):
    pose, depth, _, which = view
    (tmp_path / "depth.png").write_bytes(_png(np.round(depth * 1000).astype(np.uint16)))
    mask = np.where(which == NAMES.index("cube"), 255, 0).astype(np.uint8)
    (tmp_path / "mask.png").write_bytes(_png(mask))
    np.savetxt(tmp_path / "pose.txt", pose)
    doc = _detect_json(
        tmp_path, capsys,
        str(tmp_path / "depth.png"), "--intrinsics", *map(str, INTRINSICS),
        "--depth-scale", "0.001", "--camera-pose", str(tmp_path / "pose.txt"),
        "--mask", str(tmp_path / "mask.png"), "--server", detection_server.http_url,
    )  # fmt: skip
    assert doc["input"] == "depth image"
    assert doc["grasps"]
    assert 0 < doc["region_points"] < doc["points_used"]
    # The grasps come back in the pose's (world) frame, on the masked cube only.
    assert _on_box(_samples(doc), "cube").all(), _samples(doc)


def test_depth_npy_in_the_cameras_frame_over_grpc(tmp_path, capsys, view, detection_server):
    pose, depth, _, _ = view
    np.save(tmp_path / "depth.npy", depth.astype(np.float32))  # metres
    doc = _detect_json(
        tmp_path, capsys,
        str(tmp_path / "depth.npy"), "--intrinsics", *map(str, INTRINSICS),
        "--sample-above-plane-m", "0.01", "--server", detection_server.grpc_address,
        "--png", str(tmp_path / "grasps.png"),
    )  # fmt: skip
    assert doc["grasps"] and doc["frame_id"] == "depth"
    assert (tmp_path / "grasps.png").read_bytes().startswith(b"\x89PNG")
    world = _world(pose, _samples(doc))  # no pose given: the camera's frame
    assert (world[:, 2] > 0.009).all(), world


def test_depth_tiff_over_grpc(tmp_path, capsys, view, detection_server):
    from PIL import Image

    pose, depth, _, _ = view
    Image.fromarray(depth.astype(np.float32), mode="F").save(tmp_path / "depth.tiff")
    doc = _detect_json(
        tmp_path, capsys,
        str(tmp_path / "depth.tiff"), "--intrinsics", *map(str, INTRINSICS),
        "--sample-above-plane-m", "0.01", "--server", detection_server.grpc_address,
        "--png", str(tmp_path / "grasps.png"),
    )  # fmt: skip
    assert doc["grasps"] and doc["input"] == "depth image"
    assert (_world(pose, _samples(doc))[:, 2] > 0.009).all()


def test_a_mask_on_the_organized_pcd_over_grpc(
    tmp_path, capsys, view, organized_pcd, detection_server
):
    pose, _, _, which = view
    np.save(tmp_path / "mask.npy", which == NAMES.index("tall_box"))
    doc = _detect_json(
        tmp_path, capsys,
        str(organized_pcd), "--mask", str(tmp_path / "mask.npy"),
        "--server", detection_server.grpc_address,
    )  # fmt: skip
    assert doc["grasps"]
    assert _on_box(_world(pose, _samples(doc)), "tall_box").all()


# --- every option a flag, the old ones kept -----------------------------------------------


def _detect_parser() -> argparse.ArgumentParser:
    sub = next(a for a in build_parser()._actions if isinstance(a, argparse._SubParsersAction))
    return sub.choices["detect"]


def test_every_option_of_the_table_is_a_detect_flag():
    flags = set(_detect_parser()._option_string_actions)
    missing = [f for o in OPTIONS for f in o.flags if f not in flags]
    assert not missing, missing


def test_the_flags_reach_the_request(organized_pcd):
    args = _detect_parser().parse_args(
        [
            str(organized_pcd), "--channels", "3", "--cluster", "--min-score", "0.3",
            "--num-samples", "40", "--seed", "2", "--max-grasps", "7", "--mirror-average",
            "--workspace", "-1", "-1", "0", "1", "1", "2", "--voxel-size-m", "0.004",
            "--no-check-behind-hand", "--min-aperture-m", "0.01", "--max-aperture-m", "0.07",
            "--tabletop", "--hand-depth-m", "0.05", "--hand-finger-width-m", "0.008",
            "--region-box", "-0.1", "-0.1", "0.3", "0.1", "0.1", "1", "--num-orientations", "4",
            "--cluster-min-inliers", "2", "--frame-id", "camera",
        ]
    )  # fmt: skip
    req, scan = build_scan_request(args)
    p = req.params
    assert p.representation == detection_pb2.IMAGE_REPRESENTATION_CHANNELS_3
    assert p.cluster_grasps and p.cluster_min_inliers == 2 and p.mirror_average
    assert (p.num_samples, p.seed, p.max_grasps, p.num_orientations) == (40, 2, 7, 4)
    assert p.min_score == pytest.approx(0.3) and p.voxel_size_m == pytest.approx(0.004)
    assert p.HasField("check_behind_hand") and not p.check_behind_hand
    assert p.tabletop and p.max_aperture_m == pytest.approx(0.07)
    assert req.hand.depth_m == pytest.approx(0.05)
    assert req.hand.finger_width_m == pytest.approx(0.008)
    assert req.region.WhichOneof("region") == "box"
    assert req.frame_id == "camera"
    cloud = req.cloud.cloud
    assert (cloud.height, cloud.width) == scan.image_size == (240, 320)
    # Unset flags stay unset: the server's defaults apply.
    bare, _ = build_scan_request(_detect_parser().parse_args([str(organized_pcd)]))
    assert not bare.params.HasField("num_samples") and not bare.HasField("hand")


def test_a_depth_png_travels_as_png_bytes(tmp_path, view):
    depth = np.round(view[1] * 1000).astype(np.uint16)
    data = _png(depth)
    (tmp_path / "d.png").write_bytes(data)
    (tmp_path / "c.png").write_bytes(_png(np.zeros((*depth.shape, 3), dtype=np.uint8)))
    args = _detect_parser().parse_args(
        [str(tmp_path / "d.png"), "--intrinsics", *map(str, INTRINSICS), "--color",
         str(tmp_path / "c.png")]
    )  # fmt: skip
    req, scan = build_scan_request(args)
    assert not req.HasField("cloud") and len(req.depth_images) == 1
    d = req.depth_images[0]
    assert d.depth.encoding == image_pb2.Image.ENCODING_PNG and d.depth.data == data
    assert d.color.encoding == image_pb2.Image.ENCODING_PNG
    assert (d.intrinsics.fx, d.intrinsics.cy) == (INTRINSICS[0], INTRINSICS[3])
    assert scan.image_size == depth.shape and scan.num_points == depth.size


# --- bad input: exit 2, the flag or field named, no traceback -----------------------------


@pytest.fixture(scope="module")
def files(view, tmp_path_factory):
    d = tmp_path_factory.mktemp("inputs")
    depth = np.round(view[1] * 1000).astype(np.uint16)
    np.save(d / "depth.npy", depth)
    np.save(d / "empty.npy", np.zeros_like(depth))
    np.save(d / "small_mask.npy", np.ones((10, 10), dtype=np.uint8))
    np.save(d / "cloud.npy", np.random.default_rng(0).random((100, 3)) + 0.5)
    shear = np.eye(4)
    shear[0, 1] = 0.3
    np.savetxt(d / "shear.txt", shear)
    (d / "short.txt").write_text("1 0 0\n0 1 0\n")
    return d


@pytest.mark.parametrize(
    "argv, message",
    [
        (["depth.npy"], "--intrinsics: depth.npy is a depth image"),
        (["cloud.npy", "--intrinsics", "1", "1", "1", "1"], "--intrinsics: applies to a depth"),
        (["cloud.npy", "--mask", "small_mask.npy"], "--mask: cloud.npy is not an organized"),
        (["depth.npy", "--intrinsics", *map(str, INTRINSICS), "--camera-pose", "shear.txt"],
         "--camera-pose: is not a rigid transform"),
        (["depth.npy", "--intrinsics", *map(str, INTRINSICS), "--camera-pose", "short.txt"],
         "--camera-pose: short.txt: expected 4 x 4"),
        (["depth.npy", "--intrinsics", *map(str, INTRINSICS), "--depth-scale", "0"],
         "--depth-scale: must be > 0"),
        (["depth.npy", "--intrinsics", *map(str, INTRINSICS), "--viewpoint", "0", "0", "0"],
         "--viewpoint"),
        (["cloud.npy", "--region-indices", "1,b"], "--region-indices: expected integers"),
        (["missing.pcd"], "scan: no such file"),
    ],
)  # fmt: skip
def test_bad_input_is_named_without_a_server(files, capsys, monkeypatch, argv, message):
    monkeypatch.chdir(files)
    assert main(["detect", *argv]) == 2
    err = capsys.readouterr().err
    assert message in err and "Traceback" not in err, err


@pytest.mark.parametrize(
    "argv, field",
    [
        (["depth.npy", "--intrinsics", "0", "300", "159.5", "119.5"],
         "depth_images[0].intrinsics.fx"),
        (["depth.npy", "--intrinsics", *map(str, INTRINSICS), "--depth-scale", "1"],
         "depth_images[0].depth_scale"),
        (["empty.npy", "--intrinsics", *map(str, INTRINSICS)], "depth_images[0].depth"),
        (["depth.npy", "--intrinsics", *map(str, INTRINSICS), "--mask", "small_mask.npy"],
         "region.mask"),
    ],
)  # fmt: skip
def test_bad_input_the_server_refuses_names_the_field(
    files, capsys, monkeypatch, detection_server, argv, field
):
    monkeypatch.chdir(files)
    assert main(["detect", *argv, "--server", detection_server.grpc_address]) == 2
    err = capsys.readouterr().err
    assert f"graspd: error: INVALID_ARGUMENT: {field}" in err and "Traceback" not in err, err
