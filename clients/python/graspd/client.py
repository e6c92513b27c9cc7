"""Python SDK for the detection service: numpy arrays in, a numpy-backed GraspSet out.

    from graspd.client import DetectionClient
    with DetectionClient("127.0.0.1:50051") as client:            # gRPC
        grasps = client.detect(points, viewpoints=[[0, 0, 0]])
    with DetectionClient("http://127.0.0.1:8051") as client:      # HTTP (binary protobuf)
        grasps = client.detect(points, num_samples=300, max_grasps=20)

Errors from either transport raise GraspdError with the same code, message and field.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from typing import ClassVar

import numpy as np

from graspd.grasps import GraspSet
from graspd.rpc import GraspdError, ServiceClient
from graspd.schema import wire
from graspd.schema.request_options import REPRESENTATIONS
from graspd.v1 import (
    detection_pb2,
    geometry_pb2,
    hand_pb2,
    image_pb2,
    planning_pb2,
    point_cloud_pb2,
    robot_pb2,
)

__all__ = [
    "DepthCamera",
    "DetectionClient",
    "GraspdError",
    "PlannerClient",
    "RobotClient",
    "build_depth_image",
    "build_detect_request",
]


def _box(lower: Sequence[float], upper: Sequence[float]) -> geometry_pb2.Box:
    return geometry_pb2.Box(min_corner_m=wire.vector3(lower), max_corner_m=wire.vector3(upper))


@dataclass(frozen=True)
class DepthCamera:
    """One camera's depth image for a request.

    ``depth``: (H, W) uint16 in units of ``depth_scale`` (default 0.001 m: millimetres) or float
    in metres, or a PNG file's bytes. ``intrinsics``: (fx, fy, cx, cy) in pixels, or a 3 x 3
    camera matrix K (no lens distortion). ``camera_pose``: the 4 x 4 T_frame_camera (default
    identity). ``color``: an (H, W, 3) uint8 image or PNG bytes, kept for viewing."""

    depth: np.ndarray | bytes
    intrinsics: Sequence[float] | np.ndarray
    depth_scale: float | None = None
    camera_pose: np.ndarray | None = None
    color: np.ndarray | bytes | None = None


def _intrinsics(k: Sequence[float] | np.ndarray, field: str) -> image_pb2.CameraIntrinsics:
    a = np.asarray(k, dtype=np.float64)
    if a.shape == (3, 3):
        a = np.array([a[0, 0], a[1, 1], a[0, 2], a[1, 2]])
    elif a.shape == (9,):  # ROS CameraInfo's row-major K
        a = a[[0, 4, 2, 5]]
    if a.shape != (4,):
        from graspd.schema.errors import InvalidArgumentError

        raise InvalidArgumentError(
            field, f"must be fx, fy, cx, cy or a 3 x 3 matrix, got {a.shape}"
        )
    return image_pb2.CameraIntrinsics(fx=a[0], fy=a[1], cx=a[2], cy=a[3])


def build_depth_image(camera: DepthCamera, field: str = "depth_images[0]") -> image_pb2.DepthImage:
    """The DepthImage message of one camera (checked by the server, which names the field)."""
    msg = image_pb2.DepthImage(
        depth=wire.encode_image(camera.depth, f"{field}.depth"),
        intrinsics=_intrinsics(camera.intrinsics, f"{field}.intrinsics"),
    )
    if camera.depth_scale is not None:
        msg.depth_scale = float(camera.depth_scale)
    if camera.camera_pose is not None:
        msg.camera_pose.CopyFrom(wire.pose_from_matrix(camera.camera_pose, f"{field}.camera_pose"))
    if camera.color is not None:
        msg.color.CopyFrom(wire.encode_image(camera.color, f"{field}.color"))
    return msg


def build_detect_request(
    points: np.ndarray | None,
    viewpoints: np.ndarray | Sequence[Sequence[float]] | None = None,
    camera_index: np.ndarray | None = None,
    normals: np.ndarray | None = None,
    *,
    frame_id: str = "",
    num_samples: int | None = None,
    num_orientations: int | None = None,
    representation: str | None = None,
    min_score: float | None = None,
    max_grasps: int | None = None,
    cluster: bool = False,
    cluster_min_inliers: int | None = None,
    seed: int | None = None,
    workspace: tuple[Sequence[float], Sequence[float]] | None = None,
    voxel_size_m: float | None = None,
    check_behind_hand: bool | None = None,
    min_aperture_m: float | None = None,
    max_aperture_m: float | None = None,
    sample_above_plane_m: float | None = None,
    mirror_average: bool | None = None,
    region_indices: Sequence[int] | None = None,
    sample_points: np.ndarray | None = None,
    region_box: tuple[Sequence[float], Sequence[float]] | None = None,
    mask: np.ndarray | bytes | None = None,
    mask_camera: int | None = None,
    tabletop: bool | None = None,
    hand: dict[str, float] | None = None,
    depth_images: Sequence[DepthCamera] = (),
) -> detection_pb2.DetectGraspsRequest:
    """The DetectGraspsRequest for numpy inputs (unset options take the server's defaults).

    ``points``: (N, 3), or (H, W, 3) for an organized cloud, or None when ``depth_images``
    bring all the points. ``mask``: an (H, W) array (nonzero: the target) or PNG bytes, laid
    over depth_images[mask_camera], or over the organized cloud when mask_camera is None.
    ``hand`` keys are HandGeometry's field names (finger_width_m, outer_diameter_m, ...)."""
    req = detection_pb2.DetectGraspsRequest(frame_id=frame_id)
    if points is not None:
        cloud = wire.encode_point_cloud(points, normals, camera_index, frame_id)
        vps = [] if viewpoints is None else np.asarray(viewpoints, dtype=np.float64).reshape(-1, 3)
        req.cloud.CopyFrom(
            point_cloud_pb2.SensedCloud(
                cloud=cloud,
                viewpoints=[point_cloud_pb2.Viewpoint(position=wire.vector3(v)) for v in vps],
            )
        )
    for i, cam in enumerate(depth_images):
        req.depth_images.append(build_depth_image(cam, f"depth_images[{i}]"))
    p = req.params
    for name, value in (
        ("num_samples", num_samples),
        ("num_orientations", num_orientations),
        ("min_score", min_score),
        ("max_grasps", max_grasps),
        ("cluster_min_inliers", cluster_min_inliers),
        ("seed", seed),
        ("voxel_size_m", voxel_size_m),
        ("check_behind_hand", check_behind_hand),
        ("min_aperture_m", min_aperture_m),
        ("max_aperture_m", max_aperture_m),
        ("sample_above_plane_m", sample_above_plane_m),
        ("mirror_average", mirror_average),
        ("tabletop", tabletop),
    ):
        if value is not None:
            setattr(p, name, value)
    if representation is not None:
        p.representation = REPRESENTATIONS[str(representation)]
    p.cluster_grasps = bool(cluster)
    if workspace is not None:
        p.workspace.CopyFrom(_box(*workspace))
    if region_indices is not None:
        req.region.point_indices.indices.extend(int(i) for i in region_indices)
    elif sample_points is not None:
        req.region.sample_points.points.extend(
            wire.vector3(s) for s in np.asarray(sample_points).reshape(-1, 3)
        )
    elif region_box is not None:
        req.region.box.CopyFrom(_box(*region_box))
    elif mask is not None:
        req.region.mask.mask.CopyFrom(wire.encode_image(mask, "region.mask.mask"))
        if mask_camera is not None:
            req.region.mask.depth_image_index = int(mask_camera)
    if hand:
        req.hand.CopyFrom(hand_pb2.HandGeometry(**hand))
    return req


class DetectionClient(ServiceClient):
    """A client of graspd.v1.DetectionService. ``address``: "host:port" for gRPC, or an
    http:// URL for HTTP (binary protobuf). Thread safe."""

    service_full_name = "graspd.v1.DetectionService"
    http_paths: ClassVar[dict[str, str]] = {
        "DetectGrasps": "/v1/grasps:detect",
        "BatchDetectGrasps": "/v1/grasps:batchDetect",
    }

    def detect(
        self,
        points: np.ndarray,
        viewpoints=None,
        camera_index=None,
        normals=None,
        *,
        timeout_s: float | None = None,
        **options,
    ) -> GraspSet:
        """Grasps in ``points`` (N x 3, the cloud's frame), best first; options as in
        build_detect_request."""
        req = build_detect_request(points, viewpoints, camera_index, normals, **options)
        return GraspSet.from_response(self.detect_request(req, timeout_s=timeout_s))

    def detect_depth(
        self,
        depth: np.ndarray | bytes | Sequence[DepthCamera],
        intrinsics: Sequence[float] | np.ndarray | None = None,
        *,
        depth_scale: float | None = None,
        camera_pose: np.ndarray | None = None,
        color: np.ndarray | bytes | None = None,
        timeout_s: float | None = None,
        **options,
    ) -> GraspSet:
        """Grasps in one depth image (``depth`` + ``intrinsics``), or in several cameras' at
        once (``depth`` a list of DepthCamera, each with its own pose), in the frame the camera
        poses are given in (the camera's own without a pose); options as in
        build_detect_request (``mask``, ``mask_camera``, ``tabletop``, ...)."""
        if isinstance(depth, (list, tuple)):
            if intrinsics is not None or depth_scale is not None or camera_pose is not None:
                raise TypeError("give intrinsics, depth_scale and camera_pose per DepthCamera")
            cameras = list(depth)
        else:
            if intrinsics is None:
                raise TypeError("detect_depth needs intrinsics (fx, fy, cx, cy) or K")
            cameras = [DepthCamera(depth, intrinsics, depth_scale, camera_pose, color)]
        req = build_detect_request(None, depth_images=cameras, **options)
        return GraspSet.from_response(self.detect_request(req, timeout_s=timeout_s))

    def detect_request(
        self, request: detection_pb2.DetectGraspsRequest, timeout_s: float | None = None
    ) -> detection_pb2.DetectGraspsResponse:
        return self._call("DetectGrasps", request, detection_pb2.DetectGraspsResponse, timeout_s)

    def batch_detect(
        self, requests: Sequence[detection_pb2.DetectGraspsRequest], timeout_s: float | None = None
    ) -> list[detection_pb2.DetectGraspsResponse]:
        batch = detection_pb2.BatchDetectGraspsRequest(requests=list(requests))
        resp = self._call(
            "BatchDetectGrasps", batch, detection_pb2.BatchDetectGraspsResponse, timeout_s
        )
        return list(resp.responses)


class PlannerClient(ServiceClient):
    """A client of graspd.v1.PlannerService."""

    service_full_name = "graspd.v1.PlannerService"
    http_paths: ClassVar[dict[str, str]] = {"PlanGrasps": "/v1/plans:compute"}

    def plan(self, request: planning_pb2.PlanGraspsRequest, timeout_s: float | None = None):
        return self._call("PlanGrasps", request, planning_pb2.PlanGraspsResponse, timeout_s)


class RobotClient(ServiceClient):
    """A client of graspd.v1.RobotService; it keeps the session ResetScene opened and ends it
    when the client closes (the end of a ``with`` block, also on an exception), so the robot
    is free for the next driver at once rather than after the lease runs out."""

    service_full_name = "graspd.v1.RobotService"
    http_paths: ClassVar[dict[str, str]] = {
        "ResetScene": "/v1/scene:reset",
        "EndSession": "/v1/session:end",
        "Capture": "/v1/scene:capture",
        "ExecutePlan": "/v1/plans:execute",
        "GetState": "/v1/state:get",
        "Render": "/v1/scene:render",
    }

    def __init__(self, *args, **kwargs) -> None:
        super().__init__(*args, **kwargs)
        self.session_id = ""

    def reset(
        self,
        seed: int,
        object_names: Sequence[str] = (),
        keep_poured_poses: bool = False,
        timeout_s=None,
    ):
        req = robot_pb2.ResetSceneRequest(
            seed=seed,
            object_names=list(object_names),
            session_id=self.session_id,
            keep_poured_poses=keep_poured_poses,
        )
        resp = self._call("ResetScene", req, robot_pb2.ResetSceneResponse, timeout_s)
        self.session_id = resp.session_id
        return resp

    def end_session(self, session_id: str | None = None, timeout_s=None) -> bool:
        """End this client's session (or the one named); True when it was the robot's active
        one. Ending a session that already ended changes nothing."""
        sid = self.session_id if session_id is None else session_id
        if not sid:
            return False
        req = robot_pb2.EndSessionRequest(session_id=sid)
        resp = self._call("EndSession", req, robot_pb2.EndSessionResponse, timeout_s)
        if sid == self.session_id:
            self.session_id = ""
        return resp.ended

    def close(self) -> None:
        """End the session (best effort: a robot that is gone has no lease to free), then
        close the connection."""
        try:
            if self.session_id:
                self.end_session(timeout_s=10.0)
        except GraspdError:
            pass
        finally:
            super().close()

    def capture(self, mode: str = "passive", noise_free: bool = False, timeout_s=None):
        modes = {"passive": robot_pb2.CAPTURE_MODE_PASSIVE, "active": robot_pb2.CAPTURE_MODE_ACTIVE}
        if mode not in modes:
            # The same error the service gives, not a KeyError from the lookup.
            raise GraspdError(
                "INVALID_ARGUMENT", f"mode must be passive or active, got {mode!r}", "mode"
            )
        req = robot_pb2.CaptureRequest(
            session_id=self.session_id, mode=modes[mode], noise_free=noise_free
        )
        return self._call("Capture", req, robot_pb2.CaptureResponse, timeout_s)

    def execute(self, plan: planning_pb2.GraspPlan, timeout_s=None):
        req = robot_pb2.ExecutePlanRequest(session_id=self.session_id, plan=plan)
        return self._call("ExecutePlan", req, robot_pb2.ExecutePlanResponse, timeout_s)

    def state(self, timeout_s=None):
        return self._call(
            "GetState", robot_pb2.GetStateRequest(), robot_pb2.GetStateResponse, timeout_s
        )

    def render(self, eye=None, target=None, width_px=640, height_px=480, timeout_s=None) -> bytes:
        req = robot_pb2.RenderRequest(width_px=width_px, height_px=height_px)
        if eye is not None:
            req.eye.CopyFrom(wire.vector3(eye))
        if target is not None:
            req.target.CopyFrom(wire.vector3(target))
        return self._call("Render", req, robot_pb2.RenderResponse, timeout_s).png
