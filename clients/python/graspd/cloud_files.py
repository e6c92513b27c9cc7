"""Point-cloud files read with numpy alone (PCD ascii/binary/binary_compressed, PLY, XYZ, NPY),
so that ``graspd detect SCAN --server ADDR`` needs no open3d. The reader lives in the schema
layer (graspd.schema.cloud_files), which the detection service shares; this module is its
name in the SDK."""

from graspd.schema.cloud_files import (
    FORMATS,
    CloudFile,
    detect_format,
    is_depth_array,
    load_npy,
    lzf_decompress,
    read_cloud,
    read_points,
)

__all__ = [
    "FORMATS",
    "CloudFile",
    "detect_format",
    "is_depth_array",
    "load_npy",
    "lzf_decompress",
    "read_cloud",
    "read_points",
]
