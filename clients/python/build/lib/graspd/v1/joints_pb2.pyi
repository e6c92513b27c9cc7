from collections.abc import Iterable as _Iterable
from typing import ClassVar as _ClassVar

from google.protobuf import descriptor as _descriptor
from google.protobuf import message as _message
from google.protobuf.internal import containers as _containers

DESCRIPTOR: _descriptor.FileDescriptor

class JointState(_message.Message):
    __slots__ = ("names", "positions_rad")
    NAMES_FIELD_NUMBER: _ClassVar[int]
    POSITIONS_RAD_FIELD_NUMBER: _ClassVar[int]
    names: _containers.RepeatedScalarFieldContainer[str]
    positions_rad: _containers.RepeatedScalarFieldContainer[float]
    def __init__(
        self, names: _Iterable[str] | None = ..., positions_rad: _Iterable[float] | None = ...
    ) -> None: ...
