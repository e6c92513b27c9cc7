"""Files straight over HTTP: POST /v1/grasps:detect also takes a point-cloud file or a depth
PNG or TIFF as the request body, the options as query parameters, so that

    curl --data-binary @scan.pcd -H 'content-type: application/x-pcd' \\
        'http://127.0.0.1:8051/v1/grasps:detect?num_samples=100&sample_above_plane_m=0.01'

works without packing points into protobuf's JSON mapping.

Bodies (services/common/server.py's BodyFormat; the body size limit applies as to any body):

- application/x-pcd, application/x-ply, application/x-npy, text/plain (XYZ), or
  application/octet-stream (with ?format=pcd|ply|npy|xyz, else sniffed; so is the
  application/x-www-form-urlencoded that curl's --data-binary sends without -H): a cloud,
  read by graspd.schema.cloud_files (an organized PCD or (H, W, 3) NPY keeps its size; an
  (H, W) NPY is a depth image and needs fx, fy, cx, cy);
- image/png, image/tiff: a depth image, with ?fx=&fy=&cx=&cy= and optionally depth_scale and
  camera_pose;
- multipart/form-data: a ``file`` part (as above, its type from the part's content type or
  file name), optionally a ``request`` part (a DetectGraspsRequest in protobuf's JSON mapping
  holding the options), a ``mask`` part (PNG or NPY) and a ``color`` part (PNG).

Every option of graspd.schema.request_options is a query parameter by its snake_case name;
besides them: format, viewpoint (x,y,z; repeatable), fx, fy, cx, cy, depth_scale and
camera_pose (16 numbers, row-major). An unknown parameter or a bad value is a 400 naming it.
"""

from __future__ import annotations

from collections.abc import Mapping

import numpy as np
from google.protobuf import json_format

from graspd.schema import wire
from graspd.schema.cloud_files import FORMATS, detect_format, is_depth_array, load_npy, read_cloud
from graspd.schema.errors import InvalidArgumentError
from graspd.schema.request_options import OPTIONS, apply_query, mask_from_bytes, parse_floats
from graspd.v1 import detection_pb2, image_pb2, point_cloud_pb2
from services.common.server import BodyFormat

CLOUD_TYPES = {
    "application/x-pcd": "pcd",
    "application/x-ply": "ply",
    "application/x-npy": "npy",
    "text/plain": "xyz",
    "application/octet-stream": None,  # ?format= or sniffed
}
PNG = "image/png"
TIFF = "image/tiff"
MULTIPART = "multipart/form-data"
# What `curl --data-binary @scan.pcd` sends without -H: sniffed as octet-stream is.
CURL_DEFAULT = "application/x-www-form-urlencoded"
CONTENT_TYPES = (*CLOUD_TYPES, PNG, TIFF, MULTIPART, CURL_DEFAULT)
INTRINSICS = ("fx", "fy", "cx", "cy")
# Query parameters read here rather than by the option table.
HTTP_PARAMS = ("format", "viewpoint", *INTRINSICS, "depth_scale", "camera_pose")


def _last(query: Mapping[str, list[str]], name: str) -> str | None:
    values = query.get(name)
    return values[-1] if values else None


def _number(query: Mapping[str, list[str]], name: str) -> float | None:
    text = _last(query, name)
    if text is None:
        return None
    try:
        value = float(text)
    except ValueError:
        raise InvalidArgumentError(name, f"must be a number, got {text!r}") from None
    if not np.isfinite(value):
        raise InvalidArgumentError(name, f"must be finite, got {text!r}")
    return value


def _depth_image(
    depth: image_pb2.Image, query: Mapping[str, list[str]], source: str
) -> image_pb2.DepthImage:
    values = {k: _number(query, k) for k in INTRINSICS}
    missing = [k for k, v in values.items() if v is None]
    if missing:
        raise InvalidArgumentError(
            missing[0],
            f"is required with a depth image ({source}): give fx, fy, cx and cy in pixels",
        )
    msg = image_pb2.DepthImage(depth=depth, intrinsics=image_pb2.CameraIntrinsics(**values))
    scale = _number(query, "depth_scale")
    if scale is not None:
        msg.depth_scale = scale
    pose = _last(query, "camera_pose")
    if pose is not None:
        matrix = np.array(parse_floats(pose, 16, "camera_pose")).reshape(4, 4)
        msg.camera_pose.CopyFrom(wire.pose_from_matrix(matrix, "camera_pose"))
    return msg


def _viewpoints(query: Mapping[str, list[str]]) -> list[point_cloud_pb2.Viewpoint]:
    out = []
    for text in query.get("viewpoint", []):
        for one in (t for t in text.split(";") if t.strip()):
            out.append(
                point_cloud_pb2.Viewpoint(position=wire.vector3(parse_floats(one, 3, "viewpoint")))
            )
    return out


def _refuse_unused(query: Mapping[str, list[str]], names: tuple[str, ...], why: str) -> None:
    for name in names:
        if name in query:
            raise InvalidArgumentError(name, why)


def add_file(
    req: detection_pb2.DetectGraspsRequest,
    data: bytes,
    content_type: str,
    query: Mapping[str, list[str]],
    max_points: int,
    field: str = "body",
    filename: str = "",
) -> None:
    """Put the cloud or depth image a file holds into the request."""
    if req.HasField("cloud") or len(req.depth_images):
        raise InvalidArgumentError(
            "request", "holds a cloud or depth images already: the file part brings them"
        )
    png = content_type == PNG or (not content_type and data.startswith(wire.PNG_SIGNATURE))
    tiff = content_type == TIFF or (not content_type and data.startswith(wire.TIFF_SIGNATURES))
    if png or tiff:
        _refuse_unused(query, ("format", "viewpoint"), "does not apply to a depth image")
        encoding = image_pb2.Image.ENCODING_PNG if png else image_pb2.Image.ENCODING_TIFF
        depth = image_pb2.Image(encoding=encoding, data=data)
        req.depth_images.append(_depth_image(depth, query, field))
        return
    if content_type in CLOUD_TYPES or content_type in ("", CURL_DEFAULT):
        fmt = CLOUD_TYPES.get(content_type)
        given = _last(query, "format")
        if given is not None:
            if given.lower() not in FORMATS:
                raise InvalidArgumentError(
                    "format", f"must be one of {', '.join(FORMATS)}, got {given!r}"
                )
            if fmt is not None and given.lower() != fmt:
                raise InvalidArgumentError(
                    "format", f"is {given!r} but the content type says {content_type}"
                )
            fmt = given.lower()
        if fmt is None:
            fmt = detect_format(data, filename)
        if fmt == "npy":
            array = load_npy(data, field)
            if is_depth_array(array):
                _refuse_unused(query, ("viewpoint",), "does not apply to a depth image")
                depth = wire.encode_image(array, field)
                req.depth_images.append(_depth_image(depth, query, field))
                return
        _refuse_unused(
            query, (*INTRINSICS, "depth_scale", "camera_pose"), "applies to a depth image body"
        )
        cloud = read_cloud(data, fmt, field=field, max_points=max_points)
        req.cloud.cloud.CopyFrom(wire.encode_point_cloud(cloud.request_points()))
        req.cloud.viewpoints.extend(_viewpoints(query))
        return
    takes = ", ".join(t for t in CONTENT_TYPES if t not in (MULTIPART, CURL_DEFAULT))
    raise InvalidArgumentError(
        f"{field}.content-type", f"must be one of {takes}, got {content_type!r}"
    )


def _multipart(body: bytes, header: str) -> list[tuple[str, str, str, bytes]]:
    """(name, filename, content type, data) of each part of a multipart/form-data body, by
    the stdlib's email parser (byte-exact for binary parts)."""
    from email.parser import BytesParser
    from email.policy import HTTP

    if "boundary=" not in header:
        raise InvalidArgumentError("content-type", "multipart/form-data needs a boundary")
    msg = BytesParser(policy=HTTP).parsebytes(
        b"Content-Type: " + header.encode("latin-1") + b"\r\n\r\n" + body
    )
    if not msg.is_multipart():
        raise InvalidArgumentError("body", "is not a multipart/form-data body")
    parts = []
    for part in msg.iter_parts():
        name = part.get_param("name", header="content-disposition") or ""
        data = part.get_payload(decode=True) or b""
        ctype = part.get_content_type() if part.get("content-type") else ""
        parts.append((str(name), str(part.get_filename() or ""), ctype, data))
    return parts


def decode_file_body(
    body: bytes, header: str, query: Mapping[str, list[str]], max_points: int
) -> detection_pb2.DetectGraspsRequest:
    """The DetectGraspsRequest of a file body (or multipart body) and its query parameters."""
    ctype = header.split(";")[0].strip().lower()
    req = detection_pb2.DetectGraspsRequest()
    if ctype == MULTIPART:
        parts = {}
        for name, filename, part_type, data in _multipart(body, header):
            if name not in ("file", "request", "mask", "color"):
                raise InvalidArgumentError(
                    name or "part", "unknown part (file, request, mask, color)"
                )
            parts[name] = (filename, part_type, data)
        if "file" not in parts:
            raise InvalidArgumentError("file", "the multipart body has no 'file' part")
        if "request" in parts:
            text = parts["request"][2]
            try:
                json_format.Parse(text.decode("utf-8") or "{}", req)
            except (json_format.ParseError, UnicodeDecodeError, RecursionError) as exc:
                raise InvalidArgumentError(
                    "request", f"is not a valid JSON graspd.v1.DetectGraspsRequest: {exc}"
                ) from None
        filename, part_type, data = parts["file"]
        if part_type in ("", "application/octet-stream") and filename:
            guess = detect_format(data, filename)
            part_type = {"npy": "application/x-npy"}.get(guess, part_type)
            if data.startswith(wire.PNG_SIGNATURE):
                part_type = PNG
            elif data.startswith(wire.TIFF_SIGNATURES):
                part_type = TIFF
        add_file(req, data, part_type, query, max_points, "file", filename)
        if "mask" in parts:
            if "mask" in query:
                raise InvalidArgumentError("mask", "give the mask as a part or not at all")
            mask = mask_from_bytes(parts["mask"][2], "mask", parts["mask"][0])
            req.region.mask.mask.CopyFrom(wire.encode_image(mask, "mask"))
        if "color" in parts:
            if not len(req.depth_images):
                raise InvalidArgumentError("color", "applies to a depth image file")
            req.depth_images[0].color.CopyFrom(wire.encode_image(parts["color"][2], "color"))
    else:
        add_file(req, body, ctype, query, max_points)
    if req.region.HasField("mask") and any(
        k in query for k in ("region_indices", "region_box", "region_sample_points")
    ):
        raise InvalidArgumentError("mask", "give one region")
    apply_query(req, query, ignore=HTTP_PARAMS)
    if req.frame_id and req.HasField("cloud"):
        req.cloud.cloud.frame_id = req.frame_id
    return req


def _schema_of(kind: str) -> dict:
    return {
        "int": {"type": "integer", "minimum": 0},
        "float": {"type": "number"},
        "bool": {"type": "boolean"},
        "representation": {"type": "string", "enum": ["15", "12", "3", "kappler"]},
    }.get(kind, {"type": "string"})


_FORMAT_HELP = {
    "box": " Six numbers, comma-separated: min x, y, z, max x, y, z (metres).",
    "indices": " Comma-separated point indices.",
    "points": " x,y,z triples separated by ';'.",
}


def openapi_parameters() -> tuple[dict, ...]:
    params = []
    for opt in OPTIONS:
        if opt.kind == "mask":
            continue  # a multipart part
        default = "" if opt.default is None else f" Default: {opt.default}."
        params.append(
            {
                "name": opt.name,
                "in": "query",
                "required": False,
                "schema": _schema_of(opt.kind),
                "description": f"{opt.target}: {opt.help}.{default}{_FORMAT_HELP.get(opt.kind, '')}"
                " With a file body only.",
            }
        )
    extra = {
        "format": "The cloud's format when the content type is application/octet-stream "
        "(pcd, ply, npy, xyz; default: from the first bytes).",
        "viewpoint": "x,y,z of a camera that saw the cloud (repeatable; default the origin).",
        "fx": "Depth image: focal length in pixels along x (required with a depth image).",
        "fy": "Depth image: focal length in pixels along y (required with a depth image).",
        "cx": "Depth image: principal point x in pixels (required with a depth image).",
        "cy": "Depth image: principal point y in pixels (required with a depth image).",
        "depth_scale": "Depth image: metres per stored unit (default 0.001 for 16-bit, 1 for "
        "float).",
        "camera_pose": "Depth image: the camera's 4 x 4 pose T_frame_camera, 16 numbers "
        "row-major, comma-separated (default identity).",
    }
    for name, text in extra.items():
        schema = {"type": "number"} if name in (*INTRINSICS, "depth_scale") else {"type": "string"}
        params.append(
            {"name": name, "in": "query", "required": False, "schema": schema, "description": text}
        )
    return tuple(params)


def file_body_format(max_points: int) -> BodyFormat:
    """The BodyFormat of DetectGrasps: clouds, depth PNGs and multipart bodies."""
    binary = {"schema": {"type": "string", "format": "binary"}}
    content = {t: binary for t in (*CLOUD_TYPES, PNG, TIFF)}
    content[MULTIPART] = {
        "schema": {
            "type": "object",
            "required": ["file"],
            "properties": {
                "file": {
                    "type": "string",
                    "format": "binary",
                    "description": "a PCD, PLY, NPY or XYZ cloud, or a depth PNG / (H, W) NPY",
                },
                "request": {
                    "$ref": "#/components/schemas/graspd.v1.DetectGraspsRequest",
                    "description": "the options (no cloud or depth images: the file brings "
                    "them), protobuf's JSON mapping",
                },
                "mask": {
                    "type": "string",
                    "format": "binary",
                    "description": "a PNG or NPY mask the size of the depth image or organized "
                    "cloud (the region)",
                },
                "color": {
                    "type": "string",
                    "format": "binary",
                    "description": "the depth image's colour PNG",
                },
            },
        }
    }
    return BodyFormat(
        content_types=CONTENT_TYPES,
        decode=lambda body, header, query: decode_file_body(body, header, query, max_points),
        openapi_content=content,
        openapi_parameters=openapi_parameters(),
        description="Besides the JSON and protobuf messages: a point-cloud file (PCD, PLY, NPY, "
        "XYZ) or a depth PNG as the body, or a multipart/form-data body with a 'file' part and "
        "optional 'request' (JSON options), 'mask' and 'color' parts; the options as query "
        "parameters (their snake_case names). The same size limits apply.",
    )
