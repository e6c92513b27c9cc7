"""The planner's input batch and its checks: every bad value raises InvalidArgumentError naming
the field (``grasps[3].orientation``, ``joint_state``, ...), as the transport adapters expect."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from graspd.schema.errors import InvalidArgumentError
from graspd.schema.transforms import rotations_from_quaternions
from services.common.validation import check_extent

# A quaternion whose norm is off 1 by more than this is rejected, not normalized: a wrong norm
# means the sender built it wrong (the wire carries float32 or float64).
QUATERNION_NORM_TOLERANCE = 1e-3
ROTATION_TOLERANCE = 1e-4
# Joint states read from the robot may sit a hair past a limit (soft limits under load).
JOINT_LIMIT_TOLERANCE = 0.01


@dataclass(frozen=True)
class GraspBatch:
    """Grasps in the base frame, GPD's convention: rotation columns approach, binormal (closing)
    and hand axis; position = centre of the hand base (m); widths = the object width between
    the fingers (m); scores = the detector's scores (kept, not used by the utility)."""

    positions: np.ndarray  # (N, 3)
    rotations: np.ndarray  # (N, 3, 3)
    widths: np.ndarray  # (N,)
    scores: np.ndarray | None = None  # (N,)

    def __len__(self) -> int:
        return len(self.positions)

    @classmethod
    def empty(cls) -> GraspBatch:
        return cls(np.zeros((0, 3)), np.zeros((0, 3, 3)), np.zeros(0))

    @classmethod
    def from_quaternions(
        cls,
        positions: np.ndarray,
        quaternions: np.ndarray,
        widths: np.ndarray,
        scores: np.ndarray | None = None,
    ) -> GraspBatch:
        """Orientations as (N, 4) quaternions (x, y, z, w); each must be of unit norm."""
        q = _array(quaternions, "grasps.orientation")
        if q.ndim != 2 or q.shape[1] != 4:
            raise InvalidArgumentError(
                "grasps.orientation", f"must have shape (N, 4), got {q.shape}"
            )
        norms = np.linalg.norm(q, axis=1)
        bad = np.flatnonzero(
            ~np.isfinite(q).all(axis=1) | (np.abs(norms - 1.0) > QUATERNION_NORM_TOLERANCE)
        )
        if len(bad):
            i = int(bad[0])
            raise InvalidArgumentError(
                f"grasps[{i}].orientation",
                f"quaternion {q[i].tolist()} is not of unit norm (norm {norms[i]:.6g}, "
                f"tolerance {QUATERNION_NORM_TOLERANCE})",
            )
        return cls(
            _array(positions, "grasps.position"),
            rotations_from_quaternions(q) if len(q) else np.zeros((0, 3, 3)),
            _array(widths, "grasps.width_m"),
            None if scores is None else _array(scores, "grasps.score"),
        )


def _array(value: object, field: str) -> np.ndarray:
    try:
        return np.asarray(value, dtype=np.float64)
    except (TypeError, ValueError) as exc:
        raise InvalidArgumentError(field, f"cannot be read as float64: {exc}") from exc


def validate_grasps(grasps: GraspBatch) -> GraspBatch:
    p = _array(grasps.positions, "grasps.position")
    r = _array(grasps.rotations, "grasps.orientation")
    w = _array(grasps.widths, "grasps.width_m")
    n = len(p)
    if p.shape != (n, 3):
        raise InvalidArgumentError("grasps.position", f"must have shape (N, 3), got {p.shape}")
    if r.shape != (n, 3, 3):
        raise InvalidArgumentError(
            "grasps.orientation", f"must have shape ({n}, 3, 3), got {r.shape}"
        )
    if w.shape != (n,):
        raise InvalidArgumentError("grasps.width_m", f"must have shape ({n},), got {w.shape}")
    s = None
    if grasps.scores is not None:
        s = _array(grasps.scores, "grasps.score")
        if s.shape != (n,):
            raise InvalidArgumentError("grasps.score", f"must have shape ({n},), got {s.shape}")
    _first_bad(~np.isfinite(p).all(axis=1), "position", "must be finite")
    _first_bad(~np.isfinite(r).all(axis=(1, 2)), "orientation", "must be finite")
    err = np.abs(np.einsum("nji,njk->nik", r, r) - np.eye(3)).max(axis=(1, 2)) if n else np.zeros(0)
    det = np.linalg.det(r) if n else np.zeros(0)
    _first_bad(
        (err > ROTATION_TOLERANCE) | (det <= 0),
        "orientation",
        f"is not a rotation (orthonormal to {ROTATION_TOLERANCE}, determinant +1)",
    )
    _first_bad(~np.isfinite(w) | (w < 0), "width_m", "must be a finite, non-negative width")
    return GraspBatch(p, r, w, s)


def _first_bad(mask: np.ndarray, name: str, problem: str) -> None:
    bad = np.flatnonzero(mask)
    if len(bad):
        raise InvalidArgumentError(f"grasps[{int(bad[0])}].{name}", problem)


def validate_cloud(points: np.ndarray) -> np.ndarray:
    """(P, 3) finite points in the base frame; an empty cloud is allowed (no obstacles)."""
    pts = _array(points, "cloud_points")
    if pts.size == 0:
        return np.zeros((0, 3))
    if pts.ndim != 2 or pts.shape[1] != 3:
        raise InvalidArgumentError("cloud_points", f"must have shape (P, 3), got {pts.shape}")
    if not np.isfinite(pts).all():
        raise InvalidArgumentError("cloud_points", "contains NaN or infinite values")
    check_extent(pts, "cloud_points")
    return pts


def validate_joint_state(
    q: np.ndarray,
    lower: np.ndarray,
    upper: np.ndarray,
    field: str,
    names: tuple[str, ...] | None = None,
) -> np.ndarray:
    """(7,) finite joint positions within the limits (JOINT_LIMIT_TOLERANCE), clipped to them."""
    arr = _array(q, field)
    if arr.shape != lower.shape:
        raise InvalidArgumentError(
            field, f"must hold {len(lower)} joint positions, got shape {arr.shape}"
        )
    if not np.isfinite(arr).all():
        raise InvalidArgumentError(field, "must be finite")
    out = np.flatnonzero(
        (arr < lower - JOINT_LIMIT_TOLERANCE) | (arr > upper + JOINT_LIMIT_TOLERANCE)
    )
    if len(out):
        j = int(out[0])
        name = names[j] if names else f"joint {j}"
        raise InvalidArgumentError(
            field,
            f"{name} = {arr[j]:.4f} rad is outside its limits [{lower[j]:.4f}, {upper[j]:.4f}]",
        )
    return np.clip(arr, lower, upper)
