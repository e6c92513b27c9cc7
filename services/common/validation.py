"""Argument checks that turn shape and value mistakes into InvalidArgumentError."""

from __future__ import annotations

import numpy as np

from graspd.schema.errors import InvalidArgumentError


def as_array(value: object, field: str, dtype: type = np.float64) -> np.ndarray:
    try:
        return np.asarray(value, dtype=dtype)
    except (TypeError, ValueError) as exc:
        raise InvalidArgumentError(
            field, f"cannot be read as {np.dtype(dtype).name}: {exc}"
        ) from exc


def points_array(value: object, field: str, allow_nonfinite: bool = False) -> np.ndarray:
    """An (N, 3) float64 array with N >= 1."""
    arr = as_array(value, field)
    if arr.ndim != 2 or arr.shape[1] != 3:
        raise InvalidArgumentError(field, f"must have shape (N, 3), got {arr.shape}")
    if arr.shape[0] == 0:
        raise InvalidArgumentError(field, "is empty")
    if not allow_nonfinite and not np.isfinite(arr).all():
        raise InvalidArgumentError(field, "contains NaN or infinite values")
    return arr


def positive(value: float, field: str) -> float:
    v = float(value)
    if not np.isfinite(v) or v <= 0.0:
        raise InvalidArgumentError(field, f"must be a positive finite number, got {value!r}")
    return v


def positive_int(value: int, field: str) -> int:
    if isinstance(value, bool) or int(value) != value or int(value) <= 0:
        raise InvalidArgumentError(field, f"must be a positive integer, got {value!r}")
    return int(value)


MAX_COORDINATE_M = 100.0


def check_extent(points: np.ndarray, field: str, limit: float = MAX_COORDINATE_M) -> None:
    """Refuse finite coordinates beyond ``limit`` metres: no sensor sees that far, and voxel
    grids over such spans would not fit in memory."""
    with np.errstate(invalid="ignore"):
        far = np.abs(points) > limit
    bad = far.any(axis=1) & np.isfinite(points).all(axis=1)
    if bad.any():
        i = int(np.argmax(bad))
        raise InvalidArgumentError(
            field, f"point {i} lies more than {limit:g} m from the origin: {points[i].tolist()}"
        )
