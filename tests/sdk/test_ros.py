"""graspd.ros on synthetic ROS messages built here: dicts (rosbridge / YAML style) and objects
(what rospy, rclpy and rosbags hand out), ROS 1 and ROS 2 spellings, rows padded past their
payload, big-endian data; the decoded points and depths are checked value by value."""

from __future__ import annotations

import array
from types import SimpleNamespace as NS

import numpy as np
import pytest

from graspd import ros
from graspd.schema import wire
from graspd.schema.errors import InvalidArgumentError
from graspd.v1 import image_pb2

FLOAT32, FLOAT64, UINT8 = 7, 8, 2

# A 2 x 3 organized cloud, one pixel missed (NaN).
XYZ = np.array(
    [
        [[0.1, -0.2, 0.5], [0.125, -0.2, 0.5], [np.nan, np.nan, np.nan]],
        [[0.1, -0.175, 0.75], [0.125, -0.175, 0.75], [0.15, -0.175, 1.0]],
    ]
)


def _cloud_bytes(xyz: np.ndarray, dtype: str, point_step: int, row_step: int, extra=None) -> bytes:
    """Rows of points (x, y, z at offsets 0, size, 2 size, an extra uint8 after them), each
    row padded with 0xEE bytes to row_step."""
    size = np.dtype(dtype).itemsize
    rows = []
    for row in xyz:
        buf = bytearray(b"\xee" * row_step)
        for j, p in enumerate(row):
            start = j * point_step
            buf[start : start + 3 * size] = np.asarray(p, dtype=dtype).tobytes()
            if extra is not None:
                buf[start + 3 * size] = extra
        rows.append(bytes(buf))
    return b"".join(rows)


def _fields(dtype_code: int, size: int, as_dict: bool) -> list:
    specs = [("x", 0), ("y", size), ("z", 2 * size), ("intensity", 3 * size)]
    out = []
    for name, off in specs:
        code = UINT8 if name == "intensity" else dtype_code
        f = {"name": name, "offset": off, "datatype": code, "count": 1}
        out.append(f if as_dict else NS(**f))
    return out


def test_an_organized_float32_cloud_as_a_dict_with_padded_rows():
    # point_step 16 (x, y, z, intensity, 3 unused bytes), rows padded to 56 bytes (48 used).
    data = _cloud_bytes(XYZ, "<f4", 16, 56, extra=200)
    msg = {
        "header": {"frame_id": "camera_depth_optical_frame", "stamp": {"sec": 1, "nanosec": 2}},
        "height": 2,
        "width": 3,
        "fields": _fields(FLOAT32, 4, as_dict=True),
        "is_bigendian": False,
        "point_step": 16,
        "row_step": 56,
        "data": data,
        "is_dense": False,
    }
    pts = ros.point_cloud2_points(msg)
    assert pts.shape == (2, 3, 3) and pts.dtype == np.float64
    np.testing.assert_array_equal(pts, XYZ.astype(np.float32).astype(np.float64))
    assert np.isnan(pts[0, 2]).all()

    req = ros.request_from_point_cloud2(msg, num_samples=50)
    assert req.frame_id == "camera_depth_optical_frame"
    assert (req.cloud.cloud.height, req.cloud.cloud.width) == (2, 3)
    assert req.params.num_samples == 50
    decoded = wire.decode_point_cloud(req.cloud.cloud)
    np.testing.assert_array_equal(decoded["points"], pts.reshape(-1, 3))
    np.testing.assert_array_equal(decoded["image_size"], [2, 3])


def test_an_unorganized_big_endian_float64_cloud_as_objects():
    flat = XYZ.reshape(1, 6, 3)
    data = _cloud_bytes(flat, ">f8", 32, 6 * 32, extra=7)  # no row padding
    msg = NS(
        header=NS(frame_id="lidar", stamp=NS(sec=0, nanosec=0)),
        height=1,
        width=6,
        fields=_fields(FLOAT64, 8, as_dict=False),
        is_bigendian=True,
        point_step=32,
        row_step=6 * 32,
        data=np.frombuffer(data, np.uint8),  # rosbags hands out a uint8 array
        is_dense=False,
    )
    pts = ros.point_cloud2_points(msg)
    assert pts.shape == (6, 3)
    np.testing.assert_array_equal(pts, flat.reshape(-1, 3))  # float64: exact
    req = ros.request_from_point_cloud2(msg, viewpoints=[[0.0, 0.0, 0.2]])
    assert req.frame_id == "lidar" and req.cloud.cloud.width == 0
    assert req.cloud.viewpoints[0].position.z == pytest.approx(0.2)


def test_a_cloud_whose_last_row_omits_its_padding_and_an_rclpy_array():
    data = _cloud_bytes(XYZ, "<f4", 16, 52, extra=1)[:-4]
    msg = NS(
        height=2,
        width=3,
        fields=_fields(FLOAT32, 4, as_dict=False),
        is_bigendian=False,
        point_step=16,
        row_step=52,
        data=array.array("B", data),  # rclpy's uint8[]
    )
    np.testing.assert_array_equal(ros.point_cloud2_points(msg), XYZ.astype(np.float32))
    assert ros.request_from_point_cloud2(msg).frame_id == ""


def _cloud_msg(**changes):
    msg = {
        "height": 1,
        "width": 2,
        "fields": _fields(FLOAT32, 4, as_dict=True)[:3],
        "is_bigendian": False,
        "point_step": 12,
        "row_step": 24,
        "data": np.zeros(6, "<f4").tobytes(),
    }
    msg.update(changes)
    return msg


@pytest.mark.parametrize(
    ("changes", "field"),
    [
        ({"fields": _fields(FLOAT32, 4, as_dict=True)[:2]}, "PointCloud2.fields"),
        ({"row_step": 20}, "PointCloud2.row_step"),
        ({"data": b"\0" * 20}, "PointCloud2.data"),
        ({"point_step": 0}, "PointCloud2.point_step"),
        ({"point_step": 10, "row_step": 20}, "PointCloud2.fields[2].offset"),
        ({"width": 0, "row_step": 0}, "PointCloud2.width"),
        ({"height": -1}, "PointCloud2.height"),
        (
            {"fields": [*_fields(FLOAT32, 4, as_dict=True)[:2], {"name": "z", "offset": 8}]},
            "PointCloud2.fields[2].datatype",
        ),
        (
            {"fields": [*_fields(FLOAT32, 4, True)[:2], {"name": "z", "offset": 8, "datatype": 9}]},
            "PointCloud2.fields[2].datatype",
        ),
    ],
)
def test_bad_clouds_name_the_field(changes, field):
    msg = _cloud_msg(**changes)
    with pytest.raises(InvalidArgumentError) as err:
        ros.point_cloud2_points(msg)
    assert err.value.field == field


def test_missing_field_is_named():
    msg = _cloud_msg()
    del msg["point_step"]
    with pytest.raises(InvalidArgumentError) as err:
        ros.point_cloud2_points(msg)
    assert (err.value.field, err.value.problem) == ("PointCloud2.point_step", "is missing")


# A 2 x 3 depth image in millimetres (0: no depth), and its camera.
DEPTH_MM = np.array([[500, 0, 650], [700, 65535, 1]], dtype=np.uint16)
K = [525.0, 0.0, 319.5, 0.0, 526.0, 239.5, 0.0, 0.0, 1.0]
P = [520.0, 0.0, 320.0, 0.0, 0.0, 521.0, 240.0, 0.0, 0.0, 0.0, 1.0, 0.0]


def _image_bytes(img: np.ndarray, step: int) -> bytes:
    rows = [r.tobytes().ljust(step, b"\xab") for r in img]
    return b"".join(rows)


def _depth_dict(encoding="16UC1", big=False, step=8) -> dict:
    img = DEPTH_MM.astype(">u2" if big else "<u2")
    return {
        "header": {"frame_id": "camera_depth_optical_frame"},
        "height": 2,
        "width": 3,
        "encoding": encoding,
        "is_bigendian": int(big),
        "step": step,
        "data": _image_bytes(img, step),
    }


ROS1_INFO = {
    "height": 2,
    "width": 3,
    "distortion_model": "plumb_bob",
    "D": [0.0] * 5,
    "K": K,
    "P": P,
}
ROS2_INFO = NS(height=2, width=3, distortion_model="plumb_bob", d=[], k=np.array(K), p=np.array(P))


def test_a_16uc1_image_with_padded_rows_and_a_ros1_camera_info():
    cam = ros.depth_camera(_depth_dict(step=8), ROS1_INFO)  # 6 bytes a row, padded to 8
    assert cam.depth.dtype == np.uint16
    np.testing.assert_array_equal(cam.depth, DEPTH_MM)
    assert cam.depth_scale == 0.001
    assert cam.intrinsics == (525.0, 526.0, 319.5, 239.5)
    assert cam.camera_pose is None

    req = ros.request_from_depth_image(_depth_dict(step=8), ROS1_INFO, tabletop=True)
    assert req.frame_id == "camera_depth_optical_frame" and not req.HasField("cloud")
    (d,) = req.depth_images
    assert (d.depth.width, d.depth.height, d.depth.encoding) == (
        3,
        2,
        image_pb2.Image.ENCODING_UINT16,
    )
    assert d.depth.data == DEPTH_MM.astype("<u2").tobytes()
    assert d.depth_scale == pytest.approx(0.001)
    assert (d.intrinsics.fx, d.intrinsics.fy, d.intrinsics.cx, d.intrinsics.cy) == (
        525.0,
        526.0,
        319.5,
        239.5,
    )
    assert req.params.tabletop


def test_a_big_endian_mono16_image_and_a_ros2_camera_info_as_objects():
    msg = NS(**_depth_dict("mono16", big=True, step=6))
    cam = ros.depth_camera(msg, ROS2_INFO, depth_scale=0.0001)
    assert cam.depth.dtype == np.uint16 and cam.depth.dtype.isnative
    np.testing.assert_array_equal(cam.depth, DEPTH_MM)
    assert cam.depth_scale == 0.0001 and cam.intrinsics == (525.0, 526.0, 319.5, 239.5)
    req = ros.request_from_depth_image(msg, ROS2_INFO, depth_scale=0.0001)
    assert req.depth_images[0].depth.data == DEPTH_MM.astype("<u2").tobytes()


@pytest.mark.parametrize("big", [False, True])
def test_a_32fc1_image_in_metres(big):
    metres = np.array([[0.5, np.nan, 0.65], [0.0, 1.25, np.inf]], dtype=np.float32)
    msg = {
        "height": 2,
        "width": 3,
        "encoding": "32FC1",
        "is_bigendian": big,
        "step": 16,
        "data": _image_bytes(metres.astype(">f4" if big else "<f4"), 16),
    }
    cam = ros.depth_camera(msg, ROS2_INFO)
    assert cam.depth.dtype == np.float32 and cam.depth_scale is None
    np.testing.assert_array_equal(cam.depth, metres)  # NaN where NaN
    req = ros.request_from_depth_image(msg, ROS2_INFO)
    d = req.depth_images[0]
    assert d.depth.encoding == image_pb2.Image.ENCODING_FLOAT32 and not d.HasField("depth_scale")
    np.testing.assert_array_equal(np.frombuffer(d.depth.data, "<f4").reshape(2, 3), metres)
    with pytest.raises(InvalidArgumentError) as err:
        ros.depth_camera(msg, ROS2_INFO, depth_scale=0.001)
    assert err.value.field == "depth_scale"


def test_distortion_is_refused_unless_the_image_is_rectified():
    distorted1 = {**ROS1_INFO, "D": [0.1, -0.05, 0.0, 0.0, 0.0]}
    with pytest.raises(InvalidArgumentError) as err:
        ros.depth_camera(_depth_dict(), distorted1)
    assert err.value.field == "CameraInfo.D"
    assert "rectified=True" in err.value.problem and "plumb_bob" in err.value.problem
    distorted2 = NS(**{**vars(ROS2_INFO), "d": [0.0, 0.0, 0.0, 0.0, 0.02]})
    with pytest.raises(InvalidArgumentError) as err:
        ros.request_from_depth_image(_depth_dict(), distorted2)
    assert err.value.field == "CameraInfo.d"
    # A rectified image is projected with P, the rectified image's camera matrix.
    for info in (distorted1, distorted2):
        cam = ros.depth_camera(_depth_dict(), info, rectified=True)
        assert cam.intrinsics == (520.0, 521.0, 320.0, 240.0)
    no_p = {key: v for key, v in distorted1.items() if key != "P"}
    assert ros.depth_camera(_depth_dict(), no_p, rectified=True).intrinsics[:2] == (525.0, 526.0)


def test_bad_images_and_camera_infos_name_the_field():
    cases = [
        (_depth_dict("rgb8"), ROS1_INFO, "Image.encoding"),
        (_depth_dict("16UC2"), ROS1_INFO, "Image.encoding"),
        (_depth_dict(step=4), ROS1_INFO, "Image.step"),
        ({**_depth_dict(), "data": b"\0" * 10}, ROS1_INFO, "Image.data"),
        (_depth_dict(), {**ROS1_INFO, "width": 640, "height": 480}, "CameraInfo.width"),
        (_depth_dict(), {**ROS1_INFO, "K": K[:6]}, "CameraInfo.K"),
        (_depth_dict(), {"D": []}, "CameraInfo.k"),
        (_depth_dict(), {**ROS1_INFO, "K": [0.0] * 9}, "CameraInfo.K"),
    ]
    for image, info, field in cases:
        with pytest.raises(InvalidArgumentError) as err:
            ros.depth_camera(image, info)
        assert err.value.field == field, (field, err.value)


def test_a_mask_image_a_colour_image_and_a_transform_stamped():
    mask = np.array([[0, 255, 255], [0, 0, 255]], dtype=np.uint8)
    mask_msg = {
        "height": 2,
        "width": 3,
        "encoding": "mono8",
        "step": 4,
        "data": _image_bytes(mask, 4),
    }
    rgb = np.arange(18, dtype=np.uint8).reshape(2, 3, 3)
    bgr_msg = NS(
        height=2, width=3, encoding="bgr8", is_bigendian=0, step=9, data=rgb[:, :, ::-1].tobytes()
    )
    np.testing.assert_array_equal(ros.image_array(bgr_msg), rgb)
    tf = {
        "header": {"frame_id": "base"},
        "child_frame_id": "camera_depth_optical_frame",
        "transform": {
            "translation": {"x": 0.5, "y": 0.0, "z": 0.8},
            "rotation": {"x": 1.0, "y": 0.0, "z": 0.0, "w": 0.0},  # a half turn about x
        },
    }
    np.testing.assert_allclose(
        ros.transform_matrix(tf),
        [[1, 0, 0, 0.5], [0, -1, 0, 0], [0, 0, -1, 0.8], [0, 0, 0, 1]],
        atol=1e-12,
    )
    req = ros.request_from_depth_image(
        _depth_dict(), ROS1_INFO, camera_pose=tf, color=bgr_msg, mask=mask_msg
    )
    assert req.frame_id == "base"
    d = req.depth_images[0]
    assert (d.camera_pose.position.x, d.camera_pose.position.z) == (0.5, 0.8)
    assert d.camera_pose.orientation.x == pytest.approx(1.0)
    assert d.color.encoding == image_pb2.Image.ENCODING_RGB8 and d.color.data == rgb.tobytes()
    assert req.region.mask.depth_image_index == 0
    assert req.region.mask.mask.data == mask.tobytes()
    # A pose as a 4 x 4 matrix: the frame is the caller's to name.
    m = ros.transform_matrix(tf)
    req = ros.request_from_depth_image(_depth_dict(), ROS1_INFO, camera_pose=m, frame_id="base")
    assert req.frame_id == "base"
    with pytest.raises(InvalidArgumentError) as err:
        ros.transform_matrix({"translation": {"x": 0, "y": 0, "z": 0}})
    assert err.value.field == "camera_pose"


def test_an_organized_cloud_takes_a_mask_image():
    data = _cloud_bytes(XYZ, "<f4", 16, 48, extra=0)
    msg = NS(
        height=2, width=3, fields=_fields(FLOAT32, 4, False), point_step=16, row_step=48, data=data
    )
    mask = np.array([[1, 1, 0], [0, 0, 0]], dtype=np.uint8)
    mask_msg = NS(height=2, width=3, encoding="8UC1", step=3, data=mask.tobytes())
    req = ros.request_from_point_cloud2(msg, mask=mask_msg)
    assert req.region.mask.mask.data == mask.tobytes()
    assert not req.region.mask.HasField("depth_image_index")
