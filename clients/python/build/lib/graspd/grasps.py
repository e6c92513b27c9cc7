"""Numpy-backed grasps as the SDK returns them (GPD's hand frame, best first)."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from graspd.schema import wire
from graspd.schema.transforms import rotations_from_quaternions
from graspd.v1 import detection_pb2


@dataclass(frozen=True)
class GraspSet:
    """N grasps as arrays. rotation columns: approach, binormal (closing direction), axis;
    position: centre of the hand base; quaternions (x, y, z, w)."""

    positions: np.ndarray  # (N, 3) metres
    quaternions: np.ndarray  # (N, 4) x, y, z, w
    widths_m: np.ndarray  # (N,)
    scores: np.ndarray  # (N,)
    sample_points: np.ndarray  # (N, 3)
    frame_id: str = ""

    @classmethod
    def from_proto(cls, grasps, frame_id: str = "") -> GraspSet:
        gs = list(grasps)
        return cls(
            positions=wire.vectors_from(g.pose.position for g in gs),
            quaternions=np.array(
                [wire.quaternion_from(g.pose.orientation) for g in gs], dtype=np.float64
            ).reshape(-1, 4),
            widths_m=np.array([g.width_m for g in gs], dtype=np.float64),
            scores=np.array([g.score for g in gs], dtype=np.float64),
            sample_points=wire.vectors_from(g.sample_point for g in gs),
            frame_id=frame_id,
        )

    @classmethod
    def from_response(cls, resp: detection_pb2.DetectGraspsResponse) -> GraspSet:
        return cls.from_proto(resp.grasps, resp.frame_id)

    def __len__(self) -> int:
        return len(self.positions)

    def __getitem__(self, index: int | slice | np.ndarray) -> GraspSet:
        if isinstance(index, (int, np.integer)):
            index = slice(int(index), int(index) + 1 if int(index) != -1 else None)
        return GraspSet(
            self.positions[index],
            self.quaternions[index],
            self.widths_m[index],
            self.scores[index],
            self.sample_points[index],
            self.frame_id,
        )

    @property
    def rotations(self) -> np.ndarray:
        """(N, 3, 3) rotation matrices whose columns are approach, binormal, axis."""
        if len(self) == 0:
            return np.zeros((0, 3, 3))
        return rotations_from_quaternions(self.quaternions)

    @property
    def approaches(self) -> np.ndarray:
        return self.rotations[:, :, 0]

    @property
    def binormals(self) -> np.ndarray:
        return self.rotations[:, :, 1]

    @property
    def axes(self) -> np.ndarray:
        return self.rotations[:, :, 2]

    def to_dicts(self) -> list[dict]:
        """One JSON-ready dict per grasp (the `graspd detect --json` format)."""
        r = self.rotations
        return [
            {
                "position": self.positions[i].tolist(),
                "quaternion": dict(zip("xyzw", self.quaternions[i].tolist(), strict=True)),
                "approach": r[i, :, 0].tolist(),
                "binormal": r[i, :, 1].tolist(),
                "axis": r[i, :, 2].tolist(),
                "width_m": float(self.widths_m[i]),
                "score": float(self.scores[i]),
                "sample_point": self.sample_points[i].tolist(),
            }
            for i in range(len(self))
        ]
