"""What the viewer shows: one scene (a cloud, its grasps, and what the planner and the robot
made of them), with its two encodings: JSON for the page and a compressed NPZ for a recorded
clutter run (``OUT/scenes/``, beside results.jsonl).

The page gets every array as base64 of little-endian float32 (points) or uint8 (colours), so a
300,000-point cloud is 3.6 MB of JSON rather than tens of megabytes of numbers.
"""

from __future__ import annotations

import base64
import io
import json
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from graspd.grasps import GraspSet
from graspd.schema.errors import InvalidArgumentError
from graspd.schema.files import write_atomic

# GPD's hand (services/detection/hand.py, the proto's defaults): what a grasp is drawn with.
DEFAULT_HAND = {"finger_width_m": 0.01, "outer_diameter_m": 0.12, "depth_m": 0.06, "height_m": 0.02}
MAX_DISPLAY_POINTS = 300_000
PLANNED = "planned"


@dataclass
class Scene:
    """A cloud and its grasps, best first. ``reasons`` (one per grasp, when a planner was
    asked): "planned" or the PruneReason's name in lower case ("gripper_collision", "no_ik",
    ...); ``utilities`` the planned ones' utility (NaN for the others); ``chosen`` the grasp the
    robot executed (-1: none); ``info`` the attempt's record or the scan's description."""

    points: np.ndarray
    grasps: GraspSet
    colors: np.ndarray | None = None
    viewpoints: np.ndarray = field(default_factory=lambda: np.zeros((0, 3)))
    hand: dict[str, float] = field(default_factory=lambda: dict(DEFAULT_HAND))
    reasons: list[str] | None = None
    utilities: np.ndarray | None = None
    chosen: int = -1
    title: str = ""
    info: dict = field(default_factory=dict)

    def __post_init__(self) -> None:
        pts = np.asarray(self.points, dtype=np.float64).reshape(-1, 3)
        keep = np.isfinite(pts).all(axis=1)
        self.points = pts[keep]
        if self.colors is not None:
            colors = np.asarray(self.colors).reshape(-1, 3)
            colors = colors[keep] if len(colors) == len(keep) else None
            # one colour for every point (a PCD's rgb field of zeros) says nothing: by height
            constant = colors is not None and (len(colors) == 0 or (colors == colors[0]).all())
            self.colors = None if constant else colors
        self.viewpoints = np.asarray(self.viewpoints, dtype=np.float64).reshape(-1, 3)
        if self.reasons is not None and len(self.reasons) != len(self.grasps):
            raise ValueError(f"{len(self.reasons)} reasons for {len(self.grasps)} grasps")

    def with_hand(self, hand) -> Scene:
        """This scene drawn with a request's HandGeometry (its set fields over GPD's)."""
        for name in DEFAULT_HAND:
            if hand is not None and hand.HasField(name):
                self.hand[name] = getattr(hand, name)
        return self

    def with_plans(self, response, chosen: int = -1) -> Scene:
        """The planner's PlanGraspsResponse for these grasps (in their order)."""
        from graspd.schema.wire import prune_reason_name

        n = len(self.grasps)
        reasons = [prune_reason_name(r) for r in response.reasons]
        if len(reasons) != n:  # a planner that gives no reasons: the planned ones are known
            reasons = ["pruned"] * n
        utilities = np.full(n, np.nan)
        for plan in response.plans:
            utilities[plan.grasp_index] = plan.utility
            reasons[plan.grasp_index] = PLANNED
        self.reasons = [PLANNED if r == "unspecified" else r for r in reasons]
        self.utilities = utilities
        self.chosen = chosen
        return self

    # --- the page's JSON -------------------------------------------------------------------

    def display_points(self, max_points: int = MAX_DISPLAY_POINTS) -> np.ndarray:
        """Indices of the points the page draws: all of them, or a seeded subset."""
        n = len(self.points)
        if n <= max_points:
            return np.arange(n)
        return np.sort(np.random.default_rng(0).choice(n, max_points, replace=False))

    def to_json(self, max_points: int = MAX_DISPLAY_POINTS) -> dict:
        keep = self.display_points(max_points)
        g = self.grasps
        rot = g.rotations.reshape(len(g), 9) if len(g) else np.zeros((0, 9))

        def rounded(a: np.ndarray, digits: int = 5) -> list:
            return [round(float(v), digits) for v in np.asarray(a).ravel()]

        return {
            "title": self.title,
            "frame_id": g.frame_id,
            "point_count": len(self.points),
            "points": _b64(self.points[keep].astype("<f4")),
            "colors": None if self.colors is None else _b64(_u8(self.colors[keep])),
            "viewpoints": self.viewpoints.round(5).tolist(),
            "hand": self.hand,
            "grasps": {
                "position": rounded(g.positions),
                "rotation": rounded(rot),  # row-major, columns approach, binormal, axis
                "width": rounded(g.widths_m),
                "score": rounded(g.scores, 4),
                "reason": self.reasons,
                "utility": None
                if self.utilities is None
                else [None if not np.isfinite(u) else round(float(u), 4) for u in self.utilities],
            },
            "chosen": int(self.chosen),
            "info": self.info,
        }

    # --- a recorded run's NPZ --------------------------------------------------------------

    def to_npz(self) -> bytes:
        g = self.grasps
        arrays = {
            "points": self.points.astype(np.float32),
            "viewpoints": self.viewpoints,
            "grasp_positions": g.positions,
            "grasp_quaternions": g.quaternions,
            "grasp_widths": g.widths_m,
            "grasp_scores": g.scores,
            "grasp_samples": g.sample_points,
            "meta": np.array(
                json.dumps(
                    {
                        "title": self.title,
                        "frame_id": g.frame_id,
                        "hand": self.hand,
                        "reasons": self.reasons,
                        "chosen": self.chosen,
                        "info": self.info,
                    }
                )
            ),
        }
        if self.colors is not None:
            arrays["colors"] = _u8(self.colors)
        if self.utilities is not None:
            arrays["utilities"] = self.utilities
        buf = io.BytesIO()
        np.savez_compressed(buf, **arrays)
        return buf.getvalue()

    @classmethod
    def from_npz(cls, source: str | Path | bytes, field: str = "scene") -> Scene:
        try:
            data = Path(source).read_bytes() if isinstance(source, (str, Path)) else source
            with np.load(io.BytesIO(data), allow_pickle=False) as z:
                meta = json.loads(str(z["meta"]))
                grasps = GraspSet(
                    z["grasp_positions"].reshape(-1, 3),
                    z["grasp_quaternions"].reshape(-1, 4),
                    z["grasp_widths"],
                    z["grasp_scores"],
                    z["grasp_samples"].reshape(-1, 3),
                    meta.get("frame_id", ""),
                )
                return cls(
                    points=z["points"],
                    grasps=grasps,
                    colors=z["colors"] if "colors" in z.files else None,
                    viewpoints=z["viewpoints"],
                    hand={**DEFAULT_HAND, **meta.get("hand", {})},
                    reasons=meta.get("reasons"),
                    utilities=z["utilities"] if "utilities" in z.files else None,
                    chosen=int(meta.get("chosen", -1)),
                    title=meta.get("title", ""),
                    info=meta.get("info", {}),
                )
        except (OSError, ValueError, KeyError, json.JSONDecodeError) as exc:
            raise InvalidArgumentError(field, f"is not a recorded scene: {exc}") from exc

    def save(self, path: str | Path) -> Path:
        return write_atomic(path, self.to_npz())


def _b64(a: np.ndarray) -> str:
    return base64.b64encode(np.ascontiguousarray(a).tobytes()).decode("ascii")


def _u8(colors: np.ndarray) -> np.ndarray:
    c = np.asarray(colors)
    if c.dtype.kind == "f":  # 0-1 floats, as open3d writes them
        c = np.clip(np.round(c * 255.0), 0, 255)
    return c.astype(np.uint8).reshape(-1, 3)


def scene_path(run_dir: str | Path, round_index: int, attempt: int) -> Path:
    """Where a recorded run keeps one attempt's scene."""
    return Path(run_dir) / "scenes" / f"round{round_index:03d}_attempt{attempt:02d}.npz"
