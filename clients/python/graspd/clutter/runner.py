"""The clutter-removal runner: a client of the three services that plays the protocol's rounds
(protocol.py) and commits each finished round to OUT/results.jsonl (records.py)."""

from __future__ import annotations

import json
import logging
import time
from collections.abc import Callable
from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np

from graspd.client import DetectionClient, PlannerClient, RobotClient
from graspd.clutter.protocol import (
    ClutterConfig,
    SameFailureRule,
    failure_cause,
    first_untried,
    grasp_dict,
    position_approach,
)
from graspd.clutter.records import (
    Manifest,
    check_model,
    check_resumable,
    check_services,
    config_record,
    read_results,
)
from graspd.clutter.summary import summarize
from graspd.schema import wire
from graspd.schema.files import write_atomic
from graspd.v1 import detection_pb2, planning_pb2, robot_pb2

if TYPE_CHECKING:
    from graspd.viewer.scene import Scene

log = logging.getLogger("graspd.clutter")

RETRYABLE = ("UNAVAILABLE",)


def prune_reason_counts(reasons) -> dict[str, int]:
    """How many grasps the planner pruned for each of its finer reasons (PruneReason's names,
    lower case, without the prefix), those it planned left out."""
    counts: dict[str, int] = {}
    for r in reasons:
        if r:
            name = wire.prune_reason_name(r)
            counts[name] = counts.get(name, 0) + 1
    return dict(sorted(counts.items()))


class RoundInterrupted(Exception):
    """The robot lost its scene (it restarted): the round is redone from its start."""


class ClutterRunner:
    def __init__(
        self,
        config: ClutterConfig,
        report: Callable[[str], None] | None = None,
        on_round: Callable[[dict], None] | None = None,
        on_scene: Callable[[str, Scene], None] | None = None,
    ) -> None:
        """``report`` receives one line per attempt, retry and redone round (default: the
        log), ``on_round`` each finished round's line; the CLI shows them on standard error.
        ``on_scene`` receives each attempt's scene (graspd.viewer.scene.Scene) with its label,
        as ``--record-scenes`` keeps it (``graspd bench clutter --view`` shows them live); no
        scene is built unless one of them asks for it."""
        self.config = config
        self.report = report or log.info
        self.on_round = on_round
        self.on_scene = on_scene
        self.out = Path(config.out)
        self.results_path = self.out / "results.jsonl"
        c = config
        self.detection = DetectionClient(c.detection, timeout_s=c.timeout_s)
        self.planner = PlannerClient(c.planner, timeout_s=c.timeout_s)
        self.robot = RobotClient(c.robot, timeout_s=c.timeout_s, token=c.robot_token)
        self.first_capture: robot_pb2.CaptureResponse | None = None
        self._robot_interrupted = False
        self.manifest: Manifest | None = None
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
                self.report(f"{service} service {what}; retrying in {delay:.1f} s")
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

    def server_infos(self) -> dict[str, dict]:
        """Each service's GetServerInfo, as JSON (waiting for one that is starting)."""
        from google.protobuf import json_format

        out = {}
        for name, client in (
            ("detection", self.detection),
            ("planner", self.planner),
            ("robot", self.robot),
        ):
            info = self._retry(name, client.server_info)
            out[name] = json_format.MessageToDict(info, preserving_proto_field_name=True)
        return out

    def run(self) -> dict:
        """Run the rounds not finished yet; return the summary of everything recorded."""
        record = config_record(self.config)
        check_resumable(self.out, record)
        services = self.server_infos()
        check_services(self.out, services)
        self.out.mkdir(parents=True, exist_ok=True)
        self.manifest = Manifest(self.out, record)
        self.manifest.set_services(services)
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
                    self.report(f"round {index} interrupted ({exc}); redoing it")
            else:
                raise RuntimeError(
                    f"round {index} interrupted {self.config.round_retries + 1} times"
                )
            existing = self.results_path.read_text() if self.results_path.is_file() else ""
            write_atomic(self.results_path, existing + "".join(json.dumps(x) + "\n" for x in lines))
            if self.on_round is not None:
                self.on_round(lines[-1])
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
        if c.record_scenes:
            # A redone round (or one a killed runner left) starts its scenes afresh: none of
            # its earlier attempts' may outlast it.
            from graspd.viewer.scene import scene_path

            for old in scene_path(self.out, index, 0).parent.glob(f"round{index:03d}_*.npz"):
                old.unlink(missing_ok=True)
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
            self.report(
                f"{c.scenario} round {index} attempt {attempt}: {rec['outcome']}"
                + (f" ({rec['failure_cause']})" if rec["failure_cause"] else "")
                + (f" {rec['object_name']}" if rec.get("object_name") else "")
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
                failed.append(position_approach(rec["grasp"]))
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
        if self.manifest is not None and not self.manifest.model_known():
            check_model(self.out, det.stats.model)
            self.manifest.set_model(det.stats.model)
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
            "prune_reasons": prune_reason_counts(plans.reasons),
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
            self._scene(rec, cap, req, det, plans, -1)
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
                **grasp_dict(g),
                "width_m": g.width_m,
                "score": g.score,
            },
            utility=best.utility,
            simulated_seconds=out.simulated_seconds,
            _removed=list(out.removed_object_ids),
        )
        self._scene(rec, cap, req, det, plans, best.grasp_index)
        # The object a failure happened on: the one held or touched, else the one hit.
        hit = out.collided_with if out.collided_with.startswith("object ") else None
        return rec, (out.object_name or hit, cause)

    def _scene(self, rec: dict, cap, req, det, plans, chosen: int) -> None:
        """The attempt's scene, kept (--record-scenes) and handed to ``on_scene``; nothing is
        built when neither asks for it."""
        if not (self.config.record_scenes or self.on_scene is not None):
            return
        from graspd.grasps import GraspSet
        from graspd.viewer.runs import attempt_label, attempt_title
        from graspd.viewer.scene import Scene, scene_path

        cloud = cap.cloud.cloud
        info = json.loads(json.dumps({k: v for k, v in rec.items() if not k.startswith("_")}))
        scene = Scene(
            points=wire.decode_point_cloud(cloud, field="capture.cloud")["points"],
            grasps=GraspSet.from_proto(det.grasps, cloud.frame_id),
            viewpoints=wire.vectors_from(v.position for v in cap.cloud.viewpoints),
            title=attempt_title(info),
            info=info,
        )
        scene.with_hand(req.hand).with_plans(plans, chosen=chosen)
        if self.config.record_scenes:
            scene.save(scene_path(self.out, rec["round"], rec["attempt"]))
        if self.on_scene is not None:
            self.on_scene(attempt_label(info), scene)
