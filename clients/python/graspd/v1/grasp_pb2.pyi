from graspd.v1 import geometry_pb2 as _geometry_pb2
from google.protobuf import descriptor as _descriptor
from google.protobuf import message as _message
from collections.abc import Mapping as _Mapping
from typing import ClassVar as _ClassVar, Optional as _Optional, Union as _Union

DESCRIPTOR: _descriptor.FileDescriptor

class Grasp(_message.Message):
    __slots__ = ("pose", "width_m", "score", "sample_point")
    POSE_FIELD_NUMBER: _ClassVar[int]
    WIDTH_M_FIELD_NUMBER: _ClassVar[int]
    SCORE_FIELD_NUMBER: _ClassVar[int]
    SAMPLE_POINT_FIELD_NUMBER: _ClassVar[int]
    pose: _geometry_pb2.Pose
    width_m: float
    score: float
    sample_point: _geometry_pb2.Vector3
    def __init__(self, pose: _Optional[_Union[_geometry_pb2.Pose, _Mapping]] = ..., width_m: _Optional[float] = ..., score: _Optional[float] = ..., sample_point: _Optional[_Union[_geometry_pb2.Vector3, _Mapping]] = ...) -> None: ...
