"""Batched neighbour queries on open3d's nearest-neighbour search (no Python loop per query)."""

from __future__ import annotations

import numpy as np
import open3d.core as o3c


class NeighborIndex:
    """Radius and hybrid (radius + k) queries against one fixed set of points."""

    def __init__(self, points: np.ndarray) -> None:
        self._points = o3c.Tensor(np.ascontiguousarray(points, dtype=np.float32))
        self._fixed: dict[float, o3c.nns.NearestNeighborSearch] = {}
        self._hybrid: o3c.nns.NearestNeighborSearch | None = None

    def within_grouped(self, queries: np.ndarray, radius: float) -> tuple[np.ndarray, np.ndarray]:
        """All points within ``radius`` of each query, unsorted: (indices, neighbours per
        query), the indices grouped by query in order."""
        if len(queries) == 0:
            return np.zeros(0, np.int64), np.zeros(0, np.int64)
        nns = self._fixed.get(radius)
        if nns is None:
            nns = o3c.nns.NearestNeighborSearch(self._points)
            nns.fixed_radius_index(radius)
            self._fixed[radius] = nns
        q = o3c.Tensor(np.ascontiguousarray(queries, dtype=np.float32))
        idx, _, splits = nns.fixed_radius_search(q, radius, False)
        return idx.numpy(), np.diff(splits.numpy())

    def nearest(self, queries: np.ndarray, radius: float, max_nn: int) -> np.ndarray:
        """Up to ``max_nn`` neighbours within ``radius``: (Q, max_nn) indices, -1 padded."""
        if self._hybrid is None:
            self._hybrid = o3c.nns.NearestNeighborSearch(self._points)
            self._hybrid.hybrid_index(radius)
        q = o3c.Tensor(np.ascontiguousarray(queries, dtype=np.float32))
        idx, _, _ = self._hybrid.hybrid_search(q, radius, max_nn)
        return idx.numpy().astype(np.int64)
