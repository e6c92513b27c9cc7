"""Tunable parameters of candidate sampling and grasp images, with their sources."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from graspd.schema.errors import InvalidArgumentError
from services.common.validation import positive, positive_int
from services.detection.cloud import Box


@dataclass(frozen=True)
class CandidateParams:
    # Samples drawn from C_G (the benchmark figure; the reference tutorial uses 500 too).
    num_samples: int = 500
    seed: int = 0
    # Preprocessing: 3 mm voxels (the reference's voxel size), optional workspace crop.
    voxel_size: float = 0.003
    workspace: Box | None = None
    # open3d normal estimation: hybrid radius / k search. 1.5 cm holds ~30 points at 3 mm.
    normals_radius: float = 0.015
    normals_max_nn: int = 30
    # Neighbourhood for the normal and curvature axis of a sample (the reference's nn_radius).
    frame_radius: float = 0.01
    frame_max_nn: int = 64
    # Hand orientations about the curvature axis, evenly over [-90, 90) degrees, and finger
    # placements along the closing direction (the reference's num_orientations and
    # num_finger_placements).
    num_orientations: int = 8
    num_finger_placements: int = 10
    # Resolution of the per-orientation occupancy profile along the closing direction used to
    # test the ten finger placements at once; finger extents are rounded outward to it, so the
    # test is conservative by at most this much. The final pose is checked exactly.
    bin_size: float = 0.0005
    # The reference's rule for the hand's body: an orientation is rejected when any point
    # within the reference's search radius (the largest hand dimension), in the slab of the
    # hand's height, lies behind the base at the start of the push, where the wrist would be.
    # Our palm slab alone keeps hands that the reference drops (2.5 candidates per sample
    # against its 1.5 on table_mug.pcd).
    check_behind_hand: bool = True
    # Grasp widths (extent of the points between the fingers along the closing direction)
    # kept for classification: the reference's min_aperture / max_aperture (0 and 8.5 cm of a
    # 10 cm opening). None: no bound.
    min_aperture: float | None = 0.0
    max_aperture: float | None = 0.085
    # Sample only points more than this far (m) above the plane holding most of the cloud
    # (support_plane.py; GPD's sample_above_plane). None: sample the whole region.
    sample_above_plane: float | None = None
    # Sample only on the clusters standing on the support plane (tabletop.py); the height cut
    # is sample_above_plane when given.
    tabletop: bool = False
    # Threads for the hand search and the images (0: one per available CPU). Results do not
    # depend on it.
    workers: int = 0

    def __post_init__(self) -> None:
        positive_int(self.num_samples, "num_samples")
        positive_int(self.num_orientations, "num_orientations")
        positive_int(self.num_finger_placements, "num_finger_placements")
        positive_int(self.normals_max_nn, "normals_max_nn")
        positive_int(self.frame_max_nn, "frame_max_nn")
        for name in ("voxel_size", "normals_radius", "frame_radius", "bin_size"):
            positive(getattr(self, name), name)
        for name in ("min_aperture", "max_aperture"):
            value = getattr(self, name)
            if value is not None and not (np.isfinite(value) and value >= 0):
                raise InvalidArgumentError(name, f"must be a finite width >= 0 m, got {value!r}")
        if (
            self.min_aperture is not None
            and self.max_aperture is not None
            and self.min_aperture > self.max_aperture
        ):
            raise InvalidArgumentError(
                "min_aperture",
                f"must not exceed max_aperture ({self.max_aperture} m), got {self.min_aperture}",
            )
        if self.sample_above_plane is not None and not (
            np.isfinite(self.sample_above_plane) and self.sample_above_plane >= 0
        ):
            raise InvalidArgumentError(
                "sample_above_plane",
                f"must be a finite height >= 0 m, got {self.sample_above_plane!r}",
            )
        if not isinstance(self.workers, int) or self.workers < 0:
            raise InvalidArgumentError("workers", f"must be >= 0, got {self.workers!r}")
        if not isinstance(self.seed, int) or isinstance(self.seed, bool) or self.seed < 0:
            raise InvalidArgumentError("seed", f"must be a non-negative integer, got {self.seed!r}")


REPRESENTATIONS = ("15", "12", "3", "kappler")


@dataclass(frozen=True)
class ImageParams:
    representation: str = "15"
    # The paper's 60 x 60 x 60 voxel grid over the closing region.
    size: int = 60
    # The unobserved volume U is evaluated on a coarser grid (cells of size / occlusion_grid
    # fine voxels, nearest-upsampled). At the defaults a cell is 8.3 x 7 x 1.7 mm, finer than
    # the 3 mm cloud in two axes; evaluating all 60^3 voxels costs 125x more for no new data.
    occlusion_grid: int = 12
    # A voxel counts as hidden from a camera when it lies this far behind the surface the
    # camera saw along the same ray (the cloud's voxel size).
    occlusion_tolerance: float = 0.003

    def __post_init__(self) -> None:
        if str(self.representation) not in REPRESENTATIONS:
            raise InvalidArgumentError(
                "representation",
                f"must be one of {', '.join(REPRESENTATIONS)}, got {self.representation!r}",
            )
        positive_int(self.size, "image_size")
        positive_int(self.occlusion_grid, "occlusion_grid")
        if self.size % self.occlusion_grid:
            raise InvalidArgumentError(
                "occlusion_grid",
                f"must divide the image size {self.size}, got {self.occlusion_grid}",
            )
        positive(self.occlusion_tolerance, "occlusion_tolerance")
