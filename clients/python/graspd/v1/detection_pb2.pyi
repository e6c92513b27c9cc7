from graspd.v1 import geometry_pb2 as _geometry_pb2
from graspd.v1 import grasp_pb2 as _grasp_pb2
from graspd.v1 import hand_pb2 as _hand_pb2
from graspd.v1 import image_pb2 as _image_pb2
from graspd.v1 import point_cloud_pb2 as _point_cloud_pb2
from google.protobuf.internal import containers as _containers
from google.protobuf.internal import enum_type_wrapper as _enum_type_wrapper
from google.protobuf import descriptor as _descriptor
from google.protobuf import message as _message
from collections.abc import Iterable as _Iterable, Mapping as _Mapping
from typing import ClassVar as _ClassVar, Optional as _Optional, Union as _Union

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
    __slots__ = ("point_indices", "sample_points", "box", "mask")
    POINT_INDICES_FIELD_NUMBER: _ClassVar[int]
    SAMPLE_POINTS_FIELD_NUMBER: _ClassVar[int]
    BOX_FIELD_NUMBER: _ClassVar[int]
    MASK_FIELD_NUMBER: _ClassVar[int]
    point_indices: PointIndices
    sample_points: SamplePoints
    box: _geometry_pb2.Box
    mask: ImageMask
    def __init__(self, point_indices: _Optional[_Union[PointIndices, _Mapping]] = ..., sample_points: _Optional[_Union[SamplePoints, _Mapping]] = ..., box: _Optional[_Union[_geometry_pb2.Box, _Mapping]] = ..., mask: _Optional[_Union[ImageMask, _Mapping]] = ...) -> None: ...

class ImageMask(_message.Message):
    __slots__ = ("mask", "depth_image_index")
    MASK_FIELD_NUMBER: _ClassVar[int]
    DEPTH_IMAGE_INDEX_FIELD_NUMBER: _ClassVar[int]
    mask: _image_pb2.Image
    depth_image_index: int
    def __init__(self, mask: _Optional[_Union[_image_pb2.Image, _Mapping]] = ..., depth_image_index: _Optional[int] = ...) -> None: ...

class PointIndices(_message.Message):
    __slots__ = ("indices",)
    INDICES_FIELD_NUMBER: _ClassVar[int]
    indices: _containers.RepeatedScalarFieldContainer[int]
    def __init__(self, indices: _Optional[_Iterable[int]] = ...) -> None: ...

class SamplePoints(_message.Message):
    __slots__ = ("points",)
    POINTS_FIELD_NUMBER: _ClassVar[int]
    points: _containers.RepeatedCompositeFieldContainer[_geometry_pb2.Vector3]
    def __init__(self, points: _Optional[_Iterable[_Union[_geometry_pb2.Vector3, _Mapping]]] = ...) -> None: ...

class DetectionParams(_message.Message):
    __slots__ = ("num_samples", "num_orientations", "representation", "min_score", "max_grasps", "cluster_grasps", "cluster_min_inliers", "seed", "workspace", "voxel_size_m", "check_behind_hand", "min_aperture_m", "max_aperture_m", "sample_above_plane_m", "mirror_average", "tabletop")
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
    TABLETOP_FIELD_NUMBER: _ClassVar[int]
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
    tabletop: bool
    def __init__(self, num_samples: _Optional[int] = ..., num_orientations: _Optional[int] = ..., representation: _Optional[_Union[ImageRepresentation, str]] = ..., min_score: _Optional[float] = ..., max_grasps: _Optional[int] = ..., cluster_grasps: _Optional[bool] = ..., cluster_min_inliers: _Optional[int] = ..., seed: _Optional[int] = ..., workspace: _Optional[_Union[_geometry_pb2.Box, _Mapping]] = ..., voxel_size_m: _Optional[float] = ..., check_behind_hand: _Optional[bool] = ..., min_aperture_m: _Optional[float] = ..., max_aperture_m: _Optional[float] = ..., sample_above_plane_m: _Optional[float] = ..., mirror_average: _Optional[bool] = ..., tabletop: _Optional[bool] = ...) -> None: ...

class DetectGraspsRequest(_message.Message):
    __slots__ = ("cloud", "region", "hand", "params", "depth_images", "frame_id")
    CLOUD_FIELD_NUMBER: _ClassVar[int]
    REGION_FIELD_NUMBER: _ClassVar[int]
    HAND_FIELD_NUMBER: _ClassVar[int]
    PARAMS_FIELD_NUMBER: _ClassVar[int]
    DEPTH_IMAGES_FIELD_NUMBER: _ClassVar[int]
    FRAME_ID_FIELD_NUMBER: _ClassVar[int]
    cloud: _point_cloud_pb2.SensedCloud
    region: GraspRegion
    hand: _hand_pb2.HandGeometry
    params: DetectionParams
    depth_images: _containers.RepeatedCompositeFieldContainer[_image_pb2.DepthImage]
    frame_id: str
    def __init__(self, cloud: _Optional[_Union[_point_cloud_pb2.SensedCloud, _Mapping]] = ..., region: _Optional[_Union[GraspRegion, _Mapping]] = ..., hand: _Optional[_Union[_hand_pb2.HandGeometry, _Mapping]] = ..., params: _Optional[_Union[DetectionParams, _Mapping]] = ..., depth_images: _Optional[_Iterable[_Union[_image_pb2.DepthImage, _Mapping]]] = ..., frame_id: _Optional[str] = ...) -> None: ...

class DetectionStats(_message.Message):
    __slots__ = ("points_used", "candidate_count", "stage_seconds", "total_seconds", "model", "region_points")
    class StageSecondsEntry(_message.Message):
        __slots__ = ("key", "value")
        KEY_FIELD_NUMBER: _ClassVar[int]
        VALUE_FIELD_NUMBER: _ClassVar[int]
        key: str
        value: float
        def __init__(self, key: _Optional[str] = ..., value: _Optional[float] = ...) -> None: ...
    POINTS_USED_FIELD_NUMBER: _ClassVar[int]
    CANDIDATE_COUNT_FIELD_NUMBER: _ClassVar[int]
    STAGE_SECONDS_FIELD_NUMBER: _ClassVar[int]
    TOTAL_SECONDS_FIELD_NUMBER: _ClassVar[int]
    MODEL_FIELD_NUMBER: _ClassVar[int]
    REGION_POINTS_FIELD_NUMBER: _ClassVar[int]
    points_used: int
    candidate_count: int
    stage_seconds: _containers.ScalarMap[str, float]
    total_seconds: float
    model: str
    region_points: int
    def __init__(self, points_used: _Optional[int] = ..., candidate_count: _Optional[int] = ..., stage_seconds: _Optional[_Mapping[str, float]] = ..., total_seconds: _Optional[float] = ..., model: _Optional[str] = ..., region_points: _Optional[int] = ...) -> None: ...

class SupportPlane(_message.Message):
    __slots__ = ("normal", "offset_m", "inlier_fraction")
    NORMAL_FIELD_NUMBER: _ClassVar[int]
    OFFSET_M_FIELD_NUMBER: _ClassVar[int]
    INLIER_FRACTION_FIELD_NUMBER: _ClassVar[int]
    normal: _geometry_pb2.Vector3
    offset_m: float
    inlier_fraction: float
    def __init__(self, normal: _Optional[_Union[_geometry_pb2.Vector3, _Mapping]] = ..., offset_m: _Optional[float] = ..., inlier_fraction: _Optional[float] = ...) -> None: ...

class ObjectCluster(_message.Message):
    __slots__ = ("point_count", "centroid", "bounds")
    POINT_COUNT_FIELD_NUMBER: _ClassVar[int]
    CENTROID_FIELD_NUMBER: _ClassVar[int]
    BOUNDS_FIELD_NUMBER: _ClassVar[int]
    point_count: int
    centroid: _geometry_pb2.Vector3
    bounds: _geometry_pb2.Box
    def __init__(self, point_count: _Optional[int] = ..., centroid: _Optional[_Union[_geometry_pb2.Vector3, _Mapping]] = ..., bounds: _Optional[_Union[_geometry_pb2.Box, _Mapping]] = ...) -> None: ...

class TabletopScene(_message.Message):
    __slots__ = ("plane", "clusters")
    PLANE_FIELD_NUMBER: _ClassVar[int]
    CLUSTERS_FIELD_NUMBER: _ClassVar[int]
    plane: SupportPlane
    clusters: _containers.RepeatedCompositeFieldContainer[ObjectCluster]
    def __init__(self, plane: _Optional[_Union[SupportPlane, _Mapping]] = ..., clusters: _Optional[_Iterable[_Union[ObjectCluster, _Mapping]]] = ...) -> None: ...

class DetectGraspsResponse(_message.Message):
    __slots__ = ("grasps", "frame_id", "stats", "tabletop")
    GRASPS_FIELD_NUMBER: _ClassVar[int]
    FRAME_ID_FIELD_NUMBER: _ClassVar[int]
    STATS_FIELD_NUMBER: _ClassVar[int]
    TABLETOP_FIELD_NUMBER: _ClassVar[int]
    grasps: _containers.RepeatedCompositeFieldContainer[_grasp_pb2.Grasp]
    frame_id: str
    stats: DetectionStats
    tabletop: TabletopScene
    def __init__(self, grasps: _Optional[_Iterable[_Union[_grasp_pb2.Grasp, _Mapping]]] = ..., frame_id: _Optional[str] = ..., stats: _Optional[_Union[DetectionStats, _Mapping]] = ..., tabletop: _Optional[_Union[TabletopScene, _Mapping]] = ...) -> None: ...

class BatchDetectGraspsRequest(_message.Message):
    __slots__ = ("requests",)
    REQUESTS_FIELD_NUMBER: _ClassVar[int]
    requests: _containers.RepeatedCompositeFieldContainer[DetectGraspsRequest]
    def __init__(self, requests: _Optional[_Iterable[_Union[DetectGraspsRequest, _Mapping]]] = ...) -> None: ...

class BatchDetectGraspsResponse(_message.Message):
    __slots__ = ("responses",)
    RESPONSES_FIELD_NUMBER: _ClassVar[int]
    responses: _containers.RepeatedCompositeFieldContainer[DetectGraspsResponse]
    def __init__(self, responses: _Optional[_Iterable[_Union[DetectGraspsResponse, _Mapping]]] = ...) -> None: ...
