"""graspd.v1 detection messages <-> the detector core's dataclasses; the one place either
transport decodes a detection request, so a field is checked and named the same way on both.
"""

from __future__ import annotations

from dataclasses import dataclass
from dataclasses import fields as dc_fields

import numpy as np

from graspd.schema import wire
from graspd.schema.errors import InvalidArgumentError
from graspd.v1 import detection_pb2, geometry_pb2
from services.detection.cloud import Box, GraspRegion, ViewCloud, nearest_viewpoint
from services.detection.depth_images import depth_points, mask_pixels
from services.detection.detector import DetectRequest, DetectResult
from services.detection.hand import HandGeometry
from services.detection.params import CandidateParams
from services.detection.tabletop import TabletopScene

REPRESENTATION_OF = {
    detection_pb2.IMAGE_REPRESENTATION_UNSPECIFIED: "15",
    detection_pb2.IMAGE_REPRESENTATION_CHANNELS_15: "15",
    detection_pb2.IMAGE_REPRESENTATION_CHANNELS_12: "12",
    detection_pb2.IMAGE_REPRESENTATION_CHANNELS_3: "3",
    detection_pb2.IMAGE_REPRESENTATION_KAPPLER: "kappler",
}
MAX_SAMPLES = 20_000
MAX_ORIENTATIONS = 64
MAX_HAND_M = 0.5
_HAND_FIELDS = {
    "finger_width_m": "finger_width",
    "outer_diameter_m": "outer_diameter",
    "depth_m": "depth",
    "height_m": "height",
    "init_bite_m": "init_bite",
}


def _prefixed(
    prefix: str, exc: InvalidArgumentError, rename: dict[str, str]
) -> InvalidArgumentError:
    """Re-raise a core error under the request's field path."""
    head, _, rest = exc.field.partition(".")
    name = rename.get(head, head)
    path = f"{prefix}.{name}" + (f".{rest}" if rest else "")
    return type(exc)(path, exc.problem)


def _box(msg, field: str) -> Box:
    return Box.create(
        wire.from_vector3(msg.min_corner_m), wire.from_vector3(msg.max_corner_m), field
    )


def decode_request(
    msg: detection_pb2.DetectGraspsRequest, max_points: int, prefix: str = ""
) -> DetectRequest:
    """Validate and convert; errors name the field as a path into the request message."""
    f = (prefix + ".") if prefix else ""
    cloud, layout = _cloud(msg, f, max_points)
    region = _region(msg, f, len(cloud.points), layout)
    hand = _hand(msg, f)
    p = msg.params
    kwargs: dict = {}
    # Bounds keep one request from occupying the server for minutes.
    for name, limit in (("num_samples", MAX_SAMPLES), ("num_orientations", MAX_ORIENTATIONS)):
        if p.HasField(name):
            value = getattr(p, name)
            if value > limit:
                raise InvalidArgumentError(
                    f"{f}params.{name}", f"must be at most {limit}, got {value}"
                )
            kwargs[name] = value
    if p.HasField("seed"):
        kwargs["seed"] = int(p.seed)
    if p.HasField("voxel_size_m"):
        if not 0.0005 <= p.voxel_size_m <= 0.05:
            raise InvalidArgumentError(
                f"{f}params.voxel_size_m", f"must lie in [0.0005, 0.05] m, got {p.voxel_size_m}"
            )
        kwargs["voxel_size"] = p.voxel_size_m
    if p.HasField("workspace"):
        kwargs["workspace"] = _box(p.workspace, f"{f}params.workspace")
    if p.HasField("check_behind_hand"):
        kwargs["check_behind_hand"] = p.check_behind_hand
    if p.HasField("tabletop"):
        kwargs["tabletop"] = p.tabletop
    for name in ("min_aperture", "max_aperture", "sample_above_plane"):
        if p.HasField(f"{name}_m"):
            value = getattr(p, f"{name}_m")
            if not 0.0 <= value <= 1.0:
                raise InvalidArgumentError(
                    f"{f}params.{name}_m", f"must lie in [0, 1] m, got {value}"
                )
            kwargs[name] = value
    try:
        params = CandidateParams(**kwargs)
    except InvalidArgumentError as exc:
        raise _prefixed(
            f"{f}params",
            exc,
            {
                "voxel_size": "voxel_size_m",
                "min_aperture": "min_aperture_m",
                "max_aperture": "max_aperture_m",
                "sample_above_plane": "sample_above_plane_m",
            },
        ) from exc
    if p.representation not in REPRESENTATION_OF:
        raise InvalidArgumentError(f"{f}params.representation", f"unknown value {p.representation}")
    min_score = p.min_score if p.HasField("min_score") else 0.0
    if not 0.0 <= min_score <= 1.0:
        raise InvalidArgumentError(f"{f}params.min_score", f"must lie in [0, 1], got {min_score}")
    inliers = p.cluster_min_inliers if p.HasField("cluster_min_inliers") else 1
    return DetectRequest(
        cloud=cloud,
        region=region,
        hand=hand,
        params=params,
        representation=REPRESENTATION_OF[p.representation],
        min_score=min_score,
        max_grasps=p.max_grasps if p.HasField("max_grasps") else 0,
        cluster=p.cluster_grasps,
        cluster_min_inliers=inliers,
        mirror_average=p.HasField("mirror_average") and p.mirror_average,
    )


@dataclass(frozen=True)
class ImageLayout:
    """Where each image-shaped input lies in the fused cloud: (name, first index, (H, W))."""

    images: list[tuple[str, int, tuple[int, int]]]
    has_cloud: bool
    depth_images: int


def _cloud(msg, f: str, max_points: int) -> tuple[ViewCloud, ImageLayout]:
    """The request's cloud and depth images as one ViewCloud: the cloud's points first (with
    its viewpoints, the origin when it names none), then each depth image's pixels row-major,
    each image one more viewpoint."""
    has_cloud = msg.HasField("cloud")
    if not has_cloud and not msg.depth_images:
        raise InvalidArgumentError(f"{f}cloud", "is required (or depth_images)")
    images: list[tuple[str, int, tuple[int, int]]] = []
    points, viewpoints, camera_index, normals = [], [], [], None
    frame_id = msg.frame_id
    if has_cloud:
        cols = wire.decode_point_cloud(msg.cloud.cloud, f"{f}cloud.cloud", max_points)
        vps = msg.cloud.viewpoints
        vp = wire.vectors_from(v.position for v in vps) if len(vps) else None
        if vp is not None and not np.isfinite(vp).all():
            raise InvalidArgumentError(f"{f}cloud.viewpoints", "contain NaN or infinite positions")
        idx = cols.get("camera_index")
        if idx is not None:
            v = len(vps) or 1
            bad = (idx < 0) | (idx >= v)
            if bad.any():
                i = int(np.argmax(bad))
                raise InvalidArgumentError(
                    f"{f}cloud.cloud.data",
                    f"point {i} has camera_index {int(idx[i])}, out of range for {v} viewpoint(s)",
                )
        frame_id = msg.cloud.cloud.frame_id or frame_id
        if "image_size" in cols:
            images.append((f"{f}cloud", 0, tuple(int(x) for x in cols["image_size"])))
        normals = cols.get("normals")
        if normals is not None and msg.depth_images:
            raise InvalidArgumentError(
                f"{f}cloud.cloud.fields",
                "normals cannot be combined with depth_images (their points have none): "
                "send the cloud without normal_x/y/z",
            )
        pts = cols["points"]
        vp = np.zeros((1, 3)) if vp is None else vp
        if idx is None:
            idx = np.zeros(len(pts), np.int64) if len(vp) == 1 else nearest_viewpoint(pts, vp)
        points.append(pts)
        viewpoints.extend(vp)
        camera_index.append(idx)
    total = sum(len(p) for p in points)
    for i, d in enumerate(msg.depth_images):
        name = f"{f}depth_images[{i}]"
        dp = depth_points(d, name, max(1, max_points - total))
        images.append((name, total, dp.size))
        points.append(dp.points)
        camera_index.append(np.full(len(dp.points), len(viewpoints), np.int64))
        viewpoints.append(dp.position)
        total += len(dp.points)
    try:
        cloud = ViewCloud.create(
            points[0] if len(points) == 1 else np.concatenate(points),
            viewpoints=np.array(viewpoints),
            camera_index=camera_index[0] if len(points) == 1 else np.concatenate(camera_index),
            normals=normals,
            frame_id=frame_id,
        )
    except InvalidArgumentError as exc:
        raise _prefixed(
            f"{f}cloud", exc, {"points": "cloud.data", "normals": "cloud.data"}
        ) from exc
    return cloud, ImageLayout(images, has_cloud, len(msg.depth_images))


def _mask_region(m, f: str, layout: ImageLayout) -> GraspRegion:
    field = f"{f}region.mask"
    if m.HasField("depth_image_index"):
        k = m.depth_image_index
        if k >= layout.depth_images:
            raise InvalidArgumentError(
                f"{field}.depth_image_index",
                f"is {k}, but the request has {layout.depth_images} depth image(s)",
            )
        name = f"{f}depth_images[{k}]"
    elif layout.has_cloud:
        name = f"{f}cloud"
        if not layout.images or layout.images[0][0] != name:
            raise InvalidArgumentError(
                f"{field}.depth_image_index",
                "is unset, so the mask applies to the cloud, which is not organized (set "
                "cloud.cloud.width and height) or name the depth image it applies to",
            )
    elif layout.depth_images == 1:
        name = f"{f}depth_images[0]"
    else:
        raise InvalidArgumentError(
            f"{field}.depth_image_index",
            f"is required: the request has {layout.depth_images} depth images",
        )
    _, start, size = next(item for item in layout.images if item[0] == name)
    if not m.HasField("mask"):
        raise InvalidArgumentError(f"{field}.mask", "is required")
    idx = mask_pixels(m.mask, f"{field}.mask", size, name)
    return GraspRegion(indices=idx + start, field=f"{field}.mask")


def _region(msg, f: str, n_points: int, layout: ImageLayout) -> GraspRegion | None:
    r = msg.region
    which = r.WhichOneof("region")
    if which is None:
        return None
    if which == "mask":
        return _mask_region(r.mask, f, layout)
    if which == "point_indices":
        idx = np.asarray(r.point_indices.indices, dtype=np.int64)
        if len(idx) == 0:
            raise InvalidArgumentError(f"{f}region.point_indices.indices", "is empty")
        if idx.max() >= n_points:
            i = int(np.argmax(idx >= n_points))
            raise InvalidArgumentError(
                f"{f}region.point_indices.indices[{i}]",
                f"index {int(idx[i])} is out of range for {n_points} points",
            )
        return GraspRegion(indices=idx, field=f"{f}region.point_indices.indices")
    if which == "sample_points":
        pts = wire.vectors_from(r.sample_points.points)
        if len(pts) > MAX_SAMPLES:
            raise InvalidArgumentError(
                f"{f}region.sample_points.points", f"at most {MAX_SAMPLES} points, got {len(pts)}"
            )
        if len(pts) == 0:
            raise InvalidArgumentError(f"{f}region.sample_points.points", "is empty")
        if not np.isfinite(pts).all():
            raise InvalidArgumentError(f"{f}region.sample_points.points", "contain NaN or inf")
        return GraspRegion(sample_points=pts)
    return GraspRegion(box=_box(r.box, f"{f}region.box"), field=f"{f}region.box")


def _hand(msg, f: str) -> HandGeometry:
    if not msg.HasField("hand"):
        return HandGeometry()
    values = {
        core: getattr(msg.hand, proto)
        for proto, core in _HAND_FIELDS.items()
        if msg.hand.HasField(proto)
    }
    for core, value in values.items():
        if not value <= MAX_HAND_M:  # also catches NaN
            proto = {c: p for p, c in _HAND_FIELDS.items()}[core]
            raise InvalidArgumentError(f"{f}hand.{proto}", f"must be at most {MAX_HAND_M} m")
    try:
        return HandGeometry(**values)
    except InvalidArgumentError as exc:
        rename = {core: proto for proto, core in _HAND_FIELDS.items()}
        name = exc.field.removeprefix("hand.")
        raise type(exc)(f"{f}hand.{rename.get(name, name)}", exc.problem) from exc


def encode_result(result: DetectResult) -> detection_pb2.DetectGraspsResponse:
    g = result.grasps
    quats = g.quaternions if len(g) else np.zeros((0, 4))
    return detection_pb2.DetectGraspsResponse(
        grasps=wire.grasp_messages(g.positions, quats, g.widths, g.scores, g.sample_points),
        frame_id=g.frame_id,
        stats=detection_pb2.DetectionStats(
            points_used=result.points_used,
            candidate_count=result.candidate_count,
            stage_seconds={k: v for k, v in result.seconds.items() if k != "total"},
            total_seconds=result.seconds.get("total", 0.0),
            model=result.model,
            region_points=result.region_points,
        ),
        tabletop=_scene(result.scene),
    )


def _scene(scene: TabletopScene | None) -> detection_pb2.TabletopScene | None:
    if scene is None or scene.plane is None:
        return None
    plane = scene.plane
    return detection_pb2.TabletopScene(
        plane=detection_pb2.SupportPlane(
            normal=wire.vector3(plane.normal),
            offset_m=plane.offset,
            inlier_fraction=plane.inlier_fraction,
        ),
        clusters=[
            detection_pb2.ObjectCluster(
                point_count=len(c.indices),
                centroid=wire.vector3(c.centroid),
                bounds=geometry_pb2.Box(
                    min_corner_m=wire.vector3(c.lower), max_corner_m=wire.vector3(c.upper)
                ),
            )
            for c in scene.clusters
        ],
    )


assert {f.name for f in dc_fields(HandGeometry)} >= set(_HAND_FIELDS.values())
