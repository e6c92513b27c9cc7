"""ROS messages in, detect requests out, without ROS: sensor_msgs/PointCloud2, and
sensor_msgs/Image with its sensor_msgs/CameraInfo, given as dicts or as any objects with the
messages' fields (what rospy, rclpy and the rosbags library hand out).

    from graspd import ros
    req = ros.request_from_point_cloud2(cloud_msg, num_samples=300)
    req = ros.request_from_depth_image(depth_msg, info_msg, mask=ros.image_array(mask_msg))
    resp = DetectionClient("127.0.0.1:50051").detect_request(req)

Both the ROS 1 (``K``, ``D``, ``P``) and ROS 2 (``k``, ``d``, ``p``) spellings of CameraInfo
are read. Bad messages raise InvalidArgumentError naming the message and field
(``PointCloud2.row_step``, ``Image.encoding``, ``CameraInfo.d``). docs/frames.md describes them.
"""

from __future__ import annotations

import array
from collections.abc import Mapping, Sequence
from typing import Any

import numpy as np

from graspd.client import DepthCamera, build_detect_request
from graspd.schema.errors import InvalidArgumentError
from graspd.schema.transforms import rotations_from_quaternions
from graspd.v1 import detection_pb2

__all__ = [
    "depth_camera",
    "image_array",
    "point_cloud2_points",
    "request_from_depth_image",
    "request_from_point_cloud2",
    "transform_matrix",
]

# sensor_msgs/PointField datatypes.
POINT_FIELD_TYPES = {1: "i1", 2: "u1", 3: "i2", 4: "u2", 5: "i4", 6: "u4", 7: "f4", 8: "f8"}
# sensor_msgs/Image encodings read here: (numpy type, channels).
IMAGE_ENCODINGS = {
    "16UC1": ("u2", 1),
    "mono16": ("u2", 1),
    "32FC1": ("f4", 1),
    "mono8": ("u1", 1),
    "8UC1": ("u1", 1),
    "rgb8": ("u1", 3),
    "bgr8": ("u1", 3),
}
DEPTH_ENCODINGS = ("16UC1", "mono16", "32FC1")
MILLIMETRES = 0.001  # metres per unit of a 16UC1 / mono16 depth image (REP 118)


def _get(msg: Any, name: str, where: str, *spellings: str) -> Any:
    """Field ``name`` (or one of its other ``spellings``) of a dict or an object."""
    for key in (name, *spellings):
        if isinstance(msg, Mapping):
            if key in msg:
                return msg[key]
        elif hasattr(msg, key):
            return getattr(msg, key)
    raise InvalidArgumentError(f"{where}.{name}", "is missing")


def _opt(msg: Any, name: str, default: Any, *spellings: str) -> Any:
    try:
        return _get(msg, name, "", *spellings)
    except InvalidArgumentError:
        return default


def _int(msg: Any, name: str, where: str) -> int:
    value = _get(msg, name, where)
    try:
        out = int(value)
    except (TypeError, ValueError):
        raise InvalidArgumentError(
            f"{where}.{name}", f"must be an integer, got {value!r}"
        ) from None
    if out < 0:
        raise InvalidArgumentError(f"{where}.{name}", f"must not be negative, got {out}")
    return out


def _bytes(data: Any, field: str) -> np.ndarray:
    """A message's uint8[] (bytes, bytearray, memoryview, array.array, a numpy array or a list
    of ints) as a flat uint8 array."""
    if isinstance(data, np.ndarray):
        return np.ascontiguousarray(data).reshape(-1).view(np.uint8)
    if isinstance(data, (bytes, bytearray, memoryview, array.array)):
        return np.frombuffer(data, dtype=np.uint8)
    try:
        return np.asarray(bytes(data), dtype=np.uint8)
    except (TypeError, ValueError):
        raise InvalidArgumentError(field, f"must be bytes, got {type(data).__name__}") from None


def frame_id(msg: Any) -> str:
    """``msg.header.frame_id``, or "" when the message has no header."""
    header = _opt(msg, "header", None)
    return "" if header is None else str(_opt(header, "frame_id", ""))


def _rows(data: np.ndarray, height: int, step: int, row_bytes: int, step_field: str) -> np.ndarray:
    """(height, row_bytes) bytes: each row's payload, the padding up to ``step`` dropped."""
    where = step_field.split(".")[0]
    if step < row_bytes:
        raise InvalidArgumentError(
            step_field, f"is {step} bytes, less than a row of {row_bytes} bytes"
        )
    need = (height - 1) * step + row_bytes if height else 0
    if len(data) < need:
        raise InvalidArgumentError(
            f"{where}.data", f"holds {len(data)} bytes, {need} needed for {height} rows"
        )
    if len(data) < height * step:  # the last row's padding left out
        data = np.concatenate([data, np.zeros(height * step - len(data), np.uint8)])
    return data[: height * step].reshape(height, step)[:, :row_bytes]


def point_cloud2_points(msg: Any) -> np.ndarray:
    """The x, y, z of a sensor_msgs/PointCloud2 as float64: (height, width, 3) for an organized
    cloud (height > 1), else (width, 3). Points the sensor missed (NaN) stay NaN rows, so the
    indices and an organized cloud's pixels keep their meaning; other fields (rgb, intensity,
    ...) are ignored."""
    w = "PointCloud2"
    height, width = _int(msg, "height", w), _int(msg, "width", w)
    point_step, row_step = _int(msg, "point_step", w), _int(msg, "row_step", w)
    big = bool(_opt(msg, "is_bigendian", False))
    if point_step == 0:
        raise InvalidArgumentError(f"{w}.point_step", "must be positive")
    if height * width == 0:
        raise InvalidArgumentError(f"{w}.width", f"the cloud is {width} x {height}: no points")
    found: dict[str, tuple[int, np.dtype]] = {}
    for i, f in enumerate(_get(msg, "fields", w)):
        name = str(_get(f, "name", f"{w}.fields[{i}]"))
        if name not in ("x", "y", "z"):
            continue
        datatype = _int(f, "datatype", f"{w}.fields[{i}]")
        if datatype not in POINT_FIELD_TYPES:
            raise InvalidArgumentError(
                f"{w}.fields[{i}].datatype", f"is {datatype}, not one of PointField's 1-8"
            )
        dt = np.dtype(POINT_FIELD_TYPES[datatype]).newbyteorder(">" if big else "<")
        offset = _int(f, "offset", f"{w}.fields[{i}]")
        if offset + dt.itemsize > point_step:
            raise InvalidArgumentError(
                f"{w}.fields[{i}].offset",
                f"field {name!r} ends at byte {offset + dt.itemsize}, past the point_step of "
                f"{point_step}",
            )
        found[name] = (offset, dt)
    for name in ("x", "y", "z"):
        if name not in found:
            raise InvalidArgumentError(f"{w}.fields", f"has no {name!r} field")
    record = np.dtype(
        {
            "names": ["x", "y", "z"],
            "formats": [found[n][1] for n in "xyz"],
            "offsets": [found[n][0] for n in "xyz"],
            "itemsize": point_step,
        }
    )
    data = _bytes(_get(msg, "data", w), f"{w}.data")
    rows = _rows(data, height, row_step, width * point_step, f"{w}.row_step")
    arr = np.ascontiguousarray(rows).view(record).reshape(height, width)
    pts = np.stack([arr[n].astype(np.float64) for n in "xyz"], axis=-1)
    return pts if height > 1 else pts.reshape(-1, 3)


def image_array(msg: Any) -> np.ndarray:
    """The pixels of a sensor_msgs/Image: (H, W) for 16UC1 / mono16 (uint16), 32FC1 (float32),
    mono8 / 8UC1 (uint8: a mask), (H, W, 3) uint8 red-green-blue for rgb8 and bgr8; native byte
    order whatever ``is_bigendian`` said, the padding of ``step`` dropped."""
    w = "Image"
    encoding = str(_get(msg, "encoding", w))
    if encoding not in IMAGE_ENCODINGS:
        raise InvalidArgumentError(
            f"{w}.encoding", f"is {encoding!r}; read here: {', '.join(IMAGE_ENCODINGS)}"
        )
    kind, channels = IMAGE_ENCODINGS[encoding]
    height, width, step = _int(msg, "height", w), _int(msg, "width", w), _int(msg, "step", w)
    if height == 0 or width == 0:
        raise InvalidArgumentError(f"{w}.width", f"the image is {width} x {height} pixels")
    dt = np.dtype(kind).newbyteorder(">" if bool(_opt(msg, "is_bigendian", False)) else "<")
    data = _bytes(_get(msg, "data", w), f"{w}.data")
    rows = _rows(data, height, step, width * channels * dt.itemsize, f"{w}.step")
    img = np.ascontiguousarray(rows).view(dt).reshape(height, width, channels)
    img = img.astype(dt.newbyteorder("="))
    if encoding == "bgr8":
        img = img[:, :, ::-1]
    return np.ascontiguousarray(img[:, :, 0] if channels == 1 else img)


def _spelling(msg: Any, *keys: str) -> str | None:
    """The first of ``keys`` that ``msg`` (a dict or an object) has."""
    for key in keys:
        if (key in msg) if isinstance(msg, Mapping) else hasattr(msg, key):
            return key
    return None


def _camera_info_values(info: Any, name: str, size: int) -> tuple[np.ndarray, str]:
    """CameraInfo's ``name`` in its ROS 2 (k) or ROS 1 (K) spelling, and the spelling found."""
    key = _spelling(info, name, name.upper())
    if key is None:
        raise InvalidArgumentError(f"CameraInfo.{name}", f"is missing ({name.upper()} in ROS 1)")
    values = np.asarray(list(_get(info, key, "CameraInfo")), dtype=np.float64)
    if values.shape != (size,):
        raise InvalidArgumentError(
            f"CameraInfo.{key}", f"must hold {size} values, got {values.size}"
        )
    return values, key


def depth_camera(
    image: Any,
    camera_info: Any,
    *,
    camera_pose: Any = None,
    depth_scale: float | None = None,
    rectified: bool = False,
    color: Any = None,
) -> DepthCamera:
    """The DepthCamera of a depth sensor_msgs/Image (16UC1 or mono16: millimetres, unless
    ``depth_scale`` says other metres per unit; 32FC1: metres) and its sensor_msgs/CameraInfo.

    The intrinsics are K's fx, fy, cx, cy. graspd's camera model has no lens distortion, so a
    CameraInfo whose D holds a non-zero coefficient is refused, unless ``rectified`` says the
    image has been rectified already (an image_rect topic, or a driver that registers depth
    to an undistorted image): then the intrinsics are P's, the matrix of the rectified image,
    as ROS's image_geometry uses them (K's if P is missing or zero). ``camera_pose``:
    T_frame_camera as a 4 x 4 matrix or a geometry_msgs Transform(Stamped) / Pose(Stamped)
    (see transform_matrix); ``color``: an rgb8 / bgr8 Image or an (H, W, 3) uint8 array, kept
    for viewing."""
    encoding = str(_get(image, "encoding", "Image"))
    if encoding not in DEPTH_ENCODINGS:
        raise InvalidArgumentError(
            "Image.encoding", f"is {encoding!r}; a depth image must be {', '.join(DEPTH_ENCODINGS)}"
        )
    depth = image_array(image)
    h, w = depth.shape
    info_h, info_w = _opt(camera_info, "height", 0), _opt(camera_info, "width", 0)
    if (info_h or info_w) and (int(info_h), int(info_w)) != (h, w):
        raise InvalidArgumentError(
            "CameraInfo.width",
            f"the camera info is for {info_w} x {info_h} images, the depth image is {w} x {h}",
        )
    k, k_name = _camera_info_values(camera_info, "k", 9)
    d_name = _spelling(camera_info, "d", "D") or "d"
    d = np.asarray(list(_opt(camera_info, d_name, [])), dtype=np.float64)
    fx, fy, cx, cy = k[[0, 4, 2, 5]]
    if rectified:
        # P, the rectified image's camera matrix; K where a CameraInfo has no P (or zeros).
        has_p = _spelling(camera_info, "p", "P") is not None
        p = _camera_info_values(camera_info, "p", 12)[0] if has_p else np.zeros(12)
        if p[0] > 0 and p[5] > 0:
            fx, fy, cx, cy = p[[0, 5, 2, 6]]
    elif np.any(d != 0):
        model = _opt(camera_info, "distortion_model", "")
        raise InvalidArgumentError(
            f"CameraInfo.{d_name}",
            f"holds non-zero {model or 'lens'} distortion coefficients {d.tolist()}; graspd's "
            "camera has none: rectify the depth image (image_proc) and pass rectified=True, or "
            "pass rectified=True if this image is rectified already",
        )
    if not (fx > 0 and fy > 0):
        raise InvalidArgumentError(
            f"CameraInfo.{k_name}", f"fx and fy must be positive, got {fx} and {fy}"
        )
    if encoding in ("16UC1", "mono16"):
        scale = MILLIMETRES if depth_scale is None else float(depth_scale)
    else:
        if depth_scale is not None:
            raise InvalidArgumentError("depth_scale", "a 32FC1 depth image is in metres already")
        scale = None
    pose = None if camera_pose is None else transform_matrix(camera_pose)
    if color is not None and not isinstance(color, np.ndarray):
        color = image_array(color)
    intrinsics = (float(fx), float(fy), float(cx), float(cy))
    return DepthCamera(depth, intrinsics, scale, pose, color)


def transform_matrix(msg: Any) -> np.ndarray:
    """A 4 x 4 matrix for a geometry_msgs Transform (translation, rotation), TransformStamped
    (.transform), Pose (position, orientation) or PoseStamped (.pose), as dicts or objects; a
    4 x 4 array is returned as it is. The quaternion is normalized."""
    if isinstance(msg, np.ndarray) or (isinstance(msg, Sequence) and not isinstance(msg, str)):
        return np.asarray(msg, dtype=np.float64)
    for inner in ("transform", "pose"):
        nested = _opt(msg, inner, None)
        if nested is not None:
            return transform_matrix(nested)
    where = "camera_pose"
    t = _opt(msg, "translation", None, "position")
    q = _opt(msg, "rotation", None, "orientation")
    if t is None or q is None:
        raise InvalidArgumentError(
            where, "must be a 4 x 4 matrix or a Transform / Pose (translation and rotation)"
        )
    xyz = np.array([float(_get(t, c, f"{where}.translation")) for c in "xyz"])
    quat = np.array([float(_get(q, c, f"{where}.rotation")) for c in "xyzw"])
    if not np.isfinite(quat).all() or np.linalg.norm(quat) < 1e-9:
        raise InvalidArgumentError(f"{where}.rotation", f"is not a rotation: {quat.tolist()}")
    m = np.eye(4)
    m[:3, :3] = rotations_from_quaternions(quat)[0]
    m[:3, 3] = xyz
    return m


def _frame_of_pose(camera_pose: Any) -> str:
    """The parent frame a TransformStamped / PoseStamped names, or ""."""
    if camera_pose is None or isinstance(camera_pose, (np.ndarray, list, tuple)):
        return ""
    return frame_id(camera_pose)


def _mask_option(options: dict[str, Any]) -> None:
    """A ``mask`` given as a sensor_msgs/Image (mono8, 8UC1, ...) becomes its pixels."""
    mask = options.get("mask")
    if mask is not None and not isinstance(mask, (np.ndarray, bytes, bytearray, memoryview)):
        options["mask"] = image_array(mask)


def request_from_point_cloud2(
    msg: Any, viewpoints: Any = None, **options: Any
) -> detection_pb2.DetectGraspsRequest:
    """A DetectGraspsRequest for a sensor_msgs/PointCloud2 in the frame its header names (the
    camera at the frame's origin unless ``viewpoints`` say where it was); ``options`` as in
    graspd.client.build_detect_request (``mask``, an array or a mono8 Image, applies to an
    organized cloud)."""
    options.setdefault("frame_id", frame_id(msg))
    _mask_option(options)
    return build_detect_request(point_cloud2_points(msg), viewpoints, **options)


def request_from_depth_image(
    image: Any,
    camera_info: Any,
    *,
    camera_pose: Any = None,
    depth_scale: float | None = None,
    rectified: bool = False,
    color: Any = None,
    **options: Any,
) -> detection_pb2.DetectGraspsRequest:
    """A DetectGraspsRequest for one depth sensor_msgs/Image and its CameraInfo (see
    depth_camera). The grasps come back in the camera's optical frame (the image's
    header.frame_id), or in the frame ``camera_pose`` is given in (a TransformStamped's
    header.frame_id; pass ``frame_id=`` with a matrix). A ``mask`` (an array or a mono8
    Image) applies to this image."""
    cam = depth_camera(
        image,
        camera_info,
        camera_pose=camera_pose,
        depth_scale=depth_scale,
        rectified=rectified,
        color=color,
    )
    options.setdefault(
        "frame_id", frame_id(image) if camera_pose is None else _frame_of_pose(camera_pose)
    )
    if options.get("mask") is not None:
        _mask_option(options)
        options.setdefault("mask_camera", 0)
    return build_detect_request(None, depth_images=[cam], **options)
