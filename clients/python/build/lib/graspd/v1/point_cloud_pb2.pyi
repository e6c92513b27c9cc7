from collections.abc import Iterable as _Iterable
from collections.abc import Mapping as _Mapping
from typing import ClassVar as _ClassVar

from google.protobuf import descriptor as _descriptor
from google.protobuf import message as _message
from google.protobuf.internal import containers as _containers
from google.protobuf.internal import enum_type_wrapper as _enum_type_wrapper

from graspd.v1 import geometry_pb2 as _geometry_pb2

DESCRIPTOR: _descriptor.FileDescriptor

class PointField(_message.Message):
    __slots__ = ("data_type", "name", "offset_bytes")
    class DataType(int, metaclass=_enum_type_wrapper.EnumTypeWrapper):
        __slots__ = ()
        DATA_TYPE_UNSPECIFIED: _ClassVar[PointField.DataType]
        DATA_TYPE_FLOAT32: _ClassVar[PointField.DataType]
        DATA_TYPE_FLOAT64: _ClassVar[PointField.DataType]
        DATA_TYPE_UINT8: _ClassVar[PointField.DataType]
        DATA_TYPE_UINT16: _ClassVar[PointField.DataType]
        DATA_TYPE_UINT32: _ClassVar[PointField.DataType]
        DATA_TYPE_INT32: _ClassVar[PointField.DataType]

    DATA_TYPE_UNSPECIFIED: PointField.DataType
    DATA_TYPE_FLOAT32: PointField.DataType
    DATA_TYPE_FLOAT64: PointField.DataType
    DATA_TYPE_UINT8: PointField.DataType
    DATA_TYPE_UINT16: PointField.DataType
    DATA_TYPE_UINT32: PointField.DataType
    DATA_TYPE_INT32: PointField.DataType
    NAME_FIELD_NUMBER: _ClassVar[int]
    OFFSET_BYTES_FIELD_NUMBER: _ClassVar[int]
    DATA_TYPE_FIELD_NUMBER: _ClassVar[int]
    name: str
    offset_bytes: int
    data_type: PointField.DataType
    def __init__(
        self,
        name: str | None = ...,
        offset_bytes: int | None = ...,
        data_type: PointField.DataType | str | None = ...,
    ) -> None: ...

class PointCloud(_message.Message):
    __slots__ = ("data", "fields", "frame_id", "point_count", "point_stride_bytes")
    FRAME_ID_FIELD_NUMBER: _ClassVar[int]
    POINT_COUNT_FIELD_NUMBER: _ClassVar[int]
    POINT_STRIDE_BYTES_FIELD_NUMBER: _ClassVar[int]
    FIELDS_FIELD_NUMBER: _ClassVar[int]
    DATA_FIELD_NUMBER: _ClassVar[int]
    frame_id: str
    point_count: int
    point_stride_bytes: int
    fields: _containers.RepeatedCompositeFieldContainer[PointField]
    data: bytes
    def __init__(
        self,
        frame_id: str | None = ...,
        point_count: int | None = ...,
        point_stride_bytes: int | None = ...,
        fields: _Iterable[PointField | _Mapping] | None = ...,
        data: bytes | None = ...,
    ) -> None: ...

class Viewpoint(_message.Message):
    __slots__ = ("pose", "position")
    POSITION_FIELD_NUMBER: _ClassVar[int]
    POSE_FIELD_NUMBER: _ClassVar[int]
    position: _geometry_pb2.Vector3
    pose: _geometry_pb2.Pose
    def __init__(
        self,
        position: _geometry_pb2.Vector3 | _Mapping | None = ...,
        pose: _geometry_pb2.Pose | _Mapping | None = ...,
    ) -> None: ...

class SensedCloud(_message.Message):
    __slots__ = ("cloud", "viewpoints")
    CLOUD_FIELD_NUMBER: _ClassVar[int]
    VIEWPOINTS_FIELD_NUMBER: _ClassVar[int]
    cloud: PointCloud
    viewpoints: _containers.RepeatedCompositeFieldContainer[Viewpoint]
    def __init__(
        self,
        cloud: PointCloud | _Mapping | None = ...,
        viewpoints: _Iterable[Viewpoint | _Mapping] | None = ...,
    ) -> None: ...
