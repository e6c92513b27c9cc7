from google.protobuf import descriptor as _descriptor
from google.protobuf import message as _message
from typing import ClassVar as _ClassVar, Optional as _Optional

DESCRIPTOR: _descriptor.FileDescriptor

class HandGeometry(_message.Message):
    __slots__ = ("finger_width_m", "outer_diameter_m", "depth_m", "height_m", "init_bite_m")
    FINGER_WIDTH_M_FIELD_NUMBER: _ClassVar[int]
    OUTER_DIAMETER_M_FIELD_NUMBER: _ClassVar[int]
    DEPTH_M_FIELD_NUMBER: _ClassVar[int]
    HEIGHT_M_FIELD_NUMBER: _ClassVar[int]
    INIT_BITE_M_FIELD_NUMBER: _ClassVar[int]
    finger_width_m: float
    outer_diameter_m: float
    depth_m: float
    height_m: float
    init_bite_m: float
    def __init__(self, finger_width_m: _Optional[float] = ..., outer_diameter_m: _Optional[float] = ..., depth_m: _Optional[float] = ..., height_m: _Optional[float] = ..., init_bite_m: _Optional[float] = ...) -> None: ...
