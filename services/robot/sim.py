"""``RobotSim``: the simulated Baxter, its tray of poured clutter, its sensors and its hand.

The one public class of the robot core. Frames: Baxter's ``base`` frame (x forward, y left,
z up), SI units, quaternions (x, y, z, w). Arm joints are always in ``ARM_JOINTS`` order
(right_s0, right_s1, right_e0, right_e1, right_w0, right_w1, right_w2).

Not thread safe: one RobotSim is one pybullet world driven by one caller at a time (the
transport adapter holds a lock and admits a single driver). Several RobotSims may live in one
process; each has its own pybullet clients.

    sim = RobotSim()
    sim.reset_scene(seed=3)                      # ten objects poured into the tray
    cloud = sim.capture("passive", noise=True)   # points, camera index, viewpoints
    outcome = sim.execute_plan(GraspPlan(pre, grasp, lift))
    png = sim.render("overview")
"""

from __future__ import annotations

import math
import time
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
import pybullet as pb

from graspd.schema.errors import InvalidArgumentError
from services.common.depth_noise import NoiseModel
from services.common.objects import TEST_OBJECTS
from services.robot import baxter
from services.robot.baxter import (
    ARM_JOINTS,
    GRIPPER_LINK,
    PAD_GAP_CLOSED,
    PAD_GAP_OPEN,
    WRIST_CAMERA_LINK,
    JointLimits,
    Kinematics,
    look_at_rotation,
    opening_for_width,
)
from services.robot.controller import ArmController, ExecutionOutcome, execute
from services.robot.object_models import ObjectLibrary
from services.robot.righting import right_objects
from services.robot.scene import SceneObject, body_pose, in_tray, pour
from services.robot.sensors import (
    Camera,
    RayCaster,
    crop_box,
    depth_to_points,
    make_camera,
    pose_from,
    sense_depth,
)
from services.robot.settings import SimSettings
from services.robot.tsdf import TsdfFusion, nearest_seeing_frame
from services.robot.world import box_mesh_arrays, build_world, static_boxes

CAPTURE_MODES = ("passive", "active")
MAX_SCENE_OBJECTS = 20
RENDER_REACH_M = 10.0  # how far from the base a custom render camera may be
# The arm's home, where it waits during pouring and capture and where it releases objects:
# the gripper pointing down 12 cm above the bin's rim.
HOME_HEIGHT_ABOVE_BIN = 0.12
_TOP_DOWN = np.array([[-1.0, 0.0, 0.0], [0.0, 1.0, 0.0], [0.0, 0.0, -1.0]])
_IK_SEED = np.array([0.0, -0.55, 0.0, 0.75, 0.0, 1.26, 0.0])


@dataclass(frozen=True)
class GraspPlan:
    """Joint waypoints (rad, ARM_JOINTS order): pre-grasp, grasp, lift; optional opening."""

    pre_grasp_joints: np.ndarray
    grasp_joints: np.ndarray
    lift_joints: np.ndarray
    gripper_width_m: float | None = None  # pad gap before closing; None = fully open


@dataclass
class CloudCapture:
    """A captured cloud in the base frame.

    ``camera_index[i]`` indexes ``viewpoints`` / ``camera_poses`` (T_base_camera, optical
    frame +x right, +y down, +z forward). Passive: the two static sensors. Active: the wrist
    sensor's frames along its trajectory; a point's index is the nearest frame that saw it.
    """

    mode: str
    points: np.ndarray  # (N, 3) float64
    camera_index: np.ndarray  # (N,) int32
    viewpoints: np.ndarray  # (K, 3)
    camera_poses: np.ndarray  # (K, 4, 4)
    noise: bool
    wall_seconds: float


@dataclass(frozen=True)
class ObjectState:
    object_id: int
    name: str
    position: np.ndarray  # (3,) base frame, the mesh's hull centroid
    quaternion: np.ndarray  # (4,) x, y, z, w
    in_tray: bool


@dataclass(frozen=True)
class SimState:
    seed: int | None
    objects_in_tray: list[ObjectState]
    objects_out_of_tray: list[ObjectState]  # knocked out or fallen off, still in the world
    removed_object_ids: list[int]  # grasped and dropped into the bin
    joint_names: tuple[str, ...]
    joint_positions: np.ndarray  # (7,) rad
    gripper_width_m: float  # current gap between the finger pads
    sim_time_s: float


class RobotSim:
    """A pybullet Baxter world (DIRECT). See the module doc; not thread safe."""

    def __init__(self, settings: SimSettings | None = None) -> None:
        self.settings = settings or SimSettings()
        s = self.settings
        self.client = pb.connect(pb.DIRECT)
        self.kinematics = Kinematics(s.cache_dir)
        self.library = ObjectLibrary(s.cache_dir)
        self.noise_model = NoiseModel()
        self._boxes = static_boxes(s.layout)
        self._render_world = None
        self._generation = 0
        self._seed: int | None = None
        self._sim_time = 0.0
        self.objects: list[SceneObject] = []
        self.home = self._solve_home()
        self.active_joints = self._solve_active_trajectory()
        cam = s.sensors.camera
        target = self.tray_target
        self.static_cameras = [
            make_camera(
                f"static_{i}",
                pose_from(np.array(p), look_at_rotation(np.array(p), target)),
                cam,
            )
            for i, p in enumerate(s.sensors.static_positions)
        ]
        self._capture_rng = np.random.default_rng(0)
        self._build(())

    # --- properties ----------------------------------------------------------------------
    @property
    def joint_names(self) -> tuple[str, ...]:
        return ARM_JOINTS

    @property
    def joint_limits(self) -> JointLimits:
        """Right-arm limits (rad, rad/s, N m) in ARM_JOINTS order, from the URDF."""
        return self.world.robot.limits

    @property
    def tray_target(self) -> np.ndarray:
        """The point every sensor aims at: the tray's centre, a little above its floor."""
        lay = self.settings.layout
        return np.array(
            [*lay.tray_center_xy, lay.tray_floor_top_z + self.settings.sensors.look_at_height]
        )

    def close(self) -> None:
        """Disconnect every pybullet client this object opened."""
        if self.client >= 0:
            pb.disconnect(self.client)
            self.client = -1
        self.kinematics.close()
        if self._render_world is not None:
            self._render_world.close()
            self._render_world = None

    def __enter__(self) -> RobotSim:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()

    # --- set-up ----------------------------------------------------------------------------
    def _solve_home(self) -> np.ndarray:
        lay = self.settings.layout
        z = lay.table_top_z + lay.bin_wall_height + HOME_HEIGHT_ABOVE_BIN
        q, err, ang = self.kinematics.inverse(
            np.array([*lay.bin_center_xy, z]), _TOP_DOWN, _IK_SEED
        )
        if err > 0.01 or ang > 0.05:
            raise RuntimeError(f"home pose over the bin unreachable ({err * 1000:.1f} mm)")
        return q

    def _solve_active_trajectory(self) -> np.ndarray:
        """Arm joints (F, 7) putting the wrist sensor along its line, aimed at the tray."""
        sens = self.settings.sensors
        target = self.tray_target
        ys = np.linspace(-sens.active_length / 2, sens.active_length / 2, sens.active_frames)
        eyes = np.stack(
            [
                np.full_like(ys, target[0] - sens.active_standoff_x),
                target[1] + ys,
                np.full_like(ys, target[2] + sens.active_height),
            ],
            axis=1,
        )
        joints, seed = [], self.home
        for eye in eyes:
            # Image "down" toward the robot (-x): the roll pybullet's IK reaches along the line.
            rot = look_at_rotation(eye, target, down_hint=(-1.0, 0.0, 0.0))
            q, err, ang = self.kinematics.inverse(eye, rot, seed, link=WRIST_CAMERA_LINK)
            if err > 0.005 or ang > 0.02:
                raise RuntimeError(f"active sensing pose unreachable ({err * 1000:.1f} mm)")
            joints.append(q)
            seed = q
        return np.array(joints)

    def _build(self, names: Sequence[str], seed: int | None = None, right: bool = False) -> None:
        s = self.settings
        self.world = build_world(self.client, s.layout, s.physics, s.cache_dir)
        robot = self.world.robot
        robot.reset_arm(self.home, np.array(baxter.FINGER_OPEN))
        self.controller = ArmController(self.client, robot, self.kinematics, s.control, s.physics)
        self.controller.hold_arm(self.home)
        robot.command_fingers(1.0, s.control.gripper_force_n, s.control.gripper_speed)
        self.objects = []
        self.righted = []
        self._generation += 1
        if not names:
            return
        rng = np.random.default_rng(seed)
        models = [(self.library.model(n), str(self.library.hull_file(n))) for n in names]
        bodies = pour(self.client, models, s.layout, s.pour, s.physics, rng)
        self.objects = [
            SceneObject(i, n, b, m)
            for i, (n, b, (m, _)) in enumerate(zip(names, bodies, models, strict=True))
        ]
        if right:
            self.righted = right_objects(self.client, self.objects, s.layout, s.pour, s.physics)

    # --- scenes ----------------------------------------------------------------------------
    def reset_scene(
        self, seed: int, object_names: Sequence[str] | None = None, right: bool | None = None
    ) -> SimState:
        """Pour a new scene: ``object_names`` (default: ten of the 27 test objects drawn with
        ``seed``) dropped into a box above the tray, shaken, poured and settled; then, when
        ``right`` (default: the pour settings' ``righting``), the paper's righting of objects
        no hand from above can grasp (``righted`` lists their ids). The world is rebuilt from
        scratch, so the same seed, names and righting give the same scene."""
        if isinstance(seed, bool) or not isinstance(seed, (int, np.integer)):
            raise InvalidArgumentError("seed", f"must be an integer, got {seed!r}")
        if not 0 <= int(seed) < 2**63:
            raise InvalidArgumentError("seed", f"must be in [0, 2^63), got {seed}")
        seed = int(seed)
        if object_names is None:
            draw = np.random.default_rng(seed)
            all_names = list(TEST_OBJECTS)
            k = self.settings.pour.num_objects
            names = [all_names[i] for i in draw.choice(len(all_names), size=k, replace=False)]
        else:
            if isinstance(object_names, str):
                raise InvalidArgumentError("object_names", "must be a list of names")
            names = list(object_names)
            if len(names) > MAX_SCENE_OBJECTS:
                raise InvalidArgumentError(
                    "object_names", f"at most {MAX_SCENE_OBJECTS} objects, got {len(names)}"
                )
            for i, n in enumerate(names):
                if n not in TEST_OBJECTS:
                    raise InvalidArgumentError(
                        f"object_names[{i}]", f"unknown object {n!r} (not a test object)"
                    )
        # The pour draws from its own stream so naming objects does not change placements.
        if right is None:
            right = self.settings.pour.righting
        self._build(names, seed=np.random.SeedSequence([seed, 1]), right=bool(right))
        self._seed = seed
        self._capture_rng = np.random.default_rng([seed, 2])
        self._sim_time = 0.0
        return self.state()

    # --- state -----------------------------------------------------------------------------
    def state(self) -> SimState:
        """Objects (in the tray, out of it, removed), joint state and gripper width."""
        lay = self.settings.layout
        inside, outside = [], []
        for o in self.objects:
            if o.removed:
                continue
            p, q = body_pose(self.client, o.body)
            st = ObjectState(o.object_id, o.name, p, q, in_tray(p, lay))
            (inside if st.in_tray else outside).append(st)
        robot = self.world.robot
        fingers = robot.finger_positions()
        return SimState(
            seed=self._seed,
            objects_in_tray=inside,
            objects_out_of_tray=outside,
            removed_object_ids=[o.object_id for o in self.objects if o.removed],
            joint_names=ARM_JOINTS,
            joint_positions=robot.arm_positions(),
            gripper_width_m=float(PAD_GAP_CLOSED + fingers[0] - fingers[1]),
            sim_time_s=self._sim_time,
        )

    # --- sensing ---------------------------------------------------------------------------
    def _caster(self) -> RayCaster:
        meshes = [box_mesh_arrays([b for group in self._boxes.values() for b in group])]
        for o in self.objects:
            if o.removed:
                continue
            p, q = body_pose(self.client, o.body)
            r = pose_from(p, np.eye(3))
            r[:3, :3] = np.asarray(pb.getMatrixFromQuaternion(q.tolist())).reshape(3, 3)
            vertices, faces = (
                (o.model.vertices, o.model.faces)
                if self.settings.sensors.surface == "visual"
                else o.model.collision_mesh
            )
            meshes.append((vertices @ r[:3, :3].T + r[:3, 3], faces))
        return RayCaster(meshes)

    def _crop(self) -> tuple[np.ndarray, np.ndarray]:
        lay, sens = self.settings.layout, self.settings.sensors
        m = sens.crop_margin
        lo = np.array([*(np.array(lay.tray_inner_min_xy) + m), lay.tray_floor_top_z - 0.01])
        hi = np.array(
            [*(np.array(lay.tray_inner_max_xy) - m), lay.tray_floor_top_z + sens.crop_height]
        )
        return lo, hi

    def capture(
        self, mode: str = "passive", noise: bool = True, seed: int | None = None
    ) -> CloudCapture:
        """A cloud of the tray, cropped to inside its walls, in the base frame.

        ``passive``: the two static waist sensors, fused. ``active``: the wrist sensor swept
        along its 46 cm line (the arm moved there and back kinematically, clear above the
        scene), the frames fused in a TSDF. ``noise`` applies the shared depth-noise model;
        its draws come from ``seed`` if given, else from a stream seeded by the scene seed.
        """
        if mode not in CAPTURE_MODES:
            raise InvalidArgumentError("mode", f"must be one of {CAPTURE_MODES}, got {mode!r}")
        t0 = time.perf_counter()
        rng = np.random.default_rng(seed) if seed is not None else self._capture_rng
        model = self.noise_model if noise else None
        cam_s = self.settings.sensors.camera
        caster = self._caster()
        lo, hi = self._crop()
        if mode == "passive":
            parts, index = [], []
            for i, cam in enumerate(self.static_cameras):
                pts = depth_to_points(sense_depth(caster, cam, cam_s, model, rng), cam)
                pts = pts[crop_box(pts, lo, hi)]
                parts.append(pts)
                index.append(np.full(len(pts), i, dtype=np.int32))
            cameras = self.static_cameras
            points, camera_index = np.concatenate(parts), np.concatenate(index)
        else:
            cameras, depths = self._sweep_wrist_sensor(caster, model, rng)
            sens = self.settings.sensors
            fusion = TsdfFusion(
                sens.tsdf_voxel_size,
                sens.tsdf_trunc_voxels,
                sens.tsdf_block_resolution,
                sens.tsdf_block_count,
            )
            depth_max = (
                float(np.max([np.linalg.norm(c.position - self.tray_target) for c in cameras]))
                + 0.3
            )
            for d, c in zip(depths, cameras, strict=True):
                fusion.integrate(d, c, depth_max)
            points = fusion.points(sens.tsdf_weight_threshold)
            points = points[crop_box(points, lo, hi)]
            camera_index = nearest_seeing_frame(
                points, depths, cameras, sens.visibility_tolerance
            ).astype(np.int32)
        return CloudCapture(
            mode=mode,
            points=points,
            camera_index=camera_index,
            viewpoints=np.array([c.position for c in cameras]),
            camera_poses=np.array([c.pose for c in cameras]),
            noise=noise,
            wall_seconds=time.perf_counter() - t0,
        )

    def _sweep_wrist_sensor(self, caster, model, rng) -> tuple[list[Camera], list[np.ndarray]]:
        robot = self.world.robot
        q_before = robot.arm_positions()
        fingers = robot.finger_positions()
        cam_s = self.settings.sensors.camera
        cameras, depths = [], []
        try:
            for i, q in enumerate(self.active_joints):
                robot.reset_arm(q, fingers)
                p, r = robot.link_pose(robot.camera_link)
                cam = make_camera(f"wrist_{i}", pose_from(p, r), cam_s)
                cameras.append(cam)
                depths.append(sense_depth(caster, cam, cam_s, model, rng))
        finally:
            robot.reset_arm(q_before, fingers)
            self.controller.hold_arm(q_before)
        return cameras, depths

    def true_surface_distance(self, points: np.ndarray) -> np.ndarray:
        """Distance (m) from each point to the true surfaces (objects, tray, table, bin)."""
        return self._caster().distance(np.asarray(points, dtype=np.float64))

    # --- acting ----------------------------------------------------------------------------
    def _joints(self, value: object, field: str) -> np.ndarray:
        try:
            q = np.asarray(value, dtype=np.float64)
        except (TypeError, ValueError) as exc:
            raise InvalidArgumentError(field, f"cannot be read as numbers: {exc}") from exc
        if q.shape != (7,):
            raise InvalidArgumentError(
                field, f"must hold 7 joint positions ({', '.join(ARM_JOINTS)}), got shape {q.shape}"
            )
        lim = self.joint_limits
        for i, v in enumerate(q):
            if not math.isfinite(v):
                raise InvalidArgumentError(f"{field}[{i}]", f"{ARM_JOINTS[i]} is not finite")
            if not lim.lower[i] - 1e-9 <= v <= lim.upper[i] + 1e-9:
                raise InvalidArgumentError(
                    f"{field}[{i}]",
                    f"{ARM_JOINTS[i]} = {v:.4f} rad is beyond its limits "
                    f"[{lim.lower[i]:.4f}, {lim.upper[i]:.4f}]",
                )
        return q

    def validate_plan(self, plan: GraspPlan) -> tuple[tuple[np.ndarray, ...], float]:
        """Checked joints and the finger opening (0..1); raises InvalidArgumentError."""
        qs = tuple(
            self._joints(getattr(plan, f), f"plan.{f}")
            for f in ("pre_grasp_joints", "grasp_joints", "lift_joints")
        )
        width = plan.gripper_width_m
        if width is None:
            return qs, 1.0
        try:
            w = float(width)
        except (TypeError, ValueError) as exc:
            raise InvalidArgumentError("plan.gripper_width_m", f"not a number: {exc}") from exc
        if not (math.isfinite(w) and PAD_GAP_CLOSED <= w <= PAD_GAP_OPEN + 1e-9):
            raise InvalidArgumentError(
                "plan.gripper_width_m",
                f"must be within the gripper's [{PAD_GAP_CLOSED}, {PAD_GAP_OPEN:.4f}] m, "
                f"got {width!r}",
            )
        return qs, opening_for_width(w)

    def execute_plan(self, plan: GraspPlan) -> ExecutionOutcome:
        """Run a plan from the current pose; returns how it went (see controller.py).

        The plan is validated before anything moves: bad input raises InvalidArgumentError
        naming the field and leaves the scene as it was. The arm ends at home over the bin.
        """
        qs, opening = self.validate_plan(plan)
        static = {"tray": self.world.tray, "table": self.world.table, "bin": self.world.bin}
        outcome = execute(
            self.client,
            self.controller,
            self.objects,
            qs,
            opening,
            self.home,
            self.settings.layout,
            static,
        )
        self._sim_time += outcome.sim_seconds.get("total", 0.0)
        return outcome

    def inverse_kinematics(
        self,
        position: np.ndarray,
        rotation: np.ndarray,
        seed: np.ndarray | None = None,
        link: str = GRIPPER_LINK,
    ) -> tuple[np.ndarray, float, float]:
        """Arm joints placing ``link`` (default the fingertip frame ``right_gripper``: z =
        approach, y = closing direction) at a base-frame pose, with pybullet's IK in 8 passes;
        returns (q (7,), position error m, angle error rad). A convenience for tests and demos,
        not a planner (no collision checks)."""
        return self.kinematics.inverse(
            np.asarray(position, dtype=np.float64),
            np.asarray(rotation, dtype=np.float64),
            self.home if seed is None else np.asarray(seed, dtype=np.float64),
            link=link,
        )

    # --- pictures --------------------------------------------------------------------------
    def named_views(self) -> dict[str, tuple[np.ndarray, np.ndarray]]:
        """Named cameras for ``render``: (eye, target) in the base frame."""
        t = self.tray_target
        views = {
            "overview": (np.array([1.5, -1.1, 0.6]), np.array([0.45, -0.4, -0.2])),
            "top": (t + np.array([0.0, 0.0, 0.8]), t),
        }
        for c in self.static_cameras:
            views[c.name] = (c.position, t)
        robot = self.world.robot
        p, r = robot.link_pose(robot.camera_link)
        views["wrist"] = (p, p + 0.5 * r[:, 2])
        return views

    def render(
        self,
        camera: str | None = "overview",
        eye: Sequence[float] | None = None,
        target: Sequence[float] | None = None,
        width: int = 640,
        height: int = 480,
        vfov_deg: float = 45.0,
    ) -> bytes:
        """PNG bytes of the scene with Baxter's visuals (pybullet ER_TINY_RENDERER).

        Either a named camera (``named_views``) or ``eye`` and ``target`` (base frame, m).
        The first call loads the visual model (~1.5 s)."""
        from services.robot.render import RenderWorld, encode_png

        for f, v in (("width", width), ("height", height)):
            if isinstance(v, bool) or not isinstance(v, (int, np.integer)) or not 16 <= v <= 2048:
                raise InvalidArgumentError(f, f"must be an integer in [16, 2048], got {v!r}")
        if not (isinstance(vfov_deg, (int, float)) and 5.0 <= vfov_deg <= 150.0):
            raise InvalidArgumentError("vfov_deg", f"must be in [5, 150] degrees, got {vfov_deg!r}")
        if eye is not None or target is not None:
            e, t = self._point(eye, "eye"), self._point(target, "target")
            # ER_TINY_RENDERER loops for minutes over a camera kilometres away (fuzzing sent
            # 1e7 m): the scene is a few metres across, so 10 m from the base is plenty.
            for name, q in (("eye", e), ("target", t)):
                if np.linalg.norm(q) > RENDER_REACH_M:
                    raise InvalidArgumentError(
                        name, f"must lie within {RENDER_REACH_M:g} m of the robot's base"
                    )
            if np.linalg.norm(t - e) < 1e-6:
                raise InvalidArgumentError("target", "must differ from eye")
        else:
            views = self.named_views()
            if camera not in views:
                raise InvalidArgumentError(
                    "camera", f"unknown camera {camera!r}; one of {sorted(views)}"
                )
            e, t = views[camera]
        if self._render_world is None:
            self._render_world = RenderWorld(self.settings.cache_dir, self._boxes)
        rw = self._render_world
        rw.sync(self._generation, self.client, self.world.robot, self.objects)
        return encode_png(rw.render(e, t, int(width), int(height), float(vfov_deg)))

    @staticmethod
    def _point(value: object, field: str) -> np.ndarray:
        if value is None:
            raise InvalidArgumentError(field, "is required with a custom camera")
        try:
            p = np.asarray(value, dtype=np.float64)
        except (TypeError, ValueError) as exc:
            raise InvalidArgumentError(field, f"cannot be read as numbers: {exc}") from exc
        if p.shape != (3,) or not np.isfinite(p).all():
            raise InvalidArgumentError(field, f"must be 3 finite numbers, got {value!r}")
        return p
