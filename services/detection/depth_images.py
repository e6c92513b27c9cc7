"""Depth images, masks and organized clouds: the image-shaped inputs of a detect request.

A depth image becomes one point per pixel (NaN where the pixel holds no depth), so that a
pixel's index in the fused cloud is its row-major index plus the points before it, and a mask
of the image's size selects those indices. The cloud is back-projected through a pinhole
model without lens distortion, then moved into the request's frame by the camera's pose.
PNG files are decoded with Pillow (the detection extra has it); raw images need numpy alone.
"""

from __future__ import annotations

import io
from dataclasses import dataclass

import numpy as np

from graspd.schema import wire
from graspd.schema.errors import InvalidArgumentError, ResourceExhaustedError
from graspd.schema.pinhole import DEFAULT_INTEGER_SCALE, camera_points
from graspd.schema.transforms import rotations_from_quaternions
from graspd.v1 import image_pb2

Encoding = image_pb2.Image
MEDIAN_DEPTH_RANGE_M = (0.1, 10.0)  # a depth scale placing the median outside is refused
MAX_FILE_PIXELS = 50_000_000  # masks and colour images too: 8K x 6K
UNIT_QUATERNION_TOLERANCE = 1e-3  # JSON users round; beyond this the pose is not rigid


@dataclass(frozen=True)
class DepthPoints:
    """One depth image's pixels as points in the request's frame (NaN where no depth)."""

    points: np.ndarray  # (H * W, 3) float64
    position: np.ndarray  # (3,) the camera's optical centre in the request's frame
    size: tuple[int, int]  # (height, width)


def decode_image(
    msg: image_pb2.Image, field: str, allowed: tuple[str, ...], max_pixels: int | None = None
) -> np.ndarray:
    """An (H, W) (or (H, W, 3) for RGB8 / colour PNG) array of an Image message whose kind is
    one of ``allowed`` ("uint8", "uint16", "float32", "rgb8")."""
    if msg.encoding in (Encoding.ENCODING_PNG, Encoding.ENCODING_TIFF):
        kind = "PNG" if msg.encoding == Encoding.ENCODING_PNG else "TIFF"
        arr = _decode_file(msg.data, field, kind, max_pixels)
        if (msg.width or msg.height) and (msg.height, msg.width) != arr.shape[:2]:
            raise InvalidArgumentError(
                f"{field}.width",
                f"is {msg.width} x {msg.height} but the {kind} is {arr.shape[1]} x {arr.shape[0]}",
            )
    elif msg.encoding in wire.RAW_IMAGE_DTYPES or msg.encoding == Encoding.ENCODING_RGB8:
        if msg.width == 0 or msg.height == 0:
            raise InvalidArgumentError(f"{field}.width", "width and height must both be > 0")
        channels = 3 if msg.encoding == Encoding.ENCODING_RGB8 else 1
        dtype = np.dtype("u1") if channels == 3 else wire.RAW_IMAGE_DTYPES[msg.encoding]
        want = msg.width * msg.height * channels * dtype.itemsize
        if len(msg.data) != want:
            raise InvalidArgumentError(
                f"{field}.data",
                f"holds {len(msg.data)} bytes; {msg.width} x {msg.height} "
                f"{Encoding.Encoding.Name(msg.encoding).removeprefix('ENCODING_')} needs {want}",
            )
        arr = np.frombuffer(msg.data, dtype=dtype).reshape(
            (msg.height, msg.width, 3) if channels == 3 else (msg.height, msg.width)
        )
    else:
        raise InvalidArgumentError(f"{field}.encoding", "is unspecified or unknown")
    kind = _kind(arr)
    if kind not in allowed:
        raise InvalidArgumentError(
            f"{field}.encoding", f"a {kind} image is not accepted here (accepted: {allowed})"
        )
    if max_pixels is not None and arr.shape[0] * arr.shape[1] > max_pixels:
        raise ResourceExhaustedError(
            f"{field}.data",
            f"{arr.shape[1]} x {arr.shape[0]} pixels exceed this server's limit of "
            f"{max_pixels} points",
        )
    return arr


def _kind(arr: np.ndarray) -> str:
    if arr.ndim == 3:
        return "rgb8"
    return {"u1": "uint8", "u2": "uint16", "f4": "float32"}[arr.dtype.str[1:]]


def _decode_file(
    data: bytes, field: str, kind: str = "PNG", max_pixels: int | None = None
) -> np.ndarray:
    """A PNG's or TIFF's pixels: uint16 for 16-bit grey, float32 for float grey (TIFF),
    uint8 for 8-bit grey, (H, W, 3) uint8 for colour."""
    from PIL import Image, UnidentifiedImageError

    signature = data.startswith(wire.PNG_SIGNATURE if kind == "PNG" else wire.TIFF_SIGNATURES)
    if not signature:
        raise InvalidArgumentError(f"{field}.data", f"is not a {kind} file (no {kind} signature)")
    limit = MAX_FILE_PIXELS if max_pixels is None else min(max_pixels, MAX_FILE_PIXELS)
    try:
        with Image.open(io.BytesIO(data)) as im:
            # The header is read first: a small file may claim a huge image.
            w, h = im.size
            if w * h > limit:
                raise ResourceExhaustedError(
                    f"{field}.data",
                    f"the {kind} is {w} x {h} pixels, more than the {limit} allowed",
                )
            im.load()
            mode = im.mode
            if mode in ("I;16", "I;16B", "I;16L"):
                return np.asarray(im, dtype=np.uint16)
            if mode == "F":
                return np.asarray(im, dtype=np.float32)
            if mode == "I":  # Pillow reads some 16-bit greys as 32-bit integers
                a = np.asarray(im)
                if a.size and (a.min() < 0 or a.max() > 65535):
                    raise InvalidArgumentError(f"{field}.data", f"{kind} values exceed 16 bits")
                return a.astype(np.uint16)
            if mode in ("L", "1", "P"):
                return np.asarray(im.convert("L"), dtype=np.uint8)
            if mode in ("RGB", "RGBA", "LA"):
                return np.asarray(im.convert("RGB"), dtype=np.uint8)
    except (
        UnidentifiedImageError,
        OSError,
        ValueError,
        SyntaxError,
        Image.DecompressionBombError,
    ) as exc:
        raise InvalidArgumentError(f"{field}.data", f"unreadable {kind}: {exc}") from None
    raise InvalidArgumentError(f"{field}.data", f"{kind} mode {mode!r} is not supported")


def camera_transform(msg, field: str) -> tuple[np.ndarray, np.ndarray]:
    """(R, t) of a DepthImage's camera_pose (identity when unset)."""
    if not msg.HasField("camera_pose"):
        return np.eye(3), np.zeros(3)
    pose = msg.camera_pose
    t = wire.from_vector3(pose.position)
    if not np.isfinite(t).all():
        raise InvalidArgumentError(f"{field}.camera_pose.position", "holds NaN or infinity")
    if not pose.HasField("orientation"):
        return np.eye(3), t
    q = wire.quaternion_from(pose.orientation)
    norm = float(np.linalg.norm(q)) if np.isfinite(q).all() else float("nan")
    if not abs(norm - 1.0) <= UNIT_QUATERNION_TOLERANCE:
        raise InvalidArgumentError(
            f"{field}.camera_pose.orientation",
            f"is not a unit quaternion (length {norm:.6g}): the camera pose must be a rigid "
            "transform",
        )
    return rotations_from_quaternions(q)[0], t


def depth_points(msg: image_pb2.DepthImage, field: str, max_pixels: int) -> DepthPoints:
    """Back-project one DepthImage into the request's frame, checking every field."""
    if not msg.HasField("depth"):
        raise InvalidArgumentError(f"{field}.depth", "is required")
    depth = decode_image(msg.depth, f"{field}.depth", ("uint16", "float32"), max_pixels)
    k = msg.intrinsics
    if not msg.HasField("intrinsics"):
        raise InvalidArgumentError(f"{field}.intrinsics", "is required (fx, fy, cx, cy)")
    for name in ("fx", "fy"):
        value = getattr(k, name)
        if not (np.isfinite(value) and value > 0):
            raise InvalidArgumentError(
                f"{field}.intrinsics.{name}",
                f"must be a positive focal length in pixels, got {value}",
            )
    for name in ("cx", "cy"):
        if not np.isfinite(getattr(k, name)):
            raise InvalidArgumentError(f"{field}.intrinsics.{name}", "must be finite")
    integer = depth.dtype.kind == "u"
    if msg.HasField("depth_scale"):
        scale = msg.depth_scale
        if not (np.isfinite(scale) and scale > 0):
            raise InvalidArgumentError(
                f"{field}.depth_scale", f"must be > 0 metres per stored unit, got {scale}"
            )
    else:
        scale = DEFAULT_INTEGER_SCALE if integer else 1.0
    z = depth.astype(np.float64) * scale
    valid = np.isfinite(z) & (z > 0)
    if not valid.any():
        raise InvalidArgumentError(
            f"{field}.depth.data",
            "holds no valid depth: every pixel is 0, negative, NaN or infinite",
        )
    median = float(np.median(z[valid]))
    lo, hi = MEDIAN_DEPTH_RANGE_M
    if not lo <= median <= hi:
        raise InvalidArgumentError(
            f"{field}.depth_scale",
            f"a scale of {scale:g} m per unit puts the median depth at {median:.4g} m, outside "
            f"{lo:g}-{hi:g} m: 16-bit millimetres need 0.001, float metres 1",
        )
    h, w = depth.shape
    cam = camera_points(np.where(valid, z, np.nan), k.fx, k.fy, k.cx, k.cy)
    r, t = camera_transform(msg, field)
    if msg.HasField("color"):
        color = decode_image(msg.color, f"{field}.color", ("rgb8", "uint8"))
        if color.shape[:2] != (h, w):
            raise InvalidArgumentError(
                f"{field}.color",
                f"is {color.shape[1]} x {color.shape[0]} but the depth image is {w} x {h}",
            )
    return DepthPoints(cam @ r.T + t, t, (h, w))


def mask_pixels(msg: image_pb2.Image, field: str, size: tuple[int, int], target: str) -> np.ndarray:
    """Row-major indices of a mask's nonzero pixels, checked against its target's size."""
    mask = decode_image(msg, field, ("uint8",))
    if mask.shape != size:
        raise InvalidArgumentError(
            field,
            f"is {mask.shape[1]} x {mask.shape[0]} but {target} is {size[1]} x {size[0]}",
        )
    idx = np.flatnonzero(mask.reshape(-1))
    if len(idx) == 0:
        raise InvalidArgumentError(field, "selects no pixel (every value is 0)")
    return idx
