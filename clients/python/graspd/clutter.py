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

import json
import logging
import time
from collections import Counter
from dataclasses import asdict, dataclass
from pathlib import Path

import numpy as np

from graspd.client import DetectionClient, PlannerClient, RobotClient
from graspd.clutter_stats import rate_intervals, round_key, round_totals
from graspd.machine import machine_record
from graspd.v1 import detection_pb2, planning_pb2, robot_pb2
from services.common.errors import InvalidArgumentError
from services.common.files import write_atomic
from services.common.transforms import rotations_from_quaternions

log = logging.getLogger("graspd.clutter")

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
    # (measured in docs/results.md, section 15).
    mirror_average: bool = False
    # The hand GPD searches for: the one the shipped networks were trained with (GPD's default:
    # 1 cm fingers, 12 cm outer diameter, 6 cm deep, 2 cm high, 1 cm initial bite), since the
    # grasp images are the closing region scaled to the unit cube and a 9 cm hand (GPD's
    # Baxter configuration) shows the network images 4/3 larger than any it learnt from.
    # Baxter's width range comes from the aperture filter instead, so that the best max_grasps
    # are grasps the gripper can make: the paper's 3-7 cm, asked of the planner too. (4 cm
    # until the pads had torsional friction: before, 2 of 21 grasps measured 3-4 cm wide held
    # in trial rounds, long thin objects pivoting out between two point contacts; with it,
    # lone bananas held 15 of 16 grasps, most of them 3.1-4.0 cm.) 3.4-6.6 cm (4 mm inside
    # the pads' 30.0-71.7 mm gap at either end) was measured too: in
    # docs/clutter/passive_gelatin_box, active_floor_sampled and the two *_previous_net runs,
    # grasps measured 3.0-3.4 cm held 35 of 60 and 6.6-7.0 cm 46 of 71, those between 536 of
    # 626, but over whole runs the narrower range did not pay (README: the plans it removed
    # were on objects whose other grasps failed about as often).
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
    # floor everywhere: in full trays the floor is 51-63% of its cloud and 28-42% of the
    # waist sensors', more as the tray empties, and a sample on it yields no grasp. Measured
    # on seed 1 (README): active clearance rose, passive grasp success fell (the extra grasps
    # went to objects the floor-sampled run had left alone) with no gain in clearance.
    sample_above_plane_m: float = 0.01
    above_plane: str = "auto"
    max_attempts: int = 30
    no_grasp_limit: int = 3
    # After an attempt with no feasible plan, the next may sample this many times more
    # candidates (2: 500, 1,000, 2,000), since the scene has not changed. Off (1) by default:
    # measured on the passive benchmark (seed 1, 15 rounds), the attempts at 1,000 and 2,000
    # samples held 11 of 35 grasps (those at 500: 97 of 144), so the tray's leftovers were
    # cleared a little further (72% instead of 70%) at the cost of the success rate.
    retry_sample_factor: int = 1
    # A plan whose grasp lies within this distance (m) and approach angle (rad) of a grasp that
    # already failed in this round is passed over for the next best (0: never): a collision
    # before closing leaves the scene as it was, the same cloud gives the same grasps, and
    # with the score in the utility the same plan came first again until the round ended on
    # "the same failure 3 times" (seed 1 passive: 6 of 15 rounds, 2 with the same grasp).
    avoid_failed_m: float = 0.02
    avoid_failed_rad: float = 0.35
    same_failure_limit: int = 3
    # The paper's protocol table says "the same failure occurs on the same object 3 times", as
    # the issue does, and that is the default; its text says "three times in a row". With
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


RETRYABLE = ("UNAVAILABLE",)


class RoundInterrupted(Exception):
    """The robot lost its scene (it restarted): the round is redone from its start."""


def read_results(path: Path) -> list[dict]:
    if not path.is_file():
        return []
    return [json.loads(line) for line in path.read_text().splitlines() if line.strip()]


class ClutterRunner:
    def __init__(self, config: ClutterConfig) -> None:
        self.config = config
        self.out = Path(config.out)
        self.results_path = self.out / "results.jsonl"
        c = config
        self.detection = DetectionClient(c.detection, timeout_s=c.timeout_s)
        self.planner = PlannerClient(c.planner, timeout_s=c.timeout_s)
        self.robot = RobotClient(c.robot, timeout_s=c.timeout_s, token=c.robot_token)
        self.first_capture: robot_pb2.CaptureResponse | None = None
        self._robot_interrupted = False
        self._manifest_entry: dict | None = None
        # The robot session survives a runner restart: a killed runner's successor continues
        # it instead of waiting for its lease to run out.
        self.session_path = self.out / "robot_session.json"
        if self.session_path.is_file():
            self.robot.session_id = json.loads(self.session_path.read_text())["session_id"]

    def close(self) -> None:
        for c in (self.detection, self.planner, self.robot):
            c.close()

    def _retry(self, service: str, fn, *args, robot_state_lost_ok: bool = False):
        """Call fn; while the service is unavailable (down, restarting) or the robot is busy
        with an earlier call, say so, wait with exponential backoff and try again, up to
        ``retry_for_s``. A robot that comes back without our session has lost its scene:
        RoundInterrupted."""
        from graspd.rpc import GraspdError

        delay, waited = 0.5, 0.0
        while True:
            try:
                return fn(*args)
            except GraspdError as exc:
                if (
                    service == "robot"
                    and exc.code == "FAILED_PRECONDITION"
                    and ("not the robot's session" in exc.message or "no session" in exc.message)
                ):
                    # A restarted robot knows neither our session nor our scene.
                    raise RoundInterrupted(f"robot came back without the scene: {exc}") from exc
                # A runner killed mid-call leaves that call running on the robot (an Execute
                # takes seconds): its successor, with the same session, waits for it to end.
                busy = (
                    service == "robot"
                    and exc.code == "FAILED_PRECONDITION"
                    and "busy with another call" in exc.message
                )
                if not (busy or exc.code in RETRYABLE) or waited >= self.config.retry_for_s:
                    raise
                what = "busy" if busy else "unavailable"
                log.warning("%s service %s (%s); retrying in %.1f s", service, what, exc, delay)
                print(f"{service} service {what}; retrying in {delay:.1f} s", flush=True)
                time.sleep(delay)
                waited += delay
                delay = min(2 * delay, 8.0)
                if service == "robot" and not robot_state_lost_ok and not busy:
                    # Whatever the robot was doing, its scene may be gone once it is back.
                    self._robot_interrupted = True

    def _robot_call(self, fn, *args):
        out = self._retry("robot", fn, *args)
        if self._robot_interrupted:
            # The robot was unreachable for a while: a restart loses the scene, and even an
            # answer after the outage may be from a fresh one. Redo the round.
            raise RoundInterrupted("the robot service was unavailable during the round")
        return out

    def finished_rounds(self) -> set[tuple[str, int]]:
        return {
            (r["scenario"], r["round"])
            for r in read_results(self.results_path)
            if r["type"] == "round"
        }

    def write_manifest(self, detection_model: str | None = None) -> dict:
        """Add this invocation to manifest.json: the configuration, the commit, the machine
        (CPU model and instruction sets, package versions) and, once the first detection has
        answered, the detection service's model (weights sha256, backend, precision). A run
        resumed elsewhere appends its own entry: its figures came from more than one machine."""
        path = self.out / "manifest.json"
        doc = json.loads(path.read_text()) if path.is_file() else {"invocations": []}
        if self._manifest_entry is None:
            self._manifest_entry = {
                "started": time.strftime("%Y-%m-%dT%H:%M:%SZ", time.gmtime()),
                "config": self._config_record(),
                **machine_record(),
                "detection_model": None,
            }
            doc["invocations"].append(self._manifest_entry)
        else:
            doc["invocations"][-1] = self._manifest_entry
        if detection_model is not None:
            self._manifest_entry["detection_model"] = detection_model
            doc["invocations"][-1] = self._manifest_entry
        write_atomic(path, json.dumps(doc, indent=1))
        return doc

    def _config_record(self) -> dict:
        doc = json.loads(json.dumps(asdict(self.config), default=str))
        if doc.get("robot_token"):
            doc["robot_token"] = "(set, not recorded)"  # a secret has no place in a record
        return doc

    def run(self) -> dict:
        """Run the rounds not finished yet; return the summary of everything recorded."""
        self.out.mkdir(parents=True, exist_ok=True)
        self.write_manifest()
        done = self.finished_rounds()
        for index in range(self.config.rounds):
            if (self.config.scenario, index) in done:
                continue
            for _ in range(self.config.round_retries + 1):
                try:
                    lines = self.run_round(index)
                    break
                except RoundInterrupted as exc:
                    log.warning("round %d interrupted (%s): redoing it from its start", index, exc)
                    print(f"round {index} interrupted ({exc}); redoing it", flush=True)
            else:
                raise RuntimeError(
                    f"round {index} interrupted {self.config.round_retries + 1} times"
                )
            existing = self.results_path.read_text() if self.results_path.is_file() else ""
            write_atomic(self.results_path, existing + "".join(json.dumps(x) + "\n" for x in lines))
        summary = summarize(read_results(self.results_path))
        write_atomic(self.out / "summary.json", json.dumps(summary, indent=1))
        return summary

    def run_round(self, index: int) -> list[dict]:
        c = self.config
        seed = c.round_seed(index)
        t_round = time.perf_counter()
        self._robot_interrupted = False
        reset = self._retry(
            "robot",
            self.robot.reset,
            seed,
            (),
            c.keep_poured_poses,
            robot_state_lost_ok=True,
        )
        write_atomic(self.session_path, json.dumps({"session_id": reset.session_id}))
        objects = {o.id: o.name for o in reset.objects}
        attempts: list[dict] = []
        removed: set[int] = set()
        no_grasp = 0
        same_failure = SameFailureRule(c.same_failure_limit, c.same_failure_in_a_row)
        failed: list[tuple[np.ndarray, np.ndarray]] = []  # (position, approach) of failures
        end = "max_attempts"
        for attempt in range(c.max_attempts):
            state = self._robot_call(self.robot.state)
            left = [o for o in state.objects if o.in_tray]
            if not left:
                end = "tray_empty"
                break
            rec, cause_key = self.attempt(
                index,
                seed,
                attempt,
                state,
                c.samples_after(no_grasp),
                failed,
                c.above_plane_after(no_grasp),
            )
            attempts.append(rec)
            print(
                f"{c.scenario} round {index} attempt {attempt}: {rec['outcome']}"
                + (f" ({rec['failure_cause']})" if rec["failure_cause"] else "")
                + (f" {rec['object_name']}" if rec.get("object_name") else ""),
                flush=True,
            )
            removed.update(rec.pop("_removed"))
            if rec["outcome"] == "no_feasible_plan":
                no_grasp += 1
                if no_grasp >= c.no_grasp_limit:
                    end = "no_grasp_3_in_a_row"
                    break
                continue
            no_grasp = 0
            if rec["outcome"] == "failure":
                failed.append(_position_approach(rec["grasp"]))
            if same_failure.ends_round(rec["outcome"], cause_key):
                end = "same_failure_3_times"
                break
        else:
            if not [o for o in self._robot_call(self.robot.state).objects if o.in_tray]:
                end = "tray_empty"
        executed = [a for a in attempts if a["outcome"] != "no_feasible_plan"]
        successes = sum(a["outcome"] == "success" for a in executed)
        round_line = {
            "type": "round",
            "scenario": c.scenario,
            "round": index,
            "round_seed": seed,
            "objects": len(objects),
            "object_names": sorted(objects.values()),
            "objects_removed": successes,
            "objects_out_of_tray": len(removed),
            "righted": [objects[i] for i in reset.righted_object_ids],
            "attempts": len(executed),
            "successes": successes,
            "no_plan_events": len(attempts) - len(executed),
            "end_reason": end,
            "seconds": time.perf_counter() - t_round,
        }
        log.info("round %d: %s", index, round_line)
        return [*attempts, round_line]

    def attempt(
        self,
        index: int,
        seed: int,
        attempt: int,
        state,
        num_samples: int | None = None,
        failed: list[tuple[np.ndarray, np.ndarray]] | None = None,
        above_plane: float | None = None,
    ) -> tuple[dict, tuple]:
        c = self.config
        secs: dict[str, float] = {}
        t = time.perf_counter()
        cap = self._robot_call(self.robot.capture, c.scenario)
        secs["robot_capture"] = time.perf_counter() - t
        if self.first_capture is None:
            self.first_capture = cap
        req = detection_pb2.DetectGraspsRequest(cloud=cap.cloud)
        req.params.num_samples = num_samples or c.num_samples
        req.params.min_score = c.min_score
        req.params.max_grasps = c.max_grasps
        if c.mirror_average:
            req.params.mirror_average = True
        req.params.min_aperture_m = c.min_aperture_m
        req.params.max_aperture_m = c.max_aperture_m
        if above_plane is not None:
            req.params.sample_above_plane_m = above_plane
        for name, value in c.hand:
            setattr(req.hand, name, value)
        req.params.seed = seed * 100 + attempt
        t = time.perf_counter()
        det = self._retry("detection", self.detection.detect_request, req)
        secs["detection"] = time.perf_counter() - t
        if self._manifest_entry is not None and self._manifest_entry["detection_model"] is None:
            self.write_manifest(det.stats.model)
        t = time.perf_counter()
        plans = self._retry(
            "planner",
            self.planner.plan,
            planning_pb2.PlanGraspsRequest(
                grasps=det.grasps,
                cloud=cap.cloud.cloud,
                joint_state=state.joint_state,
                params=planning_pb2.PlannerParams(
                    min_width_m=c.min_aperture_m, max_width_m=c.max_aperture_m
                ),
            ),
        )
        secs["planner"] = time.perf_counter() - t
        rec = {
            "type": "attempt",
            "scenario": c.scenario,
            "round": index,
            "round_seed": seed,
            "attempt": attempt,
            "num_samples": req.params.num_samples,
            "sample_above_plane_m": above_plane,
            "mirror_average": c.mirror_average,
            "grasps_detected": len(det.grasps),
            "plans": len(plans.plans),
            "pruned": {
                "width": plans.pruned.width,
                "no_ik": plans.pruned.no_ik,
                "joint_limits": plans.pruned.joint_limits,
                "collision": plans.pruned.collision,
            },
            "seconds": secs,
            "_removed": [],
        }
        if not plans.plans:
            rec.update(
                outcome="no_feasible_plan",
                failure_cause="no_feasible_plan",
                object_id=None,
                object_name=None,
                grasp=None,
                utility=None,
            )
            return rec, (None, "no_feasible_plan")
        pick = first_untried(plans.plans, failed or [], c.avoid_failed_m, c.avoid_failed_rad)
        best = plans.plans[pick]
        rec["passed_over"] = pick
        t = time.perf_counter()
        out = self._robot_call(self.robot.execute, best)
        secs["robot_execute"] = time.perf_counter() - t
        g = best.grasp
        cause = None if out.success else failure_cause(out.failure_cause, out.object_name)
        rec.update(
            outcome="success" if out.success else "failure",
            failure_cause=cause,
            robot_cause=robot_pb2.FailureCause.Name(out.failure_cause),
            collided_with=out.collided_with or None,
            collision_detail=out.collision_detail or None,
            pad_depth_m=best.pad_depth_m,
            object_id=out.object_id if out.object_name else None,
            object_name=out.object_name or None,
            grasp={
                **_grasp_dict(g),
                "width_m": g.width_m,
                "score": g.score,
            },
            utility=best.utility,
            simulated_seconds=out.simulated_seconds,
            _removed=list(out.removed_object_ids),
        )
        # The object a failure happened on: the one held or touched, else the one hit.
        hit = out.collided_with if out.collided_with.startswith("object ") else None
        return rec, (out.object_name or hit, cause)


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
        q, a = _position_approach(_grasp_dict(p.grasp))
        near = (np.linalg.norm(pos - q, axis=1) <= distance_m) & (app @ a >= cos_limit)
        if not near.any():
            return i
    return 0


def _grasp_dict(g) -> dict:
    o = g.pose.orientation
    return {
        "position": [g.pose.position.x, g.pose.position.y, g.pose.position.z],
        "quaternion": {"x": o.x, "y": o.y, "z": o.z, "w": o.w},
    }


def _position_approach(grasp: dict) -> tuple[np.ndarray, np.ndarray]:
    """A recorded grasp's position and approach (its frame's x axis, GPD's convention)."""
    q = grasp["quaternion"]
    rot = rotations_from_quaternions(np.array([q["x"], q["y"], q["z"], q["w"]]))[0]
    return np.asarray(grasp["position"], dtype=np.float64), rot[:, 0]


def summarize(records: list[dict]) -> dict:
    """The paper's results table per scenario, from the recorded rounds and attempts (of one
    run, or of several with different seeds pooled), with 95% intervals from resampling the
    rounds (clutter_stats.py)."""
    out: dict[str, dict] = {}
    totals = round_totals(records)
    for scenario in sorted({r["scenario"] for r in records}):
        rounds = [r for r in records if r["type"] == "round" and r["scenario"] == scenario]
        # Keyed by round seed, so that pooled runs (graspd bench summarize) do not mix one
        # run's unfinished round into another's finished round of the same index.
        done = {round_key(r) for r in rounds}
        attempts = [
            r
            for r in records
            if r["type"] == "attempt" and r["scenario"] == scenario and round_key(r) in done
        ]
        mine = [t for t in totals if t.scenario == scenario]  # the counts, once (clutter_stats)
        executed = sum(t.attempts for t in mine)
        successes = sum(t.successes for t in mine)
        objects = sum(t.objects for t in mine)
        failures = Counter(a["failure_cause"] for a in attempts if a["failure_cause"])
        secs: dict[str, list[float]] = {}
        for a in attempts:
            for k, v in a["seconds"].items():
                secs.setdefault(k, []).append(v)
        out[scenario] = {
            "rounds": len(rounds),
            "objects": objects,
            "objects_removed": successes,
            "attempts": executed,
            "successes": successes,
            "failures": executed - successes,
            "grasp_success_rate": successes / executed if executed else None,
            "clearance_rate": successes / objects if objects else None,
            **rate_intervals(mine),
            "runner_seeds": sorted({round_key(r) // 1000 for r in rounds}),
            "failure_causes": {c: failures.get(c, 0) for c in CAUSES},
            "end_reasons": dict(Counter(r["end_reason"] for r in rounds)),
            # Rounds recorded before righting existed carry no list.
            "objects_righted": sum(len(r.get("righted", ())) for r in rounds),
            "mean_seconds": {k: sum(v) / len(v) for k, v in secs.items()},
        }
    return out


def summary_png(summary: dict, path: Path) -> Path:
    import io

    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    scenarios = list(summary)
    fig, (a, b) = plt.subplots(1, 2, figsize=(10, 4))
    x = range(len(scenarios))
    sr = [100 * (summary[s]["grasp_success_rate"] or 0) for s in scenarios]
    cl = [100 * (summary[s]["clearance_rate"] or 0) for s in scenarios]
    a.bar([i - 0.2 for i in x], sr, 0.4, label="grasp success rate")
    a.bar([i + 0.2 for i in x], cl, 0.4, label="objects cleared")
    paper = {"passive": (84, 77), "active": (93, 90)}
    for i, s in enumerate(scenarios):
        if s in paper:
            a.plot([i - 0.4, i], [paper[s][0]] * 2, "k--", lw=1)
            a.plot([i, i + 0.4], [paper[s][1]] * 2, "k:", lw=1)
    a.set_xticks(list(x), scenarios)
    a.set_ylim(0, 100)
    a.set_ylabel("%")
    a.set_title("clutter removal (dashed: paper's Baxter)")
    a.legend(loc="lower right", fontsize=8)
    bottom = [0] * len(scenarios)
    for cause in CAUSES:
        vals = [summary[s]["failure_causes"][cause] for s in scenarios]
        b.bar(list(x), vals, 0.5, bottom=bottom, label=cause)
        bottom = [p + v for p, v in zip(bottom, vals, strict=True)]
    b.set_xticks(list(x), scenarios)
    b.set_title("failures by cause")
    b.legend(fontsize=8)
    fig.tight_layout()
    buf = io.BytesIO()
    fig.savefig(buf, format="png", dpi=100)
    plt.close(fig)
    return write_atomic(path, buf.getvalue())
