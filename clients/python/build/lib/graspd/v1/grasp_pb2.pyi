from collections.abc import Mapping as _Mapping
from typing import ClassVar as _ClassVar

from google.protobuf import descriptor as _descriptor
from google.protobuf import message as _message

from graspd.v1 import geometry_pb2 as _geometry_pb2

DESCRIPTOR: _descriptor.FileDescriptor

class Grasp(_message.Message):
    __slots__ = ("pose", "sample_point", "score", "width_m")
    POSE_FIELD_NUMBER: _ClassVar[int]
    WIDTH_M_FIELD_NUMBER: _ClassVar[int]
    SCORE_FIELD_NUMBER: _ClassVar[int]
    SAMPLE_POINT_FIELD_NUMBER: _ClassVar[int]
    pose: _geometry_pb2.Pose
    width_m: float
    score: float
    sample_point: _geometry_pb2.Vector3
    def __init__(
        self,
        pose: _geometry_pb2.Pose | _Mapping | None = ...,
        width_m: float | None = ...,
        score: float | None = ...,
        sample_point: _geometry_pb2.Vector3 | _Mapping | None = ...,
    ) -> None: ...
