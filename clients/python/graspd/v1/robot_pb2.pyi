from graspd.v1 import geometry_pb2 as _geometry_pb2
from graspd.v1 import joints_pb2 as _joints_pb2
from graspd.v1 import planning_pb2 as _planning_pb2
from graspd.v1 import point_cloud_pb2 as _point_cloud_pb2
from google.protobuf.internal import containers as _containers
from google.protobuf.internal import enum_type_wrapper as _enum_type_wrapper
from google.protobuf import descriptor as _descriptor
from google.protobuf import message as _message
from collections.abc import Iterable as _Iterable, Mapping as _Mapping
from typing import ClassVar as _ClassVar, Optional as _Optional, Union as _Union

DESCRIPTOR: _descriptor.FileDescriptor

class CaptureMode(int, metaclass=_enum_type_wrapper.EnumTypeWrapper):
    __slots__ = ()
    CAPTURE_MODE_UNSPECIFIED: _ClassVar[CaptureMode]
    CAPTURE_MODE_PASSIVE: _ClassVar[CaptureMode]
    CAPTURE_MODE_ACTIVE: _ClassVar[CaptureMode]

class FailureCause(int, metaclass=_enum_type_wrapper.EnumTypeWrapper):
    __slots__ = ()
    FAILURE_CAUSE_UNSPECIFIED: _ClassVar[FailureCause]
    FAILURE_CAUSE_NO_CONTACT: _ClassVar[FailureCause]
    FAILURE_CAUSE_SLIPPED_OR_DROPPED: _ClassVar[FailureCause]
    FAILURE_CAUSE_COLLISION_BEFORE_CLOSING: _ClassVar[FailureCause]
    FAILURE_CAUSE_OBJECT_KNOCKED_OUT: _ClassVar[FailureCause]
CAPTURE_MODE_UNSPECIFIED: CaptureMode
CAPTURE_MODE_PASSIVE: CaptureMode
CAPTURE_MODE_ACTIVE: CaptureMode
FAILURE_CAUSE_UNSPECIFIED: FailureCause
FAILURE_CAUSE_NO_CONTACT: FailureCause
FAILURE_CAUSE_SLIPPED_OR_DROPPED: FailureCause
FAILURE_CAUSE_COLLISION_BEFORE_CLOSING: FailureCause
FAILURE_CAUSE_OBJECT_KNOCKED_OUT: FailureCause

class SceneObject(_message.Message):
    __slots__ = ("id", "name", "category", "pose", "in_tray")
    ID_FIELD_NUMBER: _ClassVar[int]
    NAME_FIELD_NUMBER: _ClassVar[int]
    CATEGORY_FIELD_NUMBER: _ClassVar[int]
    POSE_FIELD_NUMBER: _ClassVar[int]
    IN_TRAY_FIELD_NUMBER: _ClassVar[int]
    id: int
    name: str
    category: str
    pose: _geometry_pb2.Pose
    in_tray: bool
    def __init__(self, id: _Optional[int] = ..., name: _Optional[str] = ..., category: _Optional[str] = ..., pose: _Optional[_Union[_geometry_pb2.Pose, _Mapping]] = ..., in_tray: _Optional[bool] = ...) -> None: ...

class ResetSceneRequest(_message.Message):
    __slots__ = ("seed", "object_names", "session_id", "keep_poured_poses")
    SEED_FIELD_NUMBER: _ClassVar[int]
    OBJECT_NAMES_FIELD_NUMBER: _ClassVar[int]
    SESSION_ID_FIELD_NUMBER: _ClassVar[int]
    KEEP_POURED_POSES_FIELD_NUMBER: _ClassVar[int]
    seed: int
    object_names: _containers.RepeatedScalarFieldContainer[str]
    session_id: str
    keep_poured_poses: bool
    def __init__(self, seed: _Optional[int] = ..., object_names: _Optional[_Iterable[str]] = ..., session_id: _Optional[str] = ..., keep_poured_poses: _Optional[bool] = ...) -> None: ...

class ResetSceneResponse(_message.Message):
    __slots__ = ("session_id", "objects", "seconds", "righted_object_ids")
    SESSION_ID_FIELD_NUMBER: _ClassVar[int]
    OBJECTS_FIELD_NUMBER: _ClassVar[int]
    SECONDS_FIELD_NUMBER: _ClassVar[int]
    RIGHTED_OBJECT_IDS_FIELD_NUMBER: _ClassVar[int]
    session_id: str
    objects: _containers.RepeatedCompositeFieldContainer[SceneObject]
    seconds: float
    righted_object_ids: _containers.RepeatedScalarFieldContainer[int]
    def __init__(self, session_id: _Optional[str] = ..., objects: _Optional[_Iterable[_Union[SceneObject, _Mapping]]] = ..., seconds: _Optional[float] = ..., righted_object_ids: _Optional[_Iterable[int]] = ...) -> None: ...

class EndSessionRequest(_message.Message):
    __slots__ = ("session_id",)
    SESSION_ID_FIELD_NUMBER: _ClassVar[int]
    session_id: str
    def __init__(self, session_id: _Optional[str] = ...) -> None: ...

class EndSessionResponse(_message.Message):
    __slots__ = ("ended",)
    ENDED_FIELD_NUMBER: _ClassVar[int]
    ended: bool
    def __init__(self, ended: _Optional[bool] = ...) -> None: ...

class CaptureRequest(_message.Message):
    __slots__ = ("session_id", "mode", "noise_free")
    SESSION_ID_FIELD_NUMBER: _ClassVar[int]
    MODE_FIELD_NUMBER: _ClassVar[int]
    NOISE_FREE_FIELD_NUMBER: _ClassVar[int]
    session_id: str
    mode: CaptureMode
    noise_free: bool
    def __init__(self, session_id: _Optional[str] = ..., mode: _Optional[_Union[CaptureMode, str]] = ..., noise_free: _Optional[bool] = ...) -> None: ...

class CaptureResponse(_message.Message):
    __slots__ = ("cloud", "seconds")
    CLOUD_FIELD_NUMBER: _ClassVar[int]
    SECONDS_FIELD_NUMBER: _ClassVar[int]
    cloud: _point_cloud_pb2.SensedCloud
    seconds: float
    def __init__(self, cloud: _Optional[_Union[_point_cloud_pb2.SensedCloud, _Mapping]] = ..., seconds: _Optional[float] = ...) -> None: ...

class ExecutePlanRequest(_message.Message):
    __slots__ = ("session_id", "plan")
    SESSION_ID_FIELD_NUMBER: _ClassVar[int]
    PLAN_FIELD_NUMBER: _ClassVar[int]
    session_id: str
    plan: _planning_pb2.GraspPlan
    def __init__(self, session_id: _Optional[str] = ..., plan: _Optional[_Union[_planning_pb2.GraspPlan, _Mapping]] = ...) -> None: ...

class ExecutePlanResponse(_message.Message):
    __slots__ = ("success", "failure_cause", "object_id", "object_name", "removed_object_ids", "seconds", "simulated_seconds", "collided_with", "collision_detail")
    SUCCESS_FIELD_NUMBER: _ClassVar[int]
    FAILURE_CAUSE_FIELD_NUMBER: _ClassVar[int]
    OBJECT_ID_FIELD_NUMBER: _ClassVar[int]
    OBJECT_NAME_FIELD_NUMBER: _ClassVar[int]
    REMOVED_OBJECT_IDS_FIELD_NUMBER: _ClassVar[int]
    SECONDS_FIELD_NUMBER: _ClassVar[int]
    SIMULATED_SECONDS_FIELD_NUMBER: _ClassVar[int]
    COLLIDED_WITH_FIELD_NUMBER: _ClassVar[int]
    COLLISION_DETAIL_FIELD_NUMBER: _ClassVar[int]
    success: bool
    failure_cause: FailureCause
    object_id: int
    object_name: str
    removed_object_ids: _containers.RepeatedScalarFieldContainer[int]
    seconds: float
    simulated_seconds: float
    collided_with: str
    collision_detail: str
    def __init__(self, success: _Optional[bool] = ..., failure_cause: _Optional[_Union[FailureCause, str]] = ..., object_id: _Optional[int] = ..., object_name: _Optional[str] = ..., removed_object_ids: _Optional[_Iterable[int]] = ..., seconds: _Optional[float] = ..., simulated_seconds: _Optional[float] = ..., collided_with: _Optional[str] = ..., collision_detail: _Optional[str] = ...) -> None: ...

class GetStateRequest(_message.Message):
    __slots__ = ()
    def __init__(self) -> None: ...

class GetStateResponse(_message.Message):
    __slots__ = ("objects", "joint_state", "seed", "session_id")
    OBJECTS_FIELD_NUMBER: _ClassVar[int]
    JOINT_STATE_FIELD_NUMBER: _ClassVar[int]
    SEED_FIELD_NUMBER: _ClassVar[int]
    SESSION_ID_FIELD_NUMBER: _ClassVar[int]
    objects: _containers.RepeatedCompositeFieldContainer[SceneObject]
    joint_state: _joints_pb2.JointState
    seed: int
    session_id: str
    def __init__(self, objects: _Optional[_Iterable[_Union[SceneObject, _Mapping]]] = ..., joint_state: _Optional[_Union[_joints_pb2.JointState, _Mapping]] = ..., seed: _Optional[int] = ..., session_id: _Optional[str] = ...) -> None: ...

class RenderRequest(_message.Message):
    __slots__ = ("eye", "target", "width_px", "height_px")
    EYE_FIELD_NUMBER: _ClassVar[int]
    TARGET_FIELD_NUMBER: _ClassVar[int]
    WIDTH_PX_FIELD_NUMBER: _ClassVar[int]
    HEIGHT_PX_FIELD_NUMBER: _ClassVar[int]
    eye: _geometry_pb2.Vector3
    target: _geometry_pb2.Vector3
    width_px: int
    height_px: int
    def __init__(self, eye: _Optional[_Union[_geometry_pb2.Vector3, _Mapping]] = ..., target: _Optional[_Union[_geometry_pb2.Vector3, _Mapping]] = ..., width_px: _Optional[int] = ..., height_px: _Optional[int] = ...) -> None: ...

class RenderResponse(_message.Message):
    __slots__ = ("png",)
    PNG_FIELD_NUMBER: _ClassVar[int]
    png: bytes
    def __init__(self, png: _Optional[bytes] = ...) -> None: ...
