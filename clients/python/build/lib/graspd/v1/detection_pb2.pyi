from collections.abc import Iterable as _Iterable
from collections.abc import Mapping as _Mapping
from typing import ClassVar as _ClassVar

from google.protobuf import descriptor as _descriptor
from google.protobuf import message as _message
from google.protobuf.internal import containers as _containers
from google.protobuf.internal import enum_type_wrapper as _enum_type_wrapper

from graspd.v1 import geometry_pb2 as _geometry_pb2
from graspd.v1 import grasp_pb2 as _grasp_pb2
from graspd.v1 import hand_pb2 as _hand_pb2
from graspd.v1 import point_cloud_pb2 as _point_cloud_pb2

DESCRIPTOR: _descriptor.FileDescriptor

class ImageRepresentation(int, metaclass=_enum_type_wrapper.EnumTypeWrapper):
    __slots__ = ()
    IMAGE_REPRESENTATION_UNSPECIFIED: _ClassVar[ImageRepresentation]
    IMAGE_REPRESENTATION_CHANNELS_15: _ClassVar[ImageRepresentation]
    IMAGE_REPRESENTATION_CHANNELS_12: _ClassVar[ImageRepresentation]
    IMAGE_REPRESENTATION_CHANNELS_3: _ClassVar[ImageRepresentation]
    IMAGE_REPRESENTATION_KAPPLER: _ClassVar[ImageRepresentation]

IMAGE_REPRESENTATION_UNSPECIFIED: ImageRepresentation
IMAGE_REPRESENTATION_CHANNELS_15: ImageRepresentation
IMAGE_REPRESENTATION_CHANNELS_12: ImageRepresentation
IMAGE_REPRESENTATION_CHANNELS_3: ImageRepresentation
IMAGE_REPRESENTATION_KAPPLER: ImageRepresentation

class GraspRegion(_message.Message):
    __slots__ = ("box", "point_indices", "sample_points")
    POINT_INDICES_FIELD_NUMBER: _ClassVar[int]
    SAMPLE_POINTS_FIELD_NUMBER: _ClassVar[int]
    BOX_FIELD_NUMBER: _ClassVar[int]
    point_indices: PointIndices
    sample_points: SamplePoints
    box: _geometry_pb2.Box
    def __init__(
        self,
        point_indices: PointIndices | _Mapping | None = ...,
        sample_points: SamplePoints | _Mapping | None = ...,
        box: _geometry_pb2.Box | _Mapping | None = ...,
    ) -> None: ...

class PointIndices(_message.Message):
    __slots__ = ("indices",)
    INDICES_FIELD_NUMBER: _ClassVar[int]
    indices: _containers.RepeatedScalarFieldContainer[int]
    def __init__(self, indices: _Iterable[int] | None = ...) -> None: ...

class SamplePoints(_message.Message):
    __slots__ = ("points",)
    POINTS_FIELD_NUMBER: _ClassVar[int]
    points: _containers.RepeatedCompositeFieldContainer[_geometry_pb2.Vector3]
    def __init__(
        self, points: _Iterable[_geometry_pb2.Vector3 | _Mapping] | None = ...
    ) -> None: ...

class DetectionParams(_message.Message):
    __slots__ = (
        "check_behind_hand",
        "cluster_grasps",
        "cluster_min_inliers",
        "max_aperture_m",
        "max_grasps",
        "min_aperture_m",
        "min_score",
        "mirror_average",
        "num_orientations",
        "num_samples",
        "representation",
        "sample_above_plane_m",
        "seed",
        "voxel_size_m",
        "workspace",
    )
    NUM_SAMPLES_FIELD_NUMBER: _ClassVar[int]
    NUM_ORIENTATIONS_FIELD_NUMBER: _ClassVar[int]
    REPRESENTATION_FIELD_NUMBER: _ClassVar[int]
    MIN_SCORE_FIELD_NUMBER: _ClassVar[int]
    MAX_GRASPS_FIELD_NUMBER: _ClassVar[int]
    CLUSTER_GRASPS_FIELD_NUMBER: _ClassVar[int]
    CLUSTER_MIN_INLIERS_FIELD_NUMBER: _ClassVar[int]
    SEED_FIELD_NUMBER: _ClassVar[int]
    WORKSPACE_FIELD_NUMBER: _ClassVar[int]
    VOXEL_SIZE_M_FIELD_NUMBER: _ClassVar[int]
    CHECK_BEHIND_HAND_FIELD_NUMBER: _ClassVar[int]
    MIN_APERTURE_M_FIELD_NUMBER: _ClassVar[int]
    MAX_APERTURE_M_FIELD_NUMBER: _ClassVar[int]
    SAMPLE_ABOVE_PLANE_M_FIELD_NUMBER: _ClassVar[int]
    MIRROR_AVERAGE_FIELD_NUMBER: _ClassVar[int]
    num_samples: int
    num_orientations: int
    representation: ImageRepresentation
    min_score: float
    max_grasps: int
    cluster_grasps: bool
    cluster_min_inliers: int
    seed: int
    workspace: _geometry_pb2.Box
    voxel_size_m: float
    check_behind_hand: bool
    min_aperture_m: float
    max_aperture_m: float
    sample_above_plane_m: float
    mirror_average: bool
    def __init__(
        self,
        num_samples: int | None = ...,
        num_orientations: int | None = ...,
        representation: ImageRepresentation | str | None = ...,
        min_score: float | None = ...,
        max_grasps: int | None = ...,
        cluster_grasps: bool | None = ...,
        cluster_min_inliers: int | None = ...,
        seed: int | None = ...,
        workspace: _geometry_pb2.Box | _Mapping | None = ...,
        voxel_size_m: float | None = ...,
        check_behind_hand: bool | None = ...,
        min_aperture_m: float | None = ...,
        max_aperture_m: float | None = ...,
        sample_above_plane_m: float | None = ...,
        mirror_average: bool | None = ...,
    ) -> None: ...

class DetectGraspsRequest(_message.Message):
    __slots__ = ("cloud", "hand", "params", "region")
    CLOUD_FIELD_NUMBER: _ClassVar[int]
    REGION_FIELD_NUMBER: _ClassVar[int]
    HAND_FIELD_NUMBER: _ClassVar[int]
    PARAMS_FIELD_NUMBER: _ClassVar[int]
    cloud: _point_cloud_pb2.SensedCloud
    region: GraspRegion
    hand: _hand_pb2.HandGeometry
    params: DetectionParams
    def __init__(
        self,
        cloud: _point_cloud_pb2.SensedCloud | _Mapping | None = ...,
        region: GraspRegion | _Mapping | None = ...,
        hand: _hand_pb2.HandGeometry | _Mapping | None = ...,
        params: DetectionParams | _Mapping | None = ...,
    ) -> None: ...

class DetectionStats(_message.Message):
    __slots__ = ("candidate_count", "model", "points_used", "stage_seconds", "total_seconds")
    class StageSecondsEntry(_message.Message):
        __slots__ = ("key", "value")
        KEY_FIELD_NUMBER: _ClassVar[int]
        VALUE_FIELD_NUMBER: _ClassVar[int]
        key: str
        value: float
        def __init__(self, key: str | None = ..., value: float | None = ...) -> None: ...

    POINTS_USED_FIELD_NUMBER: _ClassVar[int]
    CANDIDATE_COUNT_FIELD_NUMBER: _ClassVar[int]
    STAGE_SECONDS_FIELD_NUMBER: _ClassVar[int]
    TOTAL_SECONDS_FIELD_NUMBER: _ClassVar[int]
    MODEL_FIELD_NUMBER: _ClassVar[int]
    points_used: int
    candidate_count: int
    stage_seconds: _containers.ScalarMap[str, float]
    total_seconds: float
    model: str
    def __init__(
        self,
        points_used: int | None = ...,
        candidate_count: int | None = ...,
        stage_seconds: _Mapping[str, float] | None = ...,
        total_seconds: float | None = ...,
        model: str | None = ...,
    ) -> None: ...

class DetectGraspsResponse(_message.Message):
    __slots__ = ("frame_id", "grasps", "stats")
    GRASPS_FIELD_NUMBER: _ClassVar[int]
    FRAME_ID_FIELD_NUMBER: _ClassVar[int]
    STATS_FIELD_NUMBER: _ClassVar[int]
    grasps: _containers.RepeatedCompositeFieldContainer[_grasp_pb2.Grasp]
    frame_id: str
    stats: DetectionStats
    def __init__(
        self,
        grasps: _Iterable[_grasp_pb2.Grasp | _Mapping] | None = ...,
        frame_id: str | None = ...,
        stats: DetectionStats | _Mapping | None = ...,
    ) -> None: ...

class BatchDetectGraspsRequest(_message.Message):
    __slots__ = ("requests",)
    REQUESTS_FIELD_NUMBER: _ClassVar[int]
    requests: _containers.RepeatedCompositeFieldContainer[DetectGraspsRequest]
    def __init__(
        self, requests: _Iterable[DetectGraspsRequest | _Mapping] | None = ...
    ) -> None: ...

class BatchDetectGraspsResponse(_message.Message):
    __slots__ = ("responses",)
    RESPONSES_FIELD_NUMBER: _ClassVar[int]
    responses: _containers.RepeatedCompositeFieldContainer[DetectGraspsResponse]
    def __init__(
        self, responses: _Iterable[DetectGraspsResponse | _Mapping] | None = ...
    ) -> None: ...
