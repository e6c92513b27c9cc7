from collections.abc import Iterable as _Iterable
from collections.abc import Mapping as _Mapping
from typing import ClassVar as _ClassVar

from google.protobuf import descriptor as _descriptor
from google.protobuf import message as _message
from google.protobuf.internal import containers as _containers
from google.protobuf.internal import enum_type_wrapper as _enum_type_wrapper

from graspd.v1 import geometry_pb2 as _geometry_pb2
from graspd.v1 import joints_pb2 as _joints_pb2
from graspd.v1 import planning_pb2 as _planning_pb2
from graspd.v1 import point_cloud_pb2 as _point_cloud_pb2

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
    __slots__ = ("category", "id", "in_tray", "name", "pose")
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
    def __init__(
        self,
        id: int | None = ...,
        name: str | None = ...,
        category: str | None = ...,
        pose: _geometry_pb2.Pose | _Mapping | None = ...,
        in_tray: bool | None = ...,
    ) -> None: ...

class ResetSceneRequest(_message.Message):
    __slots__ = ("keep_poured_poses", "object_names", "seed", "session_id")
    SEED_FIELD_NUMBER: _ClassVar[int]
    OBJECT_NAMES_FIELD_NUMBER: _ClassVar[int]
    SESSION_ID_FIELD_NUMBER: _ClassVar[int]
    KEEP_POURED_POSES_FIELD_NUMBER: _ClassVar[int]
    seed: int
    object_names: _containers.RepeatedScalarFieldContainer[str]
    session_id: str
    keep_poured_poses: bool
    def __init__(
        self,
        seed: int | None = ...,
        object_names: _Iterable[str] | None = ...,
        session_id: str | None = ...,
        keep_poured_poses: bool | None = ...,
    ) -> None: ...

class ResetSceneResponse(_message.Message):
    __slots__ = ("objects", "righted_object_ids", "seconds", "session_id")
    SESSION_ID_FIELD_NUMBER: _ClassVar[int]
    OBJECTS_FIELD_NUMBER: _ClassVar[int]
    SECONDS_FIELD_NUMBER: _ClassVar[int]
    RIGHTED_OBJECT_IDS_FIELD_NUMBER: _ClassVar[int]
    session_id: str
    objects: _containers.RepeatedCompositeFieldContainer[SceneObject]
    seconds: float
    righted_object_ids: _containers.RepeatedScalarFieldContainer[int]
    def __init__(
        self,
        session_id: str | None = ...,
        objects: _Iterable[SceneObject | _Mapping] | None = ...,
        seconds: float | None = ...,
        righted_object_ids: _Iterable[int] | None = ...,
    ) -> None: ...

class EndSessionRequest(_message.Message):
    __slots__ = ("session_id",)
    SESSION_ID_FIELD_NUMBER: _ClassVar[int]
    session_id: str
    def __init__(self, session_id: str | None = ...) -> None: ...

class EndSessionResponse(_message.Message):
    __slots__ = ("ended",)
    ENDED_FIELD_NUMBER: _ClassVar[int]
    ended: bool
    def __init__(self, ended: bool | None = ...) -> None: ...

class CaptureRequest(_message.Message):
    __slots__ = ("mode", "noise_free", "session_id")
    SESSION_ID_FIELD_NUMBER: _ClassVar[int]
    MODE_FIELD_NUMBER: _ClassVar[int]
    NOISE_FREE_FIELD_NUMBER: _ClassVar[int]
    session_id: str
    mode: CaptureMode
    noise_free: bool
    def __init__(
        self,
        session_id: str | None = ...,
        mode: CaptureMode | str | None = ...,
        noise_free: bool | None = ...,
    ) -> None: ...

class CaptureResponse(_message.Message):
    __slots__ = ("cloud", "seconds")
    CLOUD_FIELD_NUMBER: _ClassVar[int]
    SECONDS_FIELD_NUMBER: _ClassVar[int]
    cloud: _point_cloud_pb2.SensedCloud
    seconds: float
    def __init__(
        self,
        cloud: _point_cloud_pb2.SensedCloud | _Mapping | None = ...,
        seconds: float | None = ...,
    ) -> None: ...

class ExecutePlanRequest(_message.Message):
    __slots__ = ("plan", "session_id")
    SESSION_ID_FIELD_NUMBER: _ClassVar[int]
    PLAN_FIELD_NUMBER: _ClassVar[int]
    session_id: str
    plan: _planning_pb2.GraspPlan
    def __init__(
        self, session_id: str | None = ..., plan: _planning_pb2.GraspPlan | _Mapping | None = ...
    ) -> None: ...

class ExecutePlanResponse(_message.Message):
    __slots__ = (
        "collided_with",
        "collision_detail",
        "failure_cause",
        "object_id",
        "object_name",
        "removed_object_ids",
        "seconds",
        "simulated_seconds",
        "success",
    )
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
    def __init__(
        self,
        success: bool | None = ...,
        failure_cause: FailureCause | str | None = ...,
        object_id: int | None = ...,
        object_name: str | None = ...,
        removed_object_ids: _Iterable[int] | None = ...,
        seconds: float | None = ...,
        simulated_seconds: float | None = ...,
        collided_with: str | None = ...,
        collision_detail: str | None = ...,
    ) -> None: ...

class GetStateRequest(_message.Message):
    __slots__ = ()
    def __init__(self) -> None: ...

class GetStateResponse(_message.Message):
    __slots__ = ("joint_state", "objects", "seed", "session_id")
    OBJECTS_FIELD_NUMBER: _ClassVar[int]
    JOINT_STATE_FIELD_NUMBER: _ClassVar[int]
    SEED_FIELD_NUMBER: _ClassVar[int]
    SESSION_ID_FIELD_NUMBER: _ClassVar[int]
    objects: _containers.RepeatedCompositeFieldContainer[SceneObject]
    joint_state: _joints_pb2.JointState
    seed: int
    session_id: str
    def __init__(
        self,
        objects: _Iterable[SceneObject | _Mapping] | None = ...,
        joint_state: _joints_pb2.JointState | _Mapping | None = ...,
        seed: int | None = ...,
        session_id: str | None = ...,
    ) -> None: ...

class RenderRequest(_message.Message):
    __slots__ = ("eye", "height_px", "target", "width_px")
    EYE_FIELD_NUMBER: _ClassVar[int]
    TARGET_FIELD_NUMBER: _ClassVar[int]
    WIDTH_PX_FIELD_NUMBER: _ClassVar[int]
    HEIGHT_PX_FIELD_NUMBER: _ClassVar[int]
    eye: _geometry_pb2.Vector3
    target: _geometry_pb2.Vector3
    width_px: int
    height_px: int
    def __init__(
        self,
        eye: _geometry_pb2.Vector3 | _Mapping | None = ...,
        target: _geometry_pb2.Vector3 | _Mapping | None = ...,
        width_px: int | None = ...,
        height_px: int | None = ...,
    ) -> None: ...

class RenderResponse(_message.Message):
    __slots__ = ("png",)
    PNG_FIELD_NUMBER: _ClassVar[int]
    png: bytes
    def __init__(self, png: bytes | None = ...) -> None: ...
