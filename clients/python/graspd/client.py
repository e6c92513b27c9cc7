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

import numpy as np

from graspd import wire
from graspd.grasps import GraspSet
from graspd.v1 import detection_pb2, geometry_pb2, hand_pb2, point_cloud_pb2

PROTOBUF = "application/x-protobuf"
MAX_MESSAGE_BYTES = 100 * 1024 * 1024
REPRESENTATIONS = {
    "15": detection_pb2.IMAGE_REPRESENTATION_CHANNELS_15,
    "12": detection_pb2.IMAGE_REPRESENTATION_CHANNELS_12,
    "3": detection_pb2.IMAGE_REPRESENTATION_CHANNELS_3,
    "kappler": detection_pb2.IMAGE_REPRESENTATION_KAPPLER,
}


class GraspdError(Exception):
    """A call the server refused or could not finish: code is the gRPC status name
    (INVALID_ARGUMENT, RESOURCE_EXHAUSTED, DEADLINE_EXCEEDED, UNAVAILABLE, ...)."""

    def __init__(self, code: str, message: str, field: str | None = None, http_status=None):
        super().__init__(f"{code}: {message}")
        self.code = code
        self.message = message
        self.field = field
        self.http_status = http_status


def _box(lower: Sequence[float], upper: Sequence[float]) -> geometry_pb2.Box:
    return geometry_pb2.Box(min_corner_m=wire.vector3(lower), max_corner_m=wire.vector3(upper))


def build_detect_request(
    points: np.ndarray,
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
    region_indices: Sequence[int] | None = None,
    sample_points: np.ndarray | None = None,
    region_box: tuple[Sequence[float], Sequence[float]] | None = None,
    hand: dict[str, float] | None = None,
) -> detection_pb2.DetectGraspsRequest:
    """The DetectGraspsRequest for numpy inputs (unset options take the server's defaults).

    ``hand`` keys are HandGeometry's field names (finger_width_m, outer_diameter_m, ...)."""
    cloud = wire.encode_point_cloud(points, normals, camera_index, frame_id)
    vps = [] if viewpoints is None else np.asarray(viewpoints, dtype=np.float64).reshape(-1, 3)
    req = detection_pb2.DetectGraspsRequest(
        cloud=point_cloud_pb2.SensedCloud(
            cloud=cloud,
            viewpoints=[point_cloud_pb2.Viewpoint(position=wire.vector3(v)) for v in vps],
        )
    )
    p = req.params
    for name, value in (
        ("num_samples", num_samples),
        ("num_orientations", num_orientations),
        ("min_score", min_score),
        ("max_grasps", max_grasps),
        ("cluster_min_inliers", cluster_min_inliers),
        ("seed", seed),
        ("voxel_size_m", voxel_size_m),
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
    if hand:
        req.hand.CopyFrom(hand_pb2.HandGeometry(**hand))
    return req


@dataclass
class _Http:
    url: str

    def __post_init__(self) -> None:
        import httpx

        self.client = httpx.Client(base_url=self.url.rstrip("/"), timeout=None, trust_env=False)

    def call(self, path: str, request, response_cls, timeout_s: float | None):
        headers = {"content-type": PROTOBUF, "accept": PROTOBUF}
        if timeout_s is not None:
            headers["x-server-timeout"] = f"{timeout_s:.3f}"
        r = self.client.post(
            path,
            content=request.SerializeToString(),
            headers=headers,
            timeout=None if timeout_s is None else timeout_s + 5.0,
        )
        if r.status_code != 200:
            try:
                err = r.json()["error"]
            except ValueError:
                raise GraspdError("UNKNOWN", r.text[:500], http_status=r.status_code) from None
            field = None
            for d in err.get("details", []):
                for v in d.get("fieldViolations", []):
                    field = v.get("field")
            raise GraspdError(err.get("status", "UNKNOWN"), err["message"], field, r.status_code)
        out = response_cls()
        out.ParseFromString(r.content)
        return out

    def close(self) -> None:
        self.client.close()


@dataclass
class _Grpc:
    address: str

    def __post_init__(self) -> None:
        import grpc

        from graspd.v1 import detection_pb2_grpc

        self.channel = grpc.insecure_channel(
            self.address,
            options=[
                ("grpc.max_receive_message_length", MAX_MESSAGE_BYTES),
                ("grpc.max_send_message_length", MAX_MESSAGE_BYTES),
            ],
        )
        self.stub = detection_pb2_grpc.DetectionServiceStub(self.channel)

    def call(self, method: str, request, timeout_s: float | None):
        import grpc
        from google.rpc import error_details_pb2
        from grpc_status import rpc_status

        try:
            return getattr(self.stub, method)(request, timeout=timeout_s)
        except grpc.RpcError as exc:
            field = None
            status = rpc_status.from_call(exc)
            if status is not None:
                for d in status.details:
                    if d.Is(error_details_pb2.BadRequest.DESCRIPTOR):
                        bad = error_details_pb2.BadRequest()
                        d.Unpack(bad)
                        field = bad.field_violations[0].field if bad.field_violations else None
            raise GraspdError(exc.code().name, exc.details() or "", field) from None

    def close(self) -> None:
        self.channel.close()


class DetectionClient:
    """A client of graspd.v1.DetectionService. ``address``: "host:port" for gRPC, or an
    http:// URL for HTTP (binary protobuf). Thread safe."""

    def __init__(self, address: str, timeout_s: float | None = 60.0) -> None:
        self.address = address
        self.timeout_s = timeout_s
        self.transport = "http" if address.startswith(("http://", "https://")) else "grpc"
        self._t = _Http(address) if self.transport == "http" else _Grpc(address)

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

    def detect_request(
        self, request: detection_pb2.DetectGraspsRequest, timeout_s: float | None = None
    ) -> detection_pb2.DetectGraspsResponse:
        t = self.timeout_s if timeout_s is None else timeout_s
        if self.transport == "http":
            return self._t.call("/v1/grasps:detect", request, detection_pb2.DetectGraspsResponse, t)
        return self._t.call("DetectGrasps", request, t)

    def batch_detect(
        self, requests: Sequence[detection_pb2.DetectGraspsRequest], timeout_s: float | None = None
    ) -> list[detection_pb2.DetectGraspsResponse]:
        batch = detection_pb2.BatchDetectGraspsRequest(requests=list(requests))
        t = self.timeout_s if timeout_s is None else timeout_s
        if self.transport == "http":
            resp = self._t.call(
                "/v1/grasps:batchDetect", batch, detection_pb2.BatchDetectGraspsResponse, t
            )
        else:
            resp = self._t.call("BatchDetectGrasps", batch, t)
        return list(resp.responses)

    def close(self) -> None:
        self._t.close()

    def __enter__(self) -> DetectionClient:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()
