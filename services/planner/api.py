"""The planner service's transports: graspd.v1.PlannerService over gRPC and HTTP.

The planner core (planning.py) is CPU-bound numpy; calls run one at a time under a lock (a
plan takes a fraction of a second and already uses the cores numpy gives it).
"""

from __future__ import annotations

import threading
import time
from dataclasses import replace
from pathlib import Path

import numpy as np
from pydantic_settings import SettingsConfigDict

from graspd.schema import wire
from graspd.schema.errors import DeadlineExceededError, InvalidArgumentError
from graspd.schema.transforms import quaternions_from_rotations
from graspd.v1 import grasp_pb2, joints_pb2, planning_pb2
from services.common.deadline import Deadline
from services.common.server import Method, ServerSettings, ServiceDef, ServiceServer
from services.planner.inputs import GraspBatch
from services.planner.params import PlannerParams, UtilityWeights
from services.planner.planning import Planner, PlanResult
from services.planner.robot_model import joint_names

FULL_NAME = planning_pb2.DESCRIPTOR.services_by_name["PlannerService"].full_name
DEFAULT_MAX_PLANS = 10


class PlannerSettings(ServerSettings):
    model_config = SettingsConfigDict(env_prefix="GRASPD_PLANNER_", extra="ignore")

    grpc_port: int = 50052
    http_port: int = 8052
    grpc_workers: int = 4
    max_grasps: int = 20_000
    max_points: int = 2_000_000
    # Arms of one's own beside the presets (baxter, panda, ur5): description files
    # (services/arms/description.py), comma-separated; a request names one by its "name".
    robot_descriptions: str = ""


def _params(msg: planning_pb2.PlannerParams) -> tuple[PlannerParams, int]:
    simple = {
        "joint_limit_margin_rad": "joint_limit_margin",
        "min_width_m": "min_width",
        "max_width_m": "max_width",
        "pre_grasp_distance_m": "pregrasp_distance",
        "lift_height_m": "lift_distance",
        "averaging_distance_m": "average_distance",
        "averaging_angle_rad": "average_angle",
    }
    weights = {
        "weight_height": "height",
        "weight_width": "width",
        "weight_verticality": "approach",
        "weight_cspace_distance": "cspace",
        "weight_score": "score",
        "weight_lever_arm": "lever_arm",
    }
    # Bounds a real set-up never needs to exceed; beyond them the geometry degenerates.
    limits = {
        "joint_limit_margin_rad": 0.5,
        "min_width_m": 0.2,
        "max_width_m": 0.2,
        "pre_grasp_distance_m": 0.5,
        "lift_height_m": 0.5,
        "averaging_distance_m": 0.2,
        "averaging_angle_rad": float(np.pi),
        **{w: 1e6 for w in weights},
    }
    for name, limit in limits.items():
        if msg.HasField(name) and not 0.0 <= getattr(msg, name) <= limit:
            raise InvalidArgumentError(
                f"params.{name}", f"must lie in [0, {limit:g}], got {getattr(msg, name)!r}"
            )
    kwargs = {core: getattr(msg, f) for f, core in simple.items() if msg.HasField(f)}
    wkw = {core: getattr(msg, f) for f, core in weights.items() if msg.HasField(f)}
    try:
        params = PlannerParams(**kwargs)
        if wkw:
            params = replace(params, utility=UtilityWeights(**wkw))
    except InvalidArgumentError as exc:
        back = {
            **{c: f for f, c in simple.items()},
            **{f"utility.{c}": f for f, c in weights.items()},
        }
        raise InvalidArgumentError(f"params.{back.get(exc.field, exc.field)}", exc.problem) from exc
    max_plans = msg.max_plans if msg.HasField("max_plans") and msg.max_plans else DEFAULT_MAX_PLANS
    return params, max_plans


def _rename(field: str) -> str:
    """Core field names -> request paths (grasps[i].orientation -> grasps[i].pose.orientation)."""
    for core, proto in ((".orientation", ".pose.orientation"), (".position", ".pose.position")):
        if field.startswith("grasps") and field.endswith(core):
            return field[: -len(core)] + proto
    return {"joint_state": "joint_state.positions_rad", "cloud_points": "cloud.data"}.get(
        field, field
    )


# Peak working memory of one plan above the idle service, fitted to measured peaks (tray
# scenes, 1,000-20,000 grasps, 30,000-2,000,000 points: about 140 KB a grasp and 60 B a point
# in-process, 180 KB a grasp as a service, whose request decoding adds its own copies), with
# room: the budget refuses a request up front rather than exceed it.
BYTES_PER_GRASP = 200_000
BYTES_PER_POINT = 200


class PlannerCore:
    def __init__(
        self,
        max_grasps: int,
        max_points: int,
        max_request_memory_mb: float | None = None,
        robot_descriptions: str = "",
    ) -> None:
        self.planner: Planner | None = None
        # arms of one's own: name -> description file. Their planners are made at start-up (a
        # bad file fails there), the presets' on their first request: fitting an arm's
        # collision spheres takes a few seconds.
        self.robot_files = _robot_files(robot_descriptions)
        self.arm_planners: dict = {}
        self.names = joint_names()
        self.max_grasps = max_grasps
        self.max_points = max_points
        self.budget_bytes = None if max_request_memory_mb is None else max_request_memory_mb * 2**20
        self.lock = threading.Lock()

    def load(self) -> None:
        self.planner = Planner()
        for name in self.robot_files:  # fail at start-up, not on the first request
            self._arm(name)

    def _arm(self, name: str):
        """The planner for an arm other than Baxter (InvalidArgumentError naming "robot")."""
        from services.arms.description import PRESETS, load_description, preset
        from services.arms.planning import ArmPlanner

        if name not in self.arm_planners:
            if name in self.robot_files:
                d = load_description(self.robot_files[name])
            elif name in PRESETS:
                d = preset(name)
            else:
                known = sorted({*PRESETS, *self.robot_files})
                raise InvalidArgumentError("robot", f"unknown robot {name!r}: one of {known}")
            self.arm_planners[name] = ArmPlanner(d)
        return self.arm_planners[name]

    def _arm_joints(self, js: joints_pb2.JointState, names: list[str]) -> np.ndarray:
        q = np.asarray(js.positions_rad, dtype=np.float64)
        if js.names:
            given = list(js.names)
            if sorted(given) != sorted(names) or len(given) != len(q):
                raise InvalidArgumentError(
                    "joint_state.names", f"must name {names} once each, got {given}"
                )
            q = q[[given.index(n) for n in names]]
        if q.shape != (len(names),) or not np.isfinite(q).all():
            raise InvalidArgumentError(
                "joint_state.positions_rad",
                f"must hold {len(names)} finite joint positions ({names}), got {len(q)}",
            )
        return q

    def _joints(self, js: joints_pb2.JointState) -> np.ndarray:
        q = np.asarray(js.positions_rad, dtype=np.float64)
        if js.names:
            names = list(js.names)
            if sorted(names) != sorted(self.names) or len(names) != len(q):
                raise InvalidArgumentError(
                    "joint_state.names", f"must name {list(self.names)} once each, got {names}"
                )
            q = q[[names.index(n) for n in self.names]]
        return q

    def plan(self, msg: planning_pb2.PlanGraspsRequest, deadline: Deadline):
        from graspd.schema.errors import ResourceExhaustedError

        if len(msg.grasps) > self.max_grasps:
            raise ResourceExhaustedError(
                "grasps",
                f"{len(msg.grasps)} grasps exceed this server's limit of {self.max_grasps}",
            )
        n_points = msg.cloud.point_count if msg.HasField("cloud") else 0
        need = len(msg.grasps) * BYTES_PER_GRASP + n_points * BYTES_PER_POINT
        if self.budget_bytes is not None and need > self.budget_bytes:
            largest = max(
                0, int((self.budget_bytes - n_points * BYTES_PER_POINT) // BYTES_PER_GRASP)
            )
            raise ResourceExhaustedError(
                "grasps",
                f"{len(msg.grasps)} grasps on {n_points} points need about {need / 2**20:.0f} MiB, "
                f"more than this service's {self.budget_bytes / 2**20:.0f} MiB per request "
                f"(--max-request-memory-mb): send at most {largest} grasps per call",
            )
        params, max_plans = _params(msg.params)
        robot = msg.robot or "baxter"
        arm = None if robot == "baxter" else self._arm(robot)
        gs = list(msg.grasps)
        if msg.HasField("cloud") and msg.cloud.data:
            cloud = wire.decode_point_cloud(msg.cloud, "cloud", self.max_points)["points"]
        else:
            cloud = np.zeros((0, 3))
        if arm is None:
            q = self._joints(msg.joint_state)
        else:
            q = self._arm_joints(msg.joint_state, arm.chain.names)
        try:
            batch = GraspBatch.from_quaternions(
                wire.vectors_from(g.pose.position for g in gs),
                np.array([wire.quaternion_from(g.pose.orientation) for g in gs]).reshape(-1, 4),
                np.array([g.width_m for g in gs], dtype=np.float64),
                np.array([g.score for g in gs], dtype=np.float64),
            )
            left = deadline.remaining()
            if not self.lock.acquire(timeout=-1 if left is None else max(0.0, left)):
                raise DeadlineExceededError("deadline exceeded waiting for the planner")
            try:
                t0 = time.perf_counter()
                if arm is None:
                    result = self.planner.plan(batch, cloud, q, params, deadline)
                else:  # the request's width range where it gives one, else the gripper's
                    p = msg.params
                    result = arm.plan(
                        batch,
                        cloud,
                        q,
                        params,
                        p.min_width_m if p.HasField("min_width_m") else None,
                        p.max_width_m if p.HasField("max_width_m") else None,
                    )
                seconds = time.perf_counter() - t0
            finally:
                self.lock.release()
        except InvalidArgumentError as exc:
            raise type(exc)(_rename(exc.field), exc.problem) from exc
        deadline.check("planning")
        names = list(self.names) if arm is None else arm.chain.names
        return self._encode(result, max_plans, seconds, names, robot)

    def _encode(
        self, result: PlanResult, max_plans: int, seconds: float, names: list[str], robot: str
    ):
        def js(v: np.ndarray) -> joints_pb2.JointState:
            return joints_pb2.JointState(names=names, positions_rad=v.tolist())

        plans = result.plans[:max_plans]
        quats = quaternions_from_rotations(np.array([p.rotation for p in plans]).reshape(-1, 3, 3))
        tool_q = quaternions_from_rotations(
            np.array([p.tool_rotation for p in plans]).reshape(-1, 3, 3)
        )
        return planning_pb2.PlanGraspsResponse(
            plans=[
                planning_pb2.GraspPlan(
                    grasp_index=p.grasp_index,
                    grasp=grasp_pb2.Grasp(
                        pose=wire.pose(p.position, quats[i]),
                        width_m=p.width,
                        score=0.0 if np.isnan(p.score) else p.score,
                    ),
                    pre_grasp=js(p.pregrasp),
                    grasp_joints=js(p.grasp),
                    lift=js(p.lift),
                    utility=p.utility,
                    terms=planning_pb2.UtilityTerms(
                        height_m=p.terms["height"],
                        width_m=p.terms["width"],
                        approach_angle_rad=p.terms["approach_angle"],
                        cspace_distance_rad=p.terms["cspace_distance"],
                        score=p.terms["score"],
                        lever_arm_m=p.terms["lever_arm"],
                    ),
                    gripper_pose=wire.pose(p.tool_position, tool_q[i]),
                    pad_depth_m=p.pad_depth,
                )
                for i, p in enumerate(plans)
            ],
            pruned=planning_pb2.PruneCounts(**{k: int(v) for k, v in result.pruned.items()}),
            reasons=result.reasons.astype(int).tolist(),
            seconds=seconds,
            robot=robot,
        )


def planner_service(core: PlannerCore) -> ServiceDef:
    return ServiceDef(
        full_name=FULL_NAME,
        short_name="planner",
        description="Grasp planning for Baxter (the default), Panda, UR5 or a described arm: "
        "IK, collision pruning, filters, averaging, utility.",
        startup=core.load,
        methods=[
            Method(
                "PlanGrasps",
                planning_pb2.PlanGraspsRequest,
                planning_pb2.PlanGraspsResponse,
                core.plan,
                "/v1/plans:compute",
                summary="Ranked, collision-free joint-space plans for detected grasps",
            )
        ],
    )


def _robot_files(value: str) -> dict[str, str]:
    """--robot-descriptions: each file's description "name" -> the file."""
    import json

    out = {}
    for path in filter(None, (v.strip() for v in value.split(","))):
        try:
            name = json.loads(Path(path).read_text()).get("name")
        except (OSError, ValueError, AttributeError) as exc:
            raise InvalidArgumentError("robot_descriptions", f"{path}: {exc}") from None
        if not name:
            raise InvalidArgumentError("robot_descriptions", f'{path} gives no "name"')
        out[str(name)] = path
    return out


def build_server(settings: PlannerSettings) -> ServiceServer:
    core = PlannerCore(
        settings.max_grasps,
        settings.max_points,
        settings.max_request_memory_mb,
        settings.robot_descriptions,
    )
    return ServiceServer(planner_service(core), settings)
