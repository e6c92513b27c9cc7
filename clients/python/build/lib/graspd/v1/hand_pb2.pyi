from typing import ClassVar as _ClassVar

from google.protobuf import descriptor as _descriptor
from google.protobuf import message as _message

DESCRIPTOR: _descriptor.FileDescriptor

class HandGeometry(_message.Message):
    __slots__ = ("depth_m", "finger_width_m", "height_m", "init_bite_m", "outer_diameter_m")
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
    def __init__(
        self,
        finger_width_m: float | None = ...,
        outer_diameter_m: float | None = ...,
        depth_m: float | None = ...,
        height_m: float | None = ...,
        init_bite_m: float | None = ...,
    ) -> None: ...
