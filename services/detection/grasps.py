"""Batch container of grasps: arrays first, a single grasp is a view into them.

Follows GPD's hand frame (see hand.py): rotation column 0 = approach, 1 = binormal (closing
direction), 2 = hand axis; position = centre of the hand base. ``scores`` is NaN until a
classifier has scored the batch.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from graspd.schema.transforms import quaternions_from_rotations


@dataclass(frozen=True)
class Grasp:
    position: np.ndarray
    rotation: np.ndarray
    width: float
    score: float
    sample_point: np.ndarray

    @property
    def approach(self) -> np.ndarray:
        return self.rotation[:, 0]

    @property
    def binormal(self) -> np.ndarray:
        return self.rotation[:, 1]

    @property
    def axis(self) -> np.ndarray:
        return self.rotation[:, 2]


@dataclass(frozen=True)
class Grasps:
    positions: np.ndarray  # (N, 3)
    rotations: np.ndarray  # (N, 3, 3)
    widths: np.ndarray  # (N,) metres between the outermost points in the closing region
    scores: np.ndarray = field(default=None)  # type: ignore[assignment]  # (N,)
    sample_points: np.ndarray = field(default=None)  # type: ignore[assignment]  # (N, 3)
    frame_id: str = ""

    def __post_init__(self) -> None:
        n = len(self.positions)
        if self.scores is None:
            object.__setattr__(self, "scores", np.full(n, np.nan))
        if self.sample_points is None:
            object.__setattr__(self, "sample_points", np.full((n, 3), np.nan))
        shapes = {
            "positions": (self.positions.shape, (n, 3)),
            "rotations": (self.rotations.shape, (n, 3, 3)),
            "widths": (self.widths.shape, (n,)),
            "scores": (self.scores.shape, (n,)),
            "sample_points": (self.sample_points.shape, (n, 3)),
        }
        for name, (got, want) in shapes.items():
            if got != want:
                raise ValueError(f"Grasps.{name}: shape {got}, expected {want}")

    @classmethod
    def empty(cls, frame_id: str = "") -> Grasps:
        return cls(np.zeros((0, 3)), np.zeros((0, 3, 3)), np.zeros(0), frame_id=frame_id)

    @classmethod
    def concatenate(cls, parts: list[Grasps]) -> Grasps:
        if not parts:
            return cls.empty()
        return cls(
            np.concatenate([p.positions for p in parts]),
            np.concatenate([p.rotations for p in parts]),
            np.concatenate([p.widths for p in parts]),
            np.concatenate([p.scores for p in parts]),
            np.concatenate([p.sample_points for p in parts]),
            parts[0].frame_id,
        )

    def __len__(self) -> int:
        return len(self.positions)

    def __getitem__(self, index: int | slice | np.ndarray) -> Grasp | Grasps:
        if isinstance(index, (int, np.integer)):
            i = int(index)
            return Grasp(
                self.positions[i],
                self.rotations[i],
                float(self.widths[i]),
                float(self.scores[i]),
                self.sample_points[i],
            )
        return Grasps(
            self.positions[index],
            self.rotations[index],
            self.widths[index],
            self.scores[index],
            self.sample_points[index],
            self.frame_id,
        )

    @property
    def approaches(self) -> np.ndarray:
        return self.rotations[:, :, 0]

    @property
    def binormals(self) -> np.ndarray:
        return self.rotations[:, :, 1]

    @property
    def axes(self) -> np.ndarray:
        return self.rotations[:, :, 2]

    @property
    def quaternions(self) -> np.ndarray:
        """(N, 4) orientation as (x, y, z, w)."""
        return quaternions_from_rotations(self.rotations)

    def with_scores(self, scores: np.ndarray) -> Grasps:
        return Grasps(
            self.positions,
            self.rotations,
            self.widths,
            np.asarray(scores, dtype=np.float64),
            self.sample_points,
            self.frame_id,
        )
