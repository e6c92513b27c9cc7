"""The paper's clutter-removal protocol as a client of the three services (gRPC).

A round (paper, section V-E and its protocol table): ten of the 27 test objects are poured
into the tray (the robot service draws them from the round's seed), then, until the round ends:
capture (passive: the two static sensors; active: the wrist sensor's TSDF sweep), detect,
plan, execute the best plan. The round ends when the tray is empty, when no grasp was found
(no grasp detected, or none the planner could make feasible) in 3 attempts in a row, when the
same failure happens on the same object 3 times (``same_failure_in_a_row``: in consecutive
attempts, as the paper's text has it), or after ``max_attempts`` (a bound, 30).

Bookkeeping: every attempt is a JSON line in OUT/results.jsonl, with the round's seed, the
object, the grasp, its utility, the outcome, the failure cause and the seconds spent in each
service. A round's lines are committed together with its "round" line, by rewriting the file
atomically, so an interrupted run loses at most the round in progress, which is redone from
its start (same seed, same scene) when the runner starts again; finished rounds are never
repeated and no attempt is recorded twice.

Failure causes, as the paper counts them: ``perception`` (executed as planned but the object
was not held: the fingers closed on nothing, or no object was between both pads when they
closed), ``collision_before_closing`` (the arm or the gripper hit something first, or knocked
an object out of the tray), ``dropped_after_lift`` (held between both pads at closing, not
after the lift and the hold), ``no_feasible_plan`` (detected grasps, none
executable; or no grasp detected). Grasp success rate = successful grasps / executed grasps;
``no_feasible_plan`` events are recorded but are not executed grasps.
"""

from __future__ import annotations

from collections import Counter
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from graspd.schema.errors import InvalidArgumentError
from graspd.schema.transforms import rotations_from_quaternions
from graspd.v1 import robot_pb2

ROBOT_CAUSE = {
    robot_pb2.FAILURE_CAUSE_NO_CONTACT: "perception",
    robot_pb2.FAILURE_CAUSE_SLIPPED_OR_DROPPED: "dropped_after_lift",
    robot_pb2.FAILURE_CAUSE_COLLISION_BEFORE_CLOSING: "collision_before_closing",
    robot_pb2.FAILURE_CAUSE_OBJECT_KNOCKED_OUT: "collision_before_closing",
}
CAUSES = ("perception", "collision_before_closing", "dropped_after_lift", "no_feasible_plan")


def failure_cause(robot_cause: int, object_name: str) -> str:
    """The paper's failure cause of a failed execution. The robot reports SLIPPED_OR_DROPPED
    when something touched the pads but nothing was held after the lift; it names an object
    only when one was between both pads at closing. Without one the grasp never formed: the
    paper's perception error (executed as planned, the object not grasped), not a drop. (The
    name, not the id: object 0 is a scene's first object, and 0 is also the id's "none".)"""
    if robot_cause == robot_pb2.FAILURE_CAUSE_SLIPPED_OR_DROPPED and not object_name:
        return "perception"
    return ROBOT_CAUSE.get(robot_cause, "perception")


ABOVE_PLANE_MODES = ("auto", "always", "never", "after_no_plan")


@dataclass(frozen=True)
class ClutterConfig:
    scenario: str = "passive"  # passive | active
    rounds: int = 1
    seed: int = 0
    out: Path = Path("runs/clutter")
    detection: str = "127.0.0.1:50051"
    planner: str = "127.0.0.1:50052"
    robot: str = "127.0.0.1:50053"
    robot_token: str | None = None  # the robot service's bearer token, when it has one
    num_samples: int = 500
    # GPD hands the planner the grasps its classifier calls positive (paper, section V-D:
    # "hundreds of grasp candidates"): the best max_grasps of those scoring at least min_score.
    min_score: float = 0.5
    max_grasps: int = 300
    # Score each candidate as the mean over its grasp image and the image's three mirror
    # images (the detection service's mirror_average: 4x the classify stage). Off by default
    # (measured: docs/training.md, "Mirror averaging at test time").
    mirror_average: bool = False
    # The hand GPD searches for: the one the shipped networks were trained with (GPD's default:
    # 1 cm fingers, 12 cm outer diameter, 6 cm deep, 2 cm high, 1 cm initial bite), since the
    # grasp images are the closing region scaled to the unit cube and a 9 cm hand (GPD's
    # Baxter configuration) would show the network images 4/3 larger than any it learnt from.
    # Baxter's width range comes from the aperture filter instead, so that the best max_grasps
    # are grasps the gripper can make: the paper's 3-7 cm, asked of the planner too (narrower
    # ranges were measured and did not pay: docs/clutter.md, "The runner's choices and the
    # evidence").
    min_aperture_m: float = 0.03
    max_aperture_m: float = 0.07
    hand: tuple[tuple[str, float], ...] = (
        ("finger_width_m", 0.01),
        ("outer_diameter_m", 0.12),
        ("depth_m", 0.06),
        ("height_m", 0.02),
        ("init_bite_m", 0.01),
    )
    # Samples only on points more than this far above the tray's floor (the detection
    # service's sample_above_plane_m), on the attempts above_plane says: "always", "never",
    # "after_no_plan" (the attempts that follow one without a feasible plan) or "auto":
    # always in the active scenario, never in the passive one. The wrist sensor sees the
    # floor everywhere (half its cloud in a full tray, more as it empties), and a sample on
    # it yields no grasp; passing the floor over helps the active scenario and not the
    # passive one (docs/clutter.md).
    sample_above_plane_m: float = 0.01
    above_plane: str = "auto"
    max_attempts: int = 30
    no_grasp_limit: int = 3
    # After an attempt with no feasible plan, the next may sample this many times more
    # candidates (2: 500, 1,000, 2,000), since the scene has not changed. Off (1) by default:
    # the extra grasps clear a little more of the tray at the cost of the success rate
    # (docs/clutter.md).
    retry_sample_factor: int = 1
    # A plan whose grasp lies within this distance (m) and approach angle (rad) of a grasp that
    # already failed in this round is passed over for the next best (0: never): a collision
    # before closing leaves the scene as it was, the same cloud gives the same grasps, and
    # with the score in the utility the same plan would come first again until the round
    # ended on "the same failure 3 times".
    avoid_failed_m: float = 0.02
    avoid_failed_rad: float = 0.35
    same_failure_limit: int = 3
    # The paper's protocol table says "the same failure occurs on the same object 3 times",
    # and that is the default; its text says "three times in a row". With
    # same_failure_in_a_row only consecutive executed attempts count: a success or another
    # failure in between starts the count again (an attempt without a plan neither counts nor
    # breaks the row: nothing was executed).
    same_failure_in_a_row: bool = False
    # The paper righted objects that landed where they could not be grasped (section V-A);
    # the robot service does the same unless asked to keep the poses (ResetScene).
    keep_poured_poses: bool = False
    timeout_s: float = 120.0
    retry_for_s: float = 180.0  # how long a service may be unavailable before the run fails
    round_retries: int = 3
    # Keep each attempt's scene (the cloud, the detected grasps, the planner's verdict on each
    # and the one executed) in OUT/scenes/, for `graspd view OUT`; it changes no result.
    record_scenes: bool = False

    def __post_init__(self) -> None:
        if self.above_plane not in ABOVE_PLANE_MODES:
            raise InvalidArgumentError(
                "above_plane", f"must be one of {ABOVE_PLANE_MODES}, got {self.above_plane!r}"
            )
        if not (np.isfinite(self.sample_above_plane_m) and self.sample_above_plane_m >= 0):
            raise InvalidArgumentError(
                "sample_above_plane_m", f"must be at least 0 m, got {self.sample_above_plane_m}"
            )
        if self.retry_sample_factor < 1:
            raise InvalidArgumentError(
                "retry_sample_factor", f"must be at least 1, got {self.retry_sample_factor}"
            )
        for name in ("avoid_failed_m", "avoid_failed_rad"):
            if not getattr(self, name) >= 0.0:
                raise InvalidArgumentError(name, f"must be at least 0, got {getattr(self, name)}")
        if not 0.0 <= self.min_score <= 1.0:
            raise InvalidArgumentError("min_score", f"must be in [0, 1], got {self.min_score}")

    def round_seed(self, index: int) -> int:
        return self.seed * 1000 + index

    def above_plane_after(self, no_plan_attempts: int) -> float | None:
        """The sample_above_plane_m to ask for after this many attempts in a row found no
        feasible plan (None: sample the floor too)."""
        mode = self.above_plane
        if mode == "auto":
            mode = "always" if self.scenario == "active" else "never"
        if mode == "never" or (mode == "after_no_plan" and no_plan_attempts == 0):
            return None
        return self.sample_above_plane_m

    def samples_after(self, no_plan_attempts: int) -> int:
        """Candidates to sample after this many attempts in a row found no feasible plan
        (within the detection service's 20,000)."""
        return min(self.num_samples * self.retry_sample_factor**no_plan_attempts, 20_000)


class SameFailureRule:
    """The protocol's third ending: the same failure on the same object ``limit`` times in a
    round (or, ``in_a_row``, in consecutive executed attempts)."""

    def __init__(self, limit: int, in_a_row: bool = False) -> None:
        self.limit, self.in_a_row = limit, in_a_row
        self.counts: Counter = Counter()
        self.last: tuple | None = None

    def ends_round(self, outcome: str, cause_key: tuple) -> bool:
        """Record one attempt's outcome and (object, cause); True when the round ends here."""
        if outcome == "no_feasible_plan":
            return False
        # A failure that touched no known object cannot repeat "on the same object".
        key = cause_key if outcome == "failure" and cause_key[0] is not None else None
        if self.in_a_row and key != self.last:
            self.counts.clear()
        self.last = key
        if key is None:
            return False
        self.counts[key] += 1
        return self.counts[key] >= self.limit


def first_untried(
    plans, failed: list[tuple[np.ndarray, np.ndarray]], distance_m: float, angle_rad: float
) -> int:
    """Index of the best plan (GraspPlan messages, best first) whose grasp is not within
    distance_m and angle_rad of approach of a grasp that failed (position, approach); 0 when
    every plan is, so that the attempt is still made, or when distance_m is 0."""
    if not failed or distance_m <= 0.0:
        return 0
    pos = np.array([f[0] for f in failed])
    app = np.array([f[1] for f in failed])
    cos_limit = np.cos(angle_rad)
    for i, p in enumerate(plans):
        q, a = position_approach(grasp_dict(p.grasp))
        near = (np.linalg.norm(pos - q, axis=1) <= distance_m) & (app @ a >= cos_limit)
        if not near.any():
            return i
    return 0


def grasp_dict(g) -> dict:
    o = g.pose.orientation
    return {
        "position": [g.pose.position.x, g.pose.position.y, g.pose.position.z],
        "quaternion": {"x": o.x, "y": o.y, "z": o.z, "w": o.w},
    }


def position_approach(grasp: dict) -> tuple[np.ndarray, np.ndarray]:
    """A recorded grasp's position and approach (its frame's x axis, GPD's convention)."""
    q = grasp["quaternion"]
    rot = rotations_from_quaternions(np.array([q["x"], q["y"], q["z"], q["w"]]))[0]
    return np.asarray(grasp["position"], dtype=np.float64), rot[:, 0]
