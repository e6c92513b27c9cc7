"""Reading point-cloud files: the schema layer's numpy reader (PCD ascii, binary and
binary_compressed, PLY, XYZ, NPY), shared with the SDK so that a file reads the same in
``graspd detect``, over HTTP and in the benchmarks."""

from __future__ import annotations

from graspd.schema.cloud_files import CloudFile, read_cloud, read_points

__all__ = ["CloudFile", "read_cloud", "read_points"]
