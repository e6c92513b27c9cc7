"""The robot service's transports: graspd.v1.RobotService over gRPC and HTTP, around RobotSim.

One driver at a time: ResetScene opens a session (or continues the caller's), and Capture,
ExecutePlan and a later ResetScene must name it; another caller gets FAILED_PRECONDITION until
the session has been idle for ``lease_s`` or its driver ends it (EndSession, which the SDK's
RobotClient calls when it closes). RobotSim is not thread safe, so every call runs
under one lock. A state-changing call that finds another one running is refused
(FAILED_PRECONDITION) rather than queued behind a motion it did not ask for; GetState and
Render are short, so every call waits for those (up to its deadline). Refusing while a reader
held the lock let a stream of GetState calls starve the driver (found by benchmarks.soak).
"""

from __future__ import annotations

import secrets
import threading
import time
from collections.abc import Iterator
from contextlib import contextmanager
from dataclasses import dataclass

import numpy as np
from pydantic import Field
from pydantic_settings import SettingsConfigDict

from graspd.schema import wire
from graspd.schema.errors import (
    DeadlineExceededError,
    FailedPreconditionError,
    InvalidArgumentError,
)
from graspd.schema.transforms import quaternions_from_rotations
from graspd.v1 import joints_pb2, point_cloud_pb2, robot_pb2
from services.common.deadline import Deadline
from services.common.objects import TEST_OBJECTS
from services.common.server import (
    MAX_REQUEST_MEMORY_MB,
    Method,
    ServerSettings,
    ServiceDef,
    ServiceServer,
)
from services.robot.settings import PhysicsSettings, SensorSettings, SensorSurface, SimSettings
from services.robot.sim import GraspPlan, RobotSim, SimState

FULL_NAME = robot_pb2.DESCRIPTOR.services_by_name["RobotService"].full_name
CAUSES = {
    "none": robot_pb2.FAILURE_CAUSE_UNSPECIFIED,
    "no_contact": robot_pb2.FAILURE_CAUSE_NO_CONTACT,
    "slipped_or_dropped": robot_pb2.FAILURE_CAUSE_SLIPPED_OR_DROPPED,
    "collision_before_closing": robot_pb2.FAILURE_CAUSE_COLLISION_BEFORE_CLOSING,
    "object_knocked_out": robot_pb2.FAILURE_CAUSE_OBJECT_KNOCKED_OUT,
}
MODES = {
    robot_pb2.CAPTURE_MODE_UNSPECIFIED: "passive",
    robot_pb2.CAPTURE_MODE_PASSIVE: "passive",
    robot_pb2.CAPTURE_MODE_ACTIVE: "active",
}


# The robot's heaviest legal calls (ResetScene with MAX_SCENE_OBJECTS objects, an active
# capture, a 1920 x 1080 render) peak about 360 MiB above the loaded service (measured; tests/
# test_budget_service.py checks it as a process). Every call is bounded by the request limits
# themselves, so the budget cannot be cut into chunks: one below this is refused at start-up.
HEAVIEST_CALL_MB = 512
LEASE_S = 60.0  # a session idle this long may be taken over


class RobotSettings(ServerSettings):
    model_config = SettingsConfigDict(env_prefix="GRASPD_ROBOT_", extra="ignore")

    grpc_port: int = 50053
    http_port: int = 8053
    lease_s: float = LEASE_S
    grpc_workers: int = 4
    # What the depth sensors see of an object (settings.SensorSettings.surface): the visual
    # mesh, or the collision parts that the fingers meet.
    sensor_surface: SensorSurface = "visual"
    # The finger pads' lateral friction (settings.PhysicsSettings.finger_lateral_friction;
    # Bullet multiplies it by the object's at every contact).
    pad_friction: float = Field(default=PhysicsSettings.finger_lateral_friction, gt=0.0, le=10.0)
    # See HEAVIEST_CALL_MB: a smaller budget could not hold a legal call, so it is refused.
    max_request_memory_mb: float = Field(default=MAX_REQUEST_MEMORY_MB, ge=HEAVIEST_CALL_MB)


@dataclass
class _Session:
    session_id: str = ""
    last_used: float = 0.0


class RobotCore:
    def __init__(self, lease_s: float = LEASE_S, sim_settings: SimSettings | None = None) -> None:
        self.sim: RobotSim | None = None
        self.sim_settings = sim_settings
        self.lease_s = lease_s
        self.lock = threading.Lock()  # held by every call that touches the simulation
        self.changing = threading.Lock()  # held by the state-changing call in progress
        self.session = _Session()
        self.seed: int | None = None

    def load(self) -> None:
        self.sim = RobotSim(self.sim_settings)

    def close(self) -> None:
        if self.sim is not None:
            self.sim.close()

    # -- the one-driver rule -----------------------------------------------------------------

    def _claim(self, session_id: str, opening: bool) -> str:
        now = time.monotonic()
        s = self.session
        active = s.session_id and now - s.last_used < self.lease_s
        if session_id and session_id == s.session_id:
            s.last_used = now
            return session_id
        if active:
            raise FailedPreconditionError(
                f"the robot is driven by another session (idle {now - s.last_used:.0f} s; it can "
                f"be taken over after {self.lease_s:.0f} s idle)"
            )
        if not opening:
            raise FailedPreconditionError(
                "no session: call ResetScene first and pass its session_id"
                if not session_id
                else f"session {session_id!r} is not the robot's session; call ResetScene"
            )
        self.session = _Session(secrets.token_hex(8), now)
        return self.session.session_id

    @contextmanager
    def _exclusive(self, deadline: Deadline) -> Iterator[None]:
        if not self.changing.acquire(blocking=False):
            raise FailedPreconditionError("the robot is busy with another call")
        try:
            with self._shared(deadline):
                yield
        finally:
            self.changing.release()

    @contextmanager
    def _shared(self, deadline: Deadline) -> Iterator[None]:
        left = deadline.remaining()
        if not self.lock.acquire(timeout=-1 if left is None else max(0.0, left)):
            raise DeadlineExceededError("deadline exceeded waiting for the robot")
        try:
            yield
        finally:
            self.lock.release()

    # -- handlers ------------------------------------------------------------------------------

    def reset(self, msg: robot_pb2.ResetSceneRequest, deadline: Deadline):
        names = list(msg.object_names) or None
        with self._exclusive(deadline):
            before = _Session(self.session.session_id, self.session.last_used)
            session = self._claim(msg.session_id, opening=True)
            t0 = time.perf_counter()
            try:
                # keep_poured_poses opts out; otherwise the sim's own setting decides.
                state = self.sim.reset_scene(
                    int(msg.seed), names, right=False if msg.keep_poured_poses else None
                )
            except InvalidArgumentError:
                self.session = before  # a refused request opens no session
                raise
            self.seed = int(msg.seed)
            self.session.last_used = time.monotonic()  # idle from the end of the pour
            return robot_pb2.ResetSceneResponse(
                session_id=session,
                objects=self._objects(state),
                seconds=time.perf_counter() - t0,
                righted_object_ids=self.sim.righted,
            )

    def end_session(self, msg: robot_pb2.EndSessionRequest, deadline: Deadline):
        """Free the robot at once. Only the session's own id ends it; ending one that already
        ended (or was taken over) changes nothing and answers ended=False. It waits for a call
        in progress, so a motion is never cut short."""
        if not msg.session_id:
            raise InvalidArgumentError("session_id", "is required (the id ResetScene returned)")
        with self._shared(deadline):
            s = self.session
            ended = bool(s.session_id) and msg.session_id == s.session_id
            if ended:
                self.session = _Session()
        return robot_pb2.EndSessionResponse(ended=ended)

    def capture(self, msg: robot_pb2.CaptureRequest, deadline: Deadline):
        if msg.mode not in MODES:
            raise InvalidArgumentError("mode", f"unknown capture mode {msg.mode}")
        with self._exclusive(deadline):
            self._claim(msg.session_id, opening=False)
            cap = self.sim.capture(MODES[msg.mode], noise=not msg.noise_free)
            self.session.last_used = time.monotonic()
        quats = quaternions_from_rotations(cap.camera_poses[:, :3, :3])
        return robot_pb2.CaptureResponse(
            cloud=point_cloud_pb2.SensedCloud(
                cloud=wire.encode_point_cloud(
                    cap.points, camera_index=cap.camera_index, frame_id="base"
                ),
                viewpoints=[
                    point_cloud_pb2.Viewpoint(position=wire.vector3(v), pose=wire.pose(p[:3, 3], q))
                    for v, p, q in zip(cap.viewpoints, cap.camera_poses, quats, strict=True)
                ],
            ),
            seconds=cap.wall_seconds,
        )

    def execute(self, msg: robot_pb2.ExecutePlanRequest, deadline: Deadline):
        if not msg.HasField("plan"):
            raise InvalidArgumentError("plan", "is required")
        p = msg.plan
        plan = GraspPlan(
            pre_grasp_joints=self._joints(p.pre_grasp, "plan.pre_grasp"),
            grasp_joints=self._joints(p.grasp_joints, "plan.grasp_joints"),
            lift_joints=self._joints(p.lift, "plan.lift"),
        )
        with self._exclusive(deadline):
            self._claim(msg.session_id, opening=False)
            out = self.sim.execute_plan(plan)
            self.session.last_used = time.monotonic()
        removed = list(out.knocked_out_object_ids)
        if out.success and out.grasped_object_id is not None:
            removed.append(out.grasped_object_id)
        return robot_pb2.ExecutePlanResponse(
            success=out.success,
            failure_cause=CAUSES.get(out.cause, robot_pb2.FAILURE_CAUSE_UNSPECIFIED),
            object_id=out.grasped_object_id or 0,
            object_name=out.grasped_object_name or "",
            removed_object_ids=removed,
            seconds=out.wall_seconds,
            simulated_seconds=float(out.sim_seconds.get("total", 0.0)),
            collided_with=out.collision_with or "",
            collision_detail=out.collision_detail or "",
        )

    def get_state(self, msg: robot_pb2.GetStateRequest, deadline: Deadline):
        with self._shared(deadline):
            state = self.sim.state()
        s = self.session
        active = s.session_id and time.monotonic() - s.last_used < self.lease_s
        return robot_pb2.GetStateResponse(
            objects=self._objects(state),
            joint_state=joints_pb2.JointState(
                names=list(state.joint_names),
                positions_rad=[float(q) for q in state.joint_positions],
            ),
            seed=self.seed or 0,
            session_id=s.session_id if active else "",
        )

    def render(self, msg: robot_pb2.RenderRequest, deadline: Deadline):
        w = msg.width_px or 640
        h = msg.height_px or 480
        if not (16 <= w <= 1920 and 16 <= h <= 1080):
            raise InvalidArgumentError("width_px", f"image must be 16-1920 x 16-1080, got {w}x{h}")
        kwargs: dict = {"width": w, "height": h}
        if msg.HasField("eye"):
            kwargs["eye"] = wire.from_vector3(msg.eye)
            kwargs["target"] = (
                wire.from_vector3(msg.target) if msg.HasField("target") else self.sim.tray_target
            )
        with self._shared(deadline):
            png = self.sim.render(**kwargs)
        return robot_pb2.RenderResponse(png=png)

    # -- conversions ---------------------------------------------------------------------------

    def _joints(self, js: joints_pb2.JointState, field: str) -> np.ndarray:
        order = list(self.sim.joint_names)
        q = np.asarray(js.positions_rad, dtype=np.float64)
        if len(q) != len(order):
            raise InvalidArgumentError(
                f"{field}.positions_rad", f"must hold {len(order)} joints, got {len(q)}"
            )
        if js.names:
            names = list(js.names)
            if sorted(names) != sorted(order):
                raise InvalidArgumentError(f"{field}.names", f"must be {order}, got {names}")
            q = q[[names.index(n) for n in order]]
        bad = ~np.isfinite(q)
        if bad.any():
            i = int(np.argmax(bad))
            raise InvalidArgumentError(f"{field}.positions_rad[{i}]", "is not finite")
        lim = self.sim.joint_limits
        out = (q < lim.lower) | (q > lim.upper)
        if out.any():
            i = int(np.argmax(out))
            raise InvalidArgumentError(
                f"{field}.positions_rad[{i}]",
                f"{order[i]} = {q[i]:.4f} rad is outside [{lim.lower[i]:.4f}, {lim.upper[i]:.4f}]",
            )
        return q

    @staticmethod
    def _objects(state: SimState) -> list[robot_pb2.SceneObject]:
        return [
            robot_pb2.SceneObject(
                id=o.object_id,
                name=o.name,
                category=TEST_OBJECTS[o.name].category if o.name in TEST_OBJECTS else "",
                pose=wire.pose(o.position, o.quaternion),
                in_tray=o.in_tray,
            )
            for o in state.objects_in_tray
        ]


def robot_service(core: RobotCore) -> ServiceDef:
    def m(name, req, resp, fn, path, summary):
        return Method(name, req, resp, fn, path, summary=summary)

    return ServiceDef(
        full_name=FULL_NAME,
        short_name="robot",
        description="A simulated Baxter (pybullet) clearing a tray of poured objects.",
        token_required_beyond_loopback=True,
        startup=core.load,
        methods=[
            m(
                "ResetScene",
                robot_pb2.ResetSceneRequest,
                robot_pb2.ResetSceneResponse,
                core.reset,
                "/v1/scene:reset",
                "Pour a new scene (opens a session)",
            ),
            m(
                "EndSession",
                robot_pb2.EndSessionRequest,
                robot_pb2.EndSessionResponse,
                core.end_session,
                "/v1/session:end",
                "End the caller's session (frees the robot for another driver)",
            ),
            m(
                "Capture",
                robot_pb2.CaptureRequest,
                robot_pb2.CaptureResponse,
                core.capture,
                "/v1/scene:capture",
                "Capture a cloud (passive or active)",
            ),
            m(
                "ExecutePlan",
                robot_pb2.ExecutePlanRequest,
                robot_pb2.ExecutePlanResponse,
                core.execute,
                "/v1/plans:execute",
                "Execute a grasp plan, judged by physics",
            ),
            m(
                "GetState",
                robot_pb2.GetStateRequest,
                robot_pb2.GetStateResponse,
                core.get_state,
                "/v1/state:get",
                "Objects in the tray and joint state",
            ),
            m(
                "Render",
                robot_pb2.RenderRequest,
                robot_pb2.RenderResponse,
                core.render,
                "/v1/scene:render",
                "A PNG of the scene",
            ),
        ],
    )


def sim_settings_for(settings: RobotSettings) -> SimSettings:
    """The simulation the service's flags ask for; every other number as settings.py has it."""
    return SimSettings(
        physics=PhysicsSettings(finger_lateral_friction=settings.pad_friction),
        sensors=SensorSettings(surface=settings.sensor_surface),
    )


def build_server(settings: RobotSettings) -> ServiceServer:
    core = RobotCore(settings.lease_s, sim_settings_for(settings))
    server = ServiceServer(robot_service(core), settings)
    server.on_stop = core.close
    return server
