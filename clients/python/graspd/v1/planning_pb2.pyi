from graspd.v1 import geometry_pb2 as _geometry_pb2
from graspd.v1 import grasp_pb2 as _grasp_pb2
from graspd.v1 import joints_pb2 as _joints_pb2
from graspd.v1 import point_cloud_pb2 as _point_cloud_pb2
from google.protobuf.internal import containers as _containers
from google.protobuf.internal import enum_type_wrapper as _enum_type_wrapper
from google.protobuf import descriptor as _descriptor
from google.protobuf import message as _message
from collections.abc import Iterable as _Iterable, Mapping as _Mapping
from typing import ClassVar as _ClassVar, Optional as _Optional, Union as _Union

DESCRIPTOR: _descriptor.FileDescriptor

class PruneReason(int, metaclass=_enum_type_wrapper.EnumTypeWrapper):
    __slots__ = ()
    PRUNE_REASON_UNSPECIFIED: _ClassVar[PruneReason]
    PRUNE_REASON_WIDTH: _ClassVar[PruneReason]
    PRUNE_REASON_PAD_SPAN: _ClassVar[PruneReason]
    PRUNE_REASON_TAPER: _ClassVar[PruneReason]
    PRUNE_REASON_NO_IK: _ClassVar[PruneReason]
    PRUNE_REASON_JOINT_LIMITS: _ClassVar[PruneReason]
    PRUNE_REASON_GRIPPER_COLLISION: _ClassVar[PruneReason]
    PRUNE_REASON_CLOSING_COLLISION: _ClassVar[PruneReason]
    PRUNE_REASON_NO_APPROACH: _ClassVar[PruneReason]
    PRUNE_REASON_ARM_COLLISION: _ClassVar[PruneReason]
PRUNE_REASON_UNSPECIFIED: PruneReason
PRUNE_REASON_WIDTH: PruneReason
PRUNE_REASON_PAD_SPAN: PruneReason
PRUNE_REASON_TAPER: PruneReason
PRUNE_REASON_NO_IK: PruneReason
PRUNE_REASON_JOINT_LIMITS: PruneReason
PRUNE_REASON_GRIPPER_COLLISION: PruneReason
PRUNE_REASON_CLOSING_COLLISION: PruneReason
PRUNE_REASON_NO_APPROACH: PruneReason
PRUNE_REASON_ARM_COLLISION: PruneReason

class PlannerParams(_message.Message):
    __slots__ = ("joint_limit_margin_rad", "min_width_m", "max_width_m", "pre_grasp_distance_m", "lift_height_m", "max_plans", "averaging_distance_m", "averaging_angle_rad", "weight_height", "weight_width", "weight_verticality", "weight_cspace_distance", "weight_score", "weight_lever_arm")
    JOINT_LIMIT_MARGIN_RAD_FIELD_NUMBER: _ClassVar[int]
    MIN_WIDTH_M_FIELD_NUMBER: _ClassVar[int]
    MAX_WIDTH_M_FIELD_NUMBER: _ClassVar[int]
    PRE_GRASP_DISTANCE_M_FIELD_NUMBER: _ClassVar[int]
    LIFT_HEIGHT_M_FIELD_NUMBER: _ClassVar[int]
    MAX_PLANS_FIELD_NUMBER: _ClassVar[int]
    AVERAGING_DISTANCE_M_FIELD_NUMBER: _ClassVar[int]
    AVERAGING_ANGLE_RAD_FIELD_NUMBER: _ClassVar[int]
    WEIGHT_HEIGHT_FIELD_NUMBER: _ClassVar[int]
    WEIGHT_WIDTH_FIELD_NUMBER: _ClassVar[int]
    WEIGHT_VERTICALITY_FIELD_NUMBER: _ClassVar[int]
    WEIGHT_CSPACE_DISTANCE_FIELD_NUMBER: _ClassVar[int]
    WEIGHT_SCORE_FIELD_NUMBER: _ClassVar[int]
    WEIGHT_LEVER_ARM_FIELD_NUMBER: _ClassVar[int]
    joint_limit_margin_rad: float
    min_width_m: float
    max_width_m: float
    pre_grasp_distance_m: float
    lift_height_m: float
    max_plans: int
    averaging_distance_m: float
    averaging_angle_rad: float
    weight_height: float
    weight_width: float
    weight_verticality: float
    weight_cspace_distance: float
    weight_score: float
    weight_lever_arm: float
    def __init__(self, joint_limit_margin_rad: _Optional[float] = ..., min_width_m: _Optional[float] = ..., max_width_m: _Optional[float] = ..., pre_grasp_distance_m: _Optional[float] = ..., lift_height_m: _Optional[float] = ..., max_plans: _Optional[int] = ..., averaging_distance_m: _Optional[float] = ..., averaging_angle_rad: _Optional[float] = ..., weight_height: _Optional[float] = ..., weight_width: _Optional[float] = ..., weight_verticality: _Optional[float] = ..., weight_cspace_distance: _Optional[float] = ..., weight_score: _Optional[float] = ..., weight_lever_arm: _Optional[float] = ...) -> None: ...

class PlanGraspsRequest(_message.Message):
    __slots__ = ("grasps", "cloud", "joint_state", "params", "robot")
    GRASPS_FIELD_NUMBER: _ClassVar[int]
    CLOUD_FIELD_NUMBER: _ClassVar[int]
    JOINT_STATE_FIELD_NUMBER: _ClassVar[int]
    PARAMS_FIELD_NUMBER: _ClassVar[int]
    ROBOT_FIELD_NUMBER: _ClassVar[int]
    grasps: _containers.RepeatedCompositeFieldContainer[_grasp_pb2.Grasp]
    cloud: _point_cloud_pb2.PointCloud
    joint_state: _joints_pb2.JointState
    params: PlannerParams
    robot: str
    def __init__(self, grasps: _Optional[_Iterable[_Union[_grasp_pb2.Grasp, _Mapping]]] = ..., cloud: _Optional[_Union[_point_cloud_pb2.PointCloud, _Mapping]] = ..., joint_state: _Optional[_Union[_joints_pb2.JointState, _Mapping]] = ..., params: _Optional[_Union[PlannerParams, _Mapping]] = ..., robot: _Optional[str] = ...) -> None: ...

class UtilityTerms(_message.Message):
    __slots__ = ("height_m", "width_m", "approach_angle_rad", "cspace_distance_rad", "score", "lever_arm_m")
    HEIGHT_M_FIELD_NUMBER: _ClassVar[int]
    WIDTH_M_FIELD_NUMBER: _ClassVar[int]
    APPROACH_ANGLE_RAD_FIELD_NUMBER: _ClassVar[int]
    CSPACE_DISTANCE_RAD_FIELD_NUMBER: _ClassVar[int]
    SCORE_FIELD_NUMBER: _ClassVar[int]
    LEVER_ARM_M_FIELD_NUMBER: _ClassVar[int]
    height_m: float
    width_m: float
    approach_angle_rad: float
    cspace_distance_rad: float
    score: float
    lever_arm_m: float
    def __init__(self, height_m: _Optional[float] = ..., width_m: _Optional[float] = ..., approach_angle_rad: _Optional[float] = ..., cspace_distance_rad: _Optional[float] = ..., score: _Optional[float] = ..., lever_arm_m: _Optional[float] = ...) -> None: ...

class GraspPlan(_message.Message):
    __slots__ = ("grasp_index", "grasp", "pre_grasp", "grasp_joints", "lift", "utility", "terms", "gripper_pose", "pad_depth_m")
    GRASP_INDEX_FIELD_NUMBER: _ClassVar[int]
    GRASP_FIELD_NUMBER: _ClassVar[int]
    PRE_GRASP_FIELD_NUMBER: _ClassVar[int]
    GRASP_JOINTS_FIELD_NUMBER: _ClassVar[int]
    LIFT_FIELD_NUMBER: _ClassVar[int]
    UTILITY_FIELD_NUMBER: _ClassVar[int]
    TERMS_FIELD_NUMBER: _ClassVar[int]
    GRIPPER_POSE_FIELD_NUMBER: _ClassVar[int]
    PAD_DEPTH_M_FIELD_NUMBER: _ClassVar[int]
    grasp_index: int
    grasp: _grasp_pb2.Grasp
    pre_grasp: _joints_pb2.JointState
    grasp_joints: _joints_pb2.JointState
    lift: _joints_pb2.JointState
    utility: float
    terms: UtilityTerms
    gripper_pose: _geometry_pb2.Pose
    pad_depth_m: float
    def __init__(self, grasp_index: _Optional[int] = ..., grasp: _Optional[_Union[_grasp_pb2.Grasp, _Mapping]] = ..., pre_grasp: _Optional[_Union[_joints_pb2.JointState, _Mapping]] = ..., grasp_joints: _Optional[_Union[_joints_pb2.JointState, _Mapping]] = ..., lift: _Optional[_Union[_joints_pb2.JointState, _Mapping]] = ..., utility: _Optional[float] = ..., terms: _Optional[_Union[UtilityTerms, _Mapping]] = ..., gripper_pose: _Optional[_Union[_geometry_pb2.Pose, _Mapping]] = ..., pad_depth_m: _Optional[float] = ...) -> None: ...

class PruneCounts(_message.Message):
    __slots__ = ("width", "no_ik", "joint_limits", "collision")
    WIDTH_FIELD_NUMBER: _ClassVar[int]
    NO_IK_FIELD_NUMBER: _ClassVar[int]
    JOINT_LIMITS_FIELD_NUMBER: _ClassVar[int]
    COLLISION_FIELD_NUMBER: _ClassVar[int]
    width: int
    no_ik: int
    joint_limits: int
    collision: int
    def __init__(self, width: _Optional[int] = ..., no_ik: _Optional[int] = ..., joint_limits: _Optional[int] = ..., collision: _Optional[int] = ...) -> None: ...

class PlanGraspsResponse(_message.Message):
    __slots__ = ("plans", "pruned", "seconds", "reasons", "robot")
    PLANS_FIELD_NUMBER: _ClassVar[int]
    PRUNED_FIELD_NUMBER: _ClassVar[int]
    SECONDS_FIELD_NUMBER: _ClassVar[int]
    REASONS_FIELD_NUMBER: _ClassVar[int]
    ROBOT_FIELD_NUMBER: _ClassVar[int]
    plans: _containers.RepeatedCompositeFieldContainer[GraspPlan]
    pruned: PruneCounts
    seconds: float
    reasons: _containers.RepeatedScalarFieldContainer[PruneReason]
    robot: str
    def __init__(self, plans: _Optional[_Iterable[_Union[GraspPlan, _Mapping]]] = ..., pruned: _Optional[_Union[PruneCounts, _Mapping]] = ..., seconds: _Optional[float] = ..., reasons: _Optional[_Iterable[_Union[PruneReason, str]]] = ..., robot: _Optional[str] = ...) -> None: ...
