from collections.abc import Iterable as _Iterable
from collections.abc import Mapping as _Mapping
from typing import ClassVar as _ClassVar

from google.protobuf import descriptor as _descriptor
from google.protobuf import message as _message
from google.protobuf.internal import containers as _containers

from graspd.v1 import geometry_pb2 as _geometry_pb2
from graspd.v1 import grasp_pb2 as _grasp_pb2
from graspd.v1 import joints_pb2 as _joints_pb2
from graspd.v1 import point_cloud_pb2 as _point_cloud_pb2

DESCRIPTOR: _descriptor.FileDescriptor

class PlannerParams(_message.Message):
    __slots__ = (
        "averaging_angle_rad",
        "averaging_distance_m",
        "joint_limit_margin_rad",
        "lift_height_m",
        "max_plans",
        "max_width_m",
        "min_width_m",
        "pre_grasp_distance_m",
        "weight_cspace_distance",
        "weight_height",
        "weight_lever_arm",
        "weight_score",
        "weight_verticality",
        "weight_width",
    )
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
    def __init__(
        self,
        joint_limit_margin_rad: float | None = ...,
        min_width_m: float | None = ...,
        max_width_m: float | None = ...,
        pre_grasp_distance_m: float | None = ...,
        lift_height_m: float | None = ...,
        max_plans: int | None = ...,
        averaging_distance_m: float | None = ...,
        averaging_angle_rad: float | None = ...,
        weight_height: float | None = ...,
        weight_width: float | None = ...,
        weight_verticality: float | None = ...,
        weight_cspace_distance: float | None = ...,
        weight_score: float | None = ...,
        weight_lever_arm: float | None = ...,
    ) -> None: ...

class PlanGraspsRequest(_message.Message):
    __slots__ = ("cloud", "grasps", "joint_state", "params")
    GRASPS_FIELD_NUMBER: _ClassVar[int]
    CLOUD_FIELD_NUMBER: _ClassVar[int]
    JOINT_STATE_FIELD_NUMBER: _ClassVar[int]
    PARAMS_FIELD_NUMBER: _ClassVar[int]
    grasps: _containers.RepeatedCompositeFieldContainer[_grasp_pb2.Grasp]
    cloud: _point_cloud_pb2.PointCloud
    joint_state: _joints_pb2.JointState
    params: PlannerParams
    def __init__(
        self,
        grasps: _Iterable[_grasp_pb2.Grasp | _Mapping] | None = ...,
        cloud: _point_cloud_pb2.PointCloud | _Mapping | None = ...,
        joint_state: _joints_pb2.JointState | _Mapping | None = ...,
        params: PlannerParams | _Mapping | None = ...,
    ) -> None: ...

class UtilityTerms(_message.Message):
    __slots__ = (
        "approach_angle_rad",
        "cspace_distance_rad",
        "height_m",
        "lever_arm_m",
        "score",
        "width_m",
    )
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
    def __init__(
        self,
        height_m: float | None = ...,
        width_m: float | None = ...,
        approach_angle_rad: float | None = ...,
        cspace_distance_rad: float | None = ...,
        score: float | None = ...,
        lever_arm_m: float | None = ...,
    ) -> None: ...

class GraspPlan(_message.Message):
    __slots__ = (
        "grasp",
        "grasp_index",
        "grasp_joints",
        "gripper_pose",
        "lift",
        "pad_depth_m",
        "pre_grasp",
        "terms",
        "utility",
    )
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
    def __init__(
        self,
        grasp_index: int | None = ...,
        grasp: _grasp_pb2.Grasp | _Mapping | None = ...,
        pre_grasp: _joints_pb2.JointState | _Mapping | None = ...,
        grasp_joints: _joints_pb2.JointState | _Mapping | None = ...,
        lift: _joints_pb2.JointState | _Mapping | None = ...,
        utility: float | None = ...,
        terms: UtilityTerms | _Mapping | None = ...,
        gripper_pose: _geometry_pb2.Pose | _Mapping | None = ...,
        pad_depth_m: float | None = ...,
    ) -> None: ...

class PruneCounts(_message.Message):
    __slots__ = ("collision", "joint_limits", "no_ik", "width")
    WIDTH_FIELD_NUMBER: _ClassVar[int]
    NO_IK_FIELD_NUMBER: _ClassVar[int]
    JOINT_LIMITS_FIELD_NUMBER: _ClassVar[int]
    COLLISION_FIELD_NUMBER: _ClassVar[int]
    width: int
    no_ik: int
    joint_limits: int
    collision: int
    def __init__(
        self,
        width: int | None = ...,
        no_ik: int | None = ...,
        joint_limits: int | None = ...,
        collision: int | None = ...,
    ) -> None: ...

class PlanGraspsResponse(_message.Message):
    __slots__ = ("plans", "pruned", "seconds")
    PLANS_FIELD_NUMBER: _ClassVar[int]
    PRUNED_FIELD_NUMBER: _ClassVar[int]
    SECONDS_FIELD_NUMBER: _ClassVar[int]
    plans: _containers.RepeatedCompositeFieldContainer[GraspPlan]
    pruned: PruneCounts
    seconds: float
    def __init__(
        self,
        plans: _Iterable[GraspPlan | _Mapping] | None = ...,
        pruned: PruneCounts | _Mapping | None = ...,
        seconds: float | None = ...,
    ) -> None: ...
