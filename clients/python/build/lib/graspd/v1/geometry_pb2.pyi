from collections.abc import Mapping as _Mapping
from typing import ClassVar as _ClassVar

from google.protobuf import descriptor as _descriptor
from google.protobuf import message as _message

DESCRIPTOR: _descriptor.FileDescriptor

class Vector3(_message.Message):
    __slots__ = ("x", "y", "z")
    X_FIELD_NUMBER: _ClassVar[int]
    Y_FIELD_NUMBER: _ClassVar[int]
    Z_FIELD_NUMBER: _ClassVar[int]
    x: float
    y: float
    z: float
    def __init__(
        self, x: float | None = ..., y: float | None = ..., z: float | None = ...
    ) -> None: ...

class Quaternion(_message.Message):
    __slots__ = ("w", "x", "y", "z")
    X_FIELD_NUMBER: _ClassVar[int]
    Y_FIELD_NUMBER: _ClassVar[int]
    Z_FIELD_NUMBER: _ClassVar[int]
    W_FIELD_NUMBER: _ClassVar[int]
    x: float
    y: float
    z: float
    w: float
    def __init__(
        self,
        x: float | None = ...,
        y: float | None = ...,
        z: float | None = ...,
        w: float | None = ...,
    ) -> None: ...

class Pose(_message.Message):
    __slots__ = ("orientation", "position")
    POSITION_FIELD_NUMBER: _ClassVar[int]
    ORIENTATION_FIELD_NUMBER: _ClassVar[int]
    position: Vector3
    orientation: Quaternion
    def __init__(
        self,
        position: Vector3 | _Mapping | None = ...,
        orientation: Quaternion | _Mapping | None = ...,
    ) -> None: ...

class Box(_message.Message):
    __slots__ = ("max_corner_m", "min_corner_m")
    MIN_CORNER_M_FIELD_NUMBER: _ClassVar[int]
    MAX_CORNER_M_FIELD_NUMBER: _ClassVar[int]
    min_corner_m: Vector3
    max_corner_m: Vector3
    def __init__(
        self,
        min_corner_m: Vector3 | _Mapping | None = ...,
        max_corner_m: Vector3 | _Mapping | None = ...,
    ) -> None: ...
