"""numpy <-> protobuf for the graspd.v1 messages, shared by the SDK and the services so that a
field is encoded and decoded in one place.

Point clouds are packed little-endian records (PointCloud.fields / point_stride_bytes), decoded
with one np.frombuffer; grasps are small and go field by field.
"""

from __future__ import annotations

from collections.abc import Iterable, Sequence

import numpy as np

from graspd.schema.errors import InvalidArgumentError
from graspd.v1 import geometry_pb2, grasp_pb2, image_pb2, planning_pb2, point_cloud_pb2

DataType = point_cloud_pb2.PointField.DataType
_NUMPY_OF = {
    DataType.DATA_TYPE_FLOAT32: np.dtype("<f4"),
    DataType.DATA_TYPE_FLOAT64: np.dtype("<f8"),
    DataType.DATA_TYPE_UINT8: np.dtype("u1"),
    DataType.DATA_TYPE_UINT16: np.dtype("<u2"),
    DataType.DATA_TYPE_UINT32: np.dtype("<u4"),
    DataType.DATA_TYPE_INT32: np.dtype("<i4"),
}
_DATATYPE_OF = {v: k for k, v in _NUMPY_OF.items()}
XYZ = ("x", "y", "z")
NORMALS = ("normal_x", "normal_y", "normal_z")


def vector3(v: Sequence[float]) -> geometry_pb2.Vector3:
    return geometry_pb2.Vector3(x=float(v[0]), y=float(v[1]), z=float(v[2]))


def from_vector3(m: geometry_pb2.Vector3) -> np.ndarray:
    return np.array([m.x, m.y, m.z], dtype=np.float64)


def vectors_from(msgs: Iterable[geometry_pb2.Vector3]) -> np.ndarray:
    return np.array([[m.x, m.y, m.z] for m in msgs], dtype=np.float64).reshape(-1, 3)


def pose(position: Sequence[float], quaternion_xyzw: Sequence[float]) -> geometry_pb2.Pose:
    q = quaternion_xyzw
    return geometry_pb2.Pose(
        position=vector3(position),
        orientation=geometry_pb2.Quaternion(
            x=float(q[0]), y=float(q[1]), z=float(q[2]), w=float(q[3])
        ),
    )


def quaternion_from(m: geometry_pb2.Quaternion) -> np.ndarray:
    return np.array([m.x, m.y, m.z, m.w], dtype=np.float64)


def grasp_messages(
    positions: np.ndarray,
    quaternions_xyzw: np.ndarray,
    widths: np.ndarray,
    scores: np.ndarray,
    sample_points: np.ndarray | None = None,
) -> list[grasp_pb2.Grasp]:
    """Grasp messages for N grasps given as arrays (positions and sample points (N, 3),
    quaternions (N, 4) x, y, z, w)."""
    out = []
    for i in range(len(positions)):
        g = grasp_pb2.Grasp(
            pose=pose(positions[i], quaternions_xyzw[i]),
            width_m=float(widths[i]),
            score=float(scores[i]),
        )
        if sample_points is not None:
            g.sample_point.CopyFrom(vector3(sample_points[i]))
        out.append(g)
    return out


def encode_point_cloud(
    points: np.ndarray,
    normals: np.ndarray | None = None,
    camera_index: np.ndarray | None = None,
    frame_id: str = "",
    dtype: str = "float32",
) -> point_cloud_pb2.PointCloud:
    """Pack (N, 3) points (+ optional (N, 3) normals and (N,) camera indices). An (H, W, 3)
    array is an organized cloud: it keeps its width and height (NaN rows where the sensor saw
    nothing), so that a mask of that size applies to it."""
    pts = np.asarray(points, dtype=np.float64)
    height = width = 0
    if pts.ndim == 3 and pts.shape[2] == 3:
        height, width = pts.shape[:2]
        pts = pts.reshape(-1, 3)
        for name, arr in (("normals", normals), ("camera_index", camera_index)):
            if arr is not None:
                shape = np.shape(arr)
                if shape[:2] == (height, width):
                    arr = np.reshape(arr, (height * width, *shape[2:]))
                if name == "normals":
                    normals = arr
                else:
                    camera_index = arr
    if pts.ndim != 2 or pts.shape[1] != 3:
        raise InvalidArgumentError(
            "points", f"must have shape (N, 3) or (H, W, 3), got {pts.shape}"
        )
    n = len(pts)
    ftype = np.dtype("<f4") if dtype == "float32" else np.dtype("<f8")
    names: list[str] = list(XYZ)
    formats: list[np.dtype] = [ftype] * 3
    columns: list[np.ndarray] = [pts[:, 0], pts[:, 1], pts[:, 2]]
    if normals is not None:
        nrm = np.asarray(normals, dtype=np.float64)
        if nrm.shape != (n, 3):
            raise InvalidArgumentError("normals", f"must have shape ({n}, 3), got {nrm.shape}")
        names += NORMALS
        formats += [ftype] * 3
        columns += [nrm[:, 0], nrm[:, 1], nrm[:, 2]]
    if camera_index is not None:
        idx = np.asarray(camera_index)
        if idx.shape != (n,):
            raise InvalidArgumentError("camera_index", f"must have shape ({n},), got {idx.shape}")
        if n and (idx.min() < 0 or not np.issubdtype(idx.dtype, np.integer)):
            raise InvalidArgumentError("camera_index", "must hold non-negative integers")
        names.append("camera_index")
        formats.append(np.dtype("u1") if (n == 0 or idx.max() < 256) else np.dtype("<u4"))
        columns.append(idx)
    record = np.dtype({"names": names, "formats": formats})
    packed = np.empty(n, dtype=record)
    for name, col in zip(names, columns, strict=True):
        packed[name] = col
    return point_cloud_pb2.PointCloud(
        frame_id=frame_id,
        point_count=n,
        point_stride_bytes=record.itemsize,
        fields=[
            point_cloud_pb2.PointField(
                name=name,
                offset_bytes=record.fields[name][1],
                data_type=_DATATYPE_OF[record.fields[name][0]],
            )
            for name in names
        ],
        data=packed.tobytes(),
        width=width,
        height=height,
    )


def decode_point_cloud(
    msg: point_cloud_pb2.PointCloud, field: str = "cloud", max_points: int | None = None
) -> dict[str, np.ndarray]:
    """Columns by name (float64 for x/y/z/normals, int64 for camera_index; "image_size": the
    (height, width) of an organized cloud).

    Checks what a reader must check before trusting the bytes and names the field at fault:
    the length against point_count and stride, every field inside the stride, x/y/z present.
    """
    from graspd.schema.errors import ResourceExhaustedError

    fields = {}
    for i, f in enumerate(msg.fields):
        if f.data_type not in _NUMPY_OF:
            raise InvalidArgumentError(
                f"{field}.fields[{i}].data_type", "is unspecified or unknown"
            )
        if f.name in fields:
            raise InvalidArgumentError(f"{field}.fields[{i}].name", f"{f.name!r} appears twice")
        fields[f.name] = (i, f.offset_bytes, _NUMPY_OF[f.data_type])
    for name in XYZ:
        if name not in fields:
            raise InvalidArgumentError(f"{field}.fields", f"has no {name!r} field")
        if fields[name][2].kind != "f":
            raise InvalidArgumentError(
                f"{field}.fields[{fields[name][0]}].data_type",
                f"{name!r} must be float32 or float64",
            )
    packed_size = max(off + dt.itemsize for _, off, dt in fields.values())
    stride = msg.point_stride_bytes or packed_size
    for name, (i, off, dt) in fields.items():
        if off + dt.itemsize > stride:
            raise InvalidArgumentError(
                f"{field}.fields[{i}].offset_bytes",
                f"field {name!r} ends at byte {off + dt.itemsize}, past the stride of {stride}",
            )
    size = len(msg.data)
    if size % stride:
        raise InvalidArgumentError(
            f"{field}.data", f"length {size} is not a multiple of the point stride ({stride} bytes)"
        )
    count = size // stride
    if msg.point_count and msg.point_count != count:
        raise InvalidArgumentError(
            f"{field}.point_count",
            f"is {msg.point_count} but data holds {count} points of {stride} bytes",
        )
    if count == 0:
        raise InvalidArgumentError(f"{field}.data", "holds no points")
    if (msg.width or msg.height) and msg.width * msg.height != count:
        raise InvalidArgumentError(
            f"{field}.width",
            f"width x height is {msg.width} x {msg.height} = {msg.width * msg.height}, but "
            f"the cloud holds {count} points (both 0 for an unorganized cloud)",
        )
    if max_points is not None and count > max_points:
        raise ResourceExhaustedError(
            f"{field}.point_count", f"{count} points exceed this server's limit of {max_points}"
        )
    record = np.dtype(
        {
            "names": list(fields),
            "formats": [dt for _, _, dt in fields.values()],
            "offsets": [off for _, off, _ in fields.values()],
            "itemsize": stride,
        }
    )
    arr = np.frombuffer(msg.data, dtype=record, count=count)
    out: dict[str, np.ndarray] = {
        "points": np.stack([arr[n].astype(np.float64) for n in XYZ], axis=1)
    }
    if all(n in fields for n in NORMALS):
        out["normals"] = np.stack([arr[n].astype(np.float64) for n in NORMALS], axis=1)
    if "camera_index" in fields:
        i, _, dt = fields["camera_index"]
        col = arr["camera_index"]
        if dt.kind == "f":
            raise InvalidArgumentError(
                f"{field}.fields[{i}].data_type", "'camera_index' must be an integer type"
            )
        out["camera_index"] = col.astype(np.int64)
    if msg.width:
        out["image_size"] = np.array([msg.height, msg.width], dtype=np.int64)
    return out


PNG_SIGNATURE = b"\x89PNG\r\n\x1a\n"
TIFF_SIGNATURES = (b"II*\x00", b"MM\x00*")  # little- and big-endian TIFF
_IMAGE_ENCODING_OF = {
    np.dtype("u1"): image_pb2.Image.ENCODING_UINT8,
    np.dtype("<u2"): image_pb2.Image.ENCODING_UINT16,
    np.dtype("<f4"): image_pb2.Image.ENCODING_FLOAT32,
}
RAW_IMAGE_DTYPES = {v: k for k, v in _IMAGE_ENCODING_OF.items()}


def encode_image(image: np.ndarray | bytes, field: str = "image") -> image_pb2.Image:
    """An Image message for an (H, W) uint8 / uint16 / float array (float goes as float32), an
    (H, W, 3) uint8 colour image, a boolean mask (as uint8) or the bytes of a PNG or TIFF
    file (sent as they are; the server decodes them)."""
    if isinstance(image, (bytes, bytearray, memoryview)):
        data = bytes(image)
        if data.startswith(PNG_SIGNATURE):
            return image_pb2.Image(encoding=image_pb2.Image.ENCODING_PNG, data=data)
        if data.startswith(TIFF_SIGNATURES):
            return image_pb2.Image(encoding=image_pb2.Image.ENCODING_TIFF, data=data)
        raise InvalidArgumentError(field, "bytes given are neither a PNG nor a TIFF file")
    a = np.asarray(image)
    if a.dtype == bool:
        a = a.astype(np.uint8)
    if a.ndim == 3 and a.shape[2] == 3 and a.dtype == np.uint8:
        h, w = a.shape[:2]
        return image_pb2.Image(
            width=w, height=h, encoding=image_pb2.Image.ENCODING_RGB8, data=a.tobytes()
        )
    if a.ndim != 2:
        raise InvalidArgumentError(field, f"must be an (H, W) image, got shape {a.shape}")
    if a.dtype.kind == "f":
        a = a.astype("<f4")
    elif a.dtype.kind in "ui" and a.dtype.itemsize <= 2:
        if a.size and (a.min() < 0):
            raise InvalidArgumentError(field, "holds negative values")
        a = a.astype("u1" if a.dtype.itemsize == 1 else "<u2")
    else:
        raise InvalidArgumentError(field, f"must hold uint8, uint16 or float values, got {a.dtype}")
    h, w = a.shape
    return image_pb2.Image(
        width=w,
        height=h,
        encoding=_IMAGE_ENCODING_OF[a.dtype],
        data=np.ascontiguousarray(a).tobytes(),
    )


def pose_from_matrix(matrix: object, field: str = "camera_pose") -> geometry_pb2.Pose:
    """A Pose for a 4 x 4 rigid transform; refused, naming ``field``, when it is not one (a
    rotation block that is not orthonormal with determinant +1 within 1e-4, or a last row
    other than 0 0 0 1)."""
    t = np.asarray(matrix, dtype=np.float64)
    if t.shape != (4, 4):
        raise InvalidArgumentError(field, f"must be a 4 x 4 matrix, got shape {t.shape}")
    if not np.isfinite(t).all():
        raise InvalidArgumentError(field, "holds NaN or infinite values")
    r = t[:3, :3]
    if (
        not np.allclose(t[3], [0, 0, 0, 1], atol=1e-9)
        or not np.allclose(r.T @ r, np.eye(3), atol=1e-4)
        or np.linalg.det(r) < 0
    ):
        raise InvalidArgumentError(
            field,
            "is not a rigid transform (the rotation block must be orthonormal with "
            "determinant +1 and the last row 0 0 0 1)",
        )
    from graspd.schema.transforms import quaternions_from_rotations

    return pose(t[:3, 3], quaternions_from_rotations(r)[0])


def prune_reason_name(value: int) -> str:
    """A PruneReason as the records and the viewer name it: lower case, no prefix
    ("gripper_collision"; "unspecified" for a planned grasp)."""
    return planning_pb2.PruneReason.Name(value).removeprefix("PRUNE_REASON_").lower()
