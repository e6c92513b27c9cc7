"""Inputs of Algorithm 1: the cloud with its viewpoints (CV) and the grasp region C_G.

``ViewCloud`` is the paper's CV = (C, V, V(.)): points, camera positions, and for every point
which camera(s) saw it, as an (N, V) boolean matrix so that a point fused from several cameras
can name them all. A per-point camera index (what gpd_ros' CloudSources carries) converts to it.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from graspd.schema.errors import InvalidArgumentError
from services.common.validation import as_array, check_extent, points_array


@dataclass(frozen=True)
class Box:
    """Axis-aligned box in the cloud's frame, metres."""

    lower: np.ndarray
    upper: np.ndarray

    @classmethod
    def create(cls, lower: object, upper: object, field: str = "workspace") -> Box:
        lo = as_array(lower, f"{field}.lower").reshape(-1)
        hi = as_array(upper, f"{field}.upper").reshape(-1)
        if lo.shape != (3,) or hi.shape != (3,):
            raise InvalidArgumentError(field, "lower and upper must each hold 3 numbers (x, y, z)")
        if not (np.isfinite(lo).all() and np.isfinite(hi).all()):
            raise InvalidArgumentError(field, "bounds must be finite")
        if (hi <= lo).any():
            raise InvalidArgumentError(
                field, f"upper {hi.tolist()} must exceed lower {lo.tolist()}"
            )
        return cls(lo, hi)

    @classmethod
    def from_limits(cls, limits: object, field: str = "workspace") -> Box:
        """GPD's workspace format: [x_min, x_max, y_min, y_max, z_min, z_max]."""
        arr = as_array(limits, field).reshape(-1)
        if arr.shape != (6,):
            raise InvalidArgumentError(field, f"must hold 6 numbers, got {arr.size}")
        return cls.create(arr[0::2], arr[1::2], field)

    def contains(self, points: np.ndarray) -> np.ndarray:
        return np.all((points >= self.lower) & (points <= self.upper), axis=1)


@dataclass(frozen=True)
class ViewCloud:
    points: np.ndarray  # (N, 3) float64, may hold non-finite rows (dropped by preprocessing)
    viewpoints: np.ndarray  # (V, 3) camera positions in the cloud's frame
    seen_by: np.ndarray  # (N, V) bool
    normals: np.ndarray | None = None  # (N, 3) optional, oriented or not
    frame_id: str = ""

    @classmethod
    def create(
        cls,
        points: object,
        viewpoints: object | None = None,
        camera_index: object | None = None,
        seen_by: object | None = None,
        normals: object | None = None,
        frame_id: str = "",
    ) -> ViewCloud:
        """Validate and assemble. Without viewpoints the camera sits at the origin (a sensor-
        frame cloud, the reference's assumption); with several viewpoints and neither
        camera_index nor seen_by, each point is given to its nearest viewpoint."""
        pts = points_array(points, "points", allow_nonfinite=True)
        finite = np.isfinite(pts).all(axis=1)
        if not finite.any():
            raise InvalidArgumentError("points", f"none of the {len(pts)} points is finite")
        check_extent(pts, "points")
        vps = np.zeros((1, 3)) if viewpoints is None else points_array(viewpoints, "viewpoints")
        n, v = len(pts), len(vps)
        if camera_index is not None and seen_by is not None:
            raise InvalidArgumentError("camera_index", "give camera_index or seen_by, not both")
        if seen_by is not None:
            mask = np.asarray(seen_by)
            if mask.shape != (n, v):
                raise InvalidArgumentError(
                    "seen_by", f"must have shape ({n}, {v}), got {mask.shape}"
                )
            mask = mask.astype(bool)
            if not mask.any(axis=1).all():
                bad = int(np.argmin(mask.any(axis=1)))
                raise InvalidArgumentError("seen_by", f"point {bad} is seen by no camera")
        elif camera_index is not None:
            idx = np.asarray(camera_index)
            if idx.shape != (n,):
                raise InvalidArgumentError(
                    "camera_index", f"must have shape ({n},), got {idx.shape}"
                )
            if not np.issubdtype(idx.dtype, np.integer):
                if not np.all(np.isfinite(idx)) or not np.all(idx == np.round(idx)):
                    raise InvalidArgumentError("camera_index", "must hold integers")
                idx = idx.astype(np.int64)
            if n and (idx.min() < 0 or idx.max() >= v):
                bad = int(idx[(idx < 0) | (idx >= v)][0])
                raise InvalidArgumentError(
                    "camera_index", f"value {bad} is out of range for {v} viewpoint(s)"
                )
            mask = np.zeros((n, v), dtype=bool)
            mask[np.arange(n), idx] = True
        else:
            mask = np.zeros((n, v), dtype=bool)
            if v == 1:
                mask[:, 0] = True
            else:
                mask[np.arange(n), nearest_viewpoint(pts, vps)] = True
        nrm = None
        if normals is not None:
            nrm = as_array(normals, "normals")
            if nrm.shape != (n, 3):
                raise InvalidArgumentError("normals", f"must have shape ({n}, 3), got {nrm.shape}")
        return cls(pts, vps, mask, nrm, frame_id)


def nearest_viewpoint(points: np.ndarray, viewpoints: np.ndarray) -> np.ndarray:
    """Index of the closest viewpoint for each point (non-finite points get 0)."""
    d2 = ((np.nan_to_num(points)[:, None, :] - viewpoints[None, :, :]) ** 2).sum(axis=2)
    return np.argmin(d2, axis=1)


@dataclass(frozen=True)
class GraspRegion:
    """C_G: where grasps may be sampled. Exactly one of the three forms, or none (all points).

    - indices: indices into ViewCloud.points; the voxels holding them are sampled.
    - sample_points: positions used as samples directly (as gpd_ros' SamplesMsg does).
    - box: the preprocessed points inside an axis-aligned box.
    """

    indices: np.ndarray | None = None
    sample_points: np.ndarray | None = None
    box: Box | None = None
    # The request field errors about the region name ("region.indices" in-process; the
    # transports name their message's field, e.g. region.mask.mask).
    field: str = "region"

    def __post_init__(self) -> None:
        given = [x is not None for x in (self.indices, self.sample_points, self.box)]
        if sum(given) > 1:
            raise InvalidArgumentError(
                "region", "give one of indices, sample_points or box, not several"
            )
        if self.field == "region" and any(given):
            kind = ("indices", "sample_points", "box")[given.index(True)]
            object.__setattr__(self, "field", f"region.{kind}")

    @classmethod
    def from_indices(cls, indices: object) -> GraspRegion:
        idx = np.asarray(indices)
        if idx.ndim != 1 or idx.size == 0:
            raise InvalidArgumentError("region.indices", "must be a non-empty 1-D list of indices")
        if not np.issubdtype(idx.dtype, np.integer):
            raise InvalidArgumentError("region.indices", f"must hold integers, got {idx.dtype}")
        return cls(indices=idx.astype(np.int64))

    @classmethod
    def from_sample_points(cls, points: object) -> GraspRegion:
        return cls(sample_points=points_array(points, "region.sample_points"))
