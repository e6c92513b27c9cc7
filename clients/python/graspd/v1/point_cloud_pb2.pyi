from graspd.v1 import geometry_pb2 as _geometry_pb2
from google.protobuf.internal import containers as _containers
from google.protobuf.internal import enum_type_wrapper as _enum_type_wrapper
from google.protobuf import descriptor as _descriptor
from google.protobuf import message as _message
from collections.abc import Iterable as _Iterable, Mapping as _Mapping
from typing import ClassVar as _ClassVar, Optional as _Optional, Union as _Union

DESCRIPTOR: _descriptor.FileDescriptor

class PointField(_message.Message):
    __slots__ = ("name", "offset_bytes", "data_type")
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
    def __init__(self, name: _Optional[str] = ..., offset_bytes: _Optional[int] = ..., data_type: _Optional[_Union[PointField.DataType, str]] = ...) -> None: ...

class PointCloud(_message.Message):
    __slots__ = ("frame_id", "point_count", "point_stride_bytes", "fields", "data", "width", "height")
    FRAME_ID_FIELD_NUMBER: _ClassVar[int]
    POINT_COUNT_FIELD_NUMBER: _ClassVar[int]
    POINT_STRIDE_BYTES_FIELD_NUMBER: _ClassVar[int]
    FIELDS_FIELD_NUMBER: _ClassVar[int]
    DATA_FIELD_NUMBER: _ClassVar[int]
    WIDTH_FIELD_NUMBER: _ClassVar[int]
    HEIGHT_FIELD_NUMBER: _ClassVar[int]
    frame_id: str
    point_count: int
    point_stride_bytes: int
    fields: _containers.RepeatedCompositeFieldContainer[PointField]
    data: bytes
    width: int
    height: int
    def __init__(self, frame_id: _Optional[str] = ..., point_count: _Optional[int] = ..., point_stride_bytes: _Optional[int] = ..., fields: _Optional[_Iterable[_Union[PointField, _Mapping]]] = ..., data: _Optional[bytes] = ..., width: _Optional[int] = ..., height: _Optional[int] = ...) -> None: ...

class Viewpoint(_message.Message):
    __slots__ = ("position", "pose")
    POSITION_FIELD_NUMBER: _ClassVar[int]
    POSE_FIELD_NUMBER: _ClassVar[int]
    position: _geometry_pb2.Vector3
    pose: _geometry_pb2.Pose
    def __init__(self, position: _Optional[_Union[_geometry_pb2.Vector3, _Mapping]] = ..., pose: _Optional[_Union[_geometry_pb2.Pose, _Mapping]] = ...) -> None: ...

class SensedCloud(_message.Message):
    __slots__ = ("cloud", "viewpoints")
    CLOUD_FIELD_NUMBER: _ClassVar[int]
    VIEWPOINTS_FIELD_NUMBER: _ClassVar[int]
    cloud: PointCloud
    viewpoints: _containers.RepeatedCompositeFieldContainer[Viewpoint]
    def __init__(self, cloud: _Optional[_Union[PointCloud, _Mapping]] = ..., viewpoints: _Optional[_Iterable[_Union[Viewpoint, _Mapping]]] = ...) -> None: ...
