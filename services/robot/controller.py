"""Executing a grasp plan on the simulated Baxter, and judging the outcome from physics.

Motion: joint-space moves streamed to pybullet's position controllers every step (gains 0.2 /
1.0, forces at the URDF efforts, the arm's weight compensated as Baxter's own controller does:
Baxter.compensate_gravity; docs/robot.md's simulation settings: under 0.1 mm of tracking error
near home, but without compensation the 50 N m shoulder saturated out over the tray's far
side and the hand sagged up to 19 cm below its path), on a cubic (smoothstep) profile timed
so that no joint exceeds its URDF velocity limit; the approach and the lift are further
slowed to a Cartesian speed cap (0.10 and 0.15 m/s at the gripper) because a hand arriving at
1.5 rad/s per joint knocks a pile apart.
The fingers close under position control with a 10 N force limit at 0.05 m/s. Between home
and a plan's pre-grasp (and back to the bin with the object) the hand travels up, across at
home's height and down along the approach line (transit.py), not on a joint-space arc: such
arcs dipped into the bin's wall and onto the pile.

Judging, all from the physics state, never by moving objects:

- ``collision_before_closing``: before the fingers start to close, a contact between any robot
  link and an object, the tray, the table or the bin with a normal force above
  ``collision_force_n`` (16 N, the real Baxter's squish threshold: the move stops there, the
  hand backs out to the pre-grasp and goes home). Lighter contacts, such as a pad brushing the
  object it is about to grasp, do not stop the arm; physics decides what they cause;
- ``no_contact``: after closing, no object touches either finger pad;
- ``slipped_or_dropped``: something touched the pads, but after the lift and the 1 s hold no
  object touches both pads, or the object they held did not land in the bin;
- ``object_knocked_out``: an object other than the grasped one that was in the tray before
  the attempt left it. This outranks ``no_contact`` and ``slipped_or_dropped``; on a
  successful grasp the knocked-out objects are listed but the grasp still counts.

Success is the paper's: the object was removed, i.e. carried to the home pose over the bin and
released inside it. Whatever both pads hold after the hold is carried, at any height (a long
object gripped off its centre may pivot and rest a tip on the tray while still held); a held
object that falls out on the way is a drop. Once it rests inside the bin its body is taken out
of the world, so later steps do not pay for it. ``held_height`` (lowest point above the tray
floor after the hold) is reported with every held object.
"""

from __future__ import annotations

import time
from dataclasses import dataclass, field
from itertools import pairwise

import numpy as np
import pybullet as pb
from scipy.interpolate import PchipInterpolator

from services.robot.baxter import Baxter, Kinematics
from services.robot.scene import SceneObject, body_pose, in_tray, lowest_point_z
from services.robot.settings import ControlSettings, LayoutSettings, PhysicsSettings
from services.robot.transit import lowering_transit_path

CAUSES = (
    "none",
    "collision_before_closing",
    "object_knocked_out",
    "no_contact",
    "slipped_or_dropped",
)


@dataclass
class ExecutionOutcome:
    """What happened when a plan ran. Heights in metres above the tray floor's top."""

    success: bool
    cause: str  # one of CAUSES; "none" on success
    grasped_object_id: int | None  # the object held (success) or last touched by both pads
    grasped_object_name: str | None
    knocked_out_object_ids: list[int] = field(default_factory=list)
    released_in_bin: bool = False
    collision_with: str | None = None  # e.g. "object 3 (065-a_cups)", "tray"
    collision_detail: str | None = None  # e.g. "r_gripper_l_finger_tip during approach"
    held_height: float | None = None  # grasped object's lowest point after the hold
    sim_seconds: dict[str, float] = field(default_factory=dict)  # per phase, simulated
    wall_seconds: float = 0.0


class ArmController:
    """Moves the right arm and gripper by stepping one pybullet client."""

    def __init__(
        self,
        client: int,
        robot: Baxter,
        kinematics: Kinematics,
        control: ControlSettings,
        physics: PhysicsSettings,
    ) -> None:
        self.client = client
        self.robot = robot
        self.kin = kinematics
        self.control = control
        self.dt = physics.time_step_s
        self.gravity = physics.gravity_mps2 if control.gravity_compensation else 0.0
        self.target = robot.arm_positions()
        self.transit_fallbacks = 0  # transits that found no up-across-down path

    def hold_arm(self, q: np.ndarray) -> None:
        self.target = np.asarray(q, dtype=np.float64).copy()
        c = self.control
        self.robot.command_arm(self.target, np.zeros(7), c.arm_position_gain, c.arm_velocity_gain)

    def _step(self) -> None:
        if self.gravity:
            self.robot.compensate_gravity(self.gravity)
        pb.stepSimulation(physicsClientId=self.client)

    def step(self, seconds: float, monitor=None) -> tuple[float, object]:
        """Step ``seconds`` holding the current targets; stops early when ``monitor`` answers."""
        n = max(1, round(seconds / self.dt))
        for i in range(n):
            self._step()
            if monitor is not None:
                hit = monitor()
                if hit is not None:
                    return (i + 1) * self.dt, hit
        return n * self.dt, None

    def move(self, q_goal: np.ndarray, cartesian_speed: float | None = None, monitor=None):
        """Move the arm to ``q_goal``; returns (simulated seconds, what the monitor found)."""
        c = self.control
        q0 = self.robot.arm_positions()
        dq = np.asarray(q_goal, dtype=np.float64) - q0
        # A smoothstep's peak speed is 1.5x its mean: time it so the peak meets the limit.
        duration = 1.5 * float(
            np.max(np.abs(dq) / (self.robot.limits.velocity * c.joint_speed_fraction))
        )
        if cartesian_speed is not None:
            p0 = self.robot.link_pose(self.robot.gripper_link)[0]
            p1 = self.kin.forward(q_goal)[0]
            duration = max(duration, 1.5 * float(np.linalg.norm(p1 - p0)) / cartesian_speed)
        n = max(1, int(np.ceil(duration / self.dt)))
        elapsed = 0.0
        for i in range(1, n + 1):
            tau = i / n
            s = 3 * tau**2 - 2 * tau**3
            sd = 6 * tau * (1 - tau) / (n * self.dt)
            hit = self._drive(q0 + s * dq, sd * dq, monitor)
            elapsed += self.dt
            if hit is not None:
                return elapsed, hit
        self.hold_arm(q_goal)
        settle = 0.0
        while settle < c.settle_max_s:
            if np.max(np.abs(self.robot.arm_positions() - q_goal)) < c.settle_tolerance_rad:
                break
            t, hit = self.step(self.dt, monitor)
            settle += t
            if hit is not None:
                return elapsed + settle, hit
        return elapsed + settle, None

    def _drive(self, target: np.ndarray, qd: np.ndarray, monitor):
        """One step toward ``target`` at velocity ``qd``; if the monitor reports a hit, hold
        the arm where it is and return the hit."""
        c = self.control
        self.target = target
        self.robot.command_arm(target, qd, c.arm_position_gain, c.arm_velocity_gain)
        self._step()
        if monitor is not None:
            hit = monitor()
            if hit is not None:
                self.hold_arm(self.robot.arm_positions())
                return hit
        return None

    def move_path(self, path: np.ndarray, cartesian_speed: float, monitor=None):
        """Move the arm through joint waypoints (K, 7), the first being where it is, linearly
        between them, then settle at the last. The path is cut into legs where the gripper's
        direction turns by more than ``corner_deg``; each leg is one smoothstep, timed so that
        no joint exceeds its speed limit and the gripper stays under ``cartesian_speed``.
        The gripper's acceleration is capped at ``max_accel`` as well. (One smoothstep over
        the whole path kept its speed through the turn from the up leg into the across leg:
        clamps held after the lift were shaken out there.) Returns (simulated seconds, what
        the monitor found)."""
        path = np.asarray(path, dtype=np.float64)
        path = np.concatenate([self.robot.arm_positions()[None], path[1:]])
        tips = np.array([self.kin.forward(q)[0] for q in path])
        elapsed = 0.0
        for leg in _legs(tips, self.control.corner_deg):
            t, hit = self._smooth_leg(path[leg], tips[leg], cartesian_speed, monitor)
            elapsed += t
            if hit is not None:
                return elapsed, hit
        t, hit = self.move(path[-1], monitor=monitor)
        return elapsed + t, hit

    def _smooth_leg(self, path: np.ndarray, tips: np.ndarray, cartesian_speed: float, monitor):
        c = self.control
        seg = np.diff(path, axis=0)
        seg_len = np.linalg.norm(np.diff(tips, axis=0), axis=1)
        seg_t = np.maximum(
            np.max(np.abs(seg) / (self.robot.limits.velocity * c.joint_speed_fraction), axis=1),
            seg_len / cartesian_speed,
        )
        total = float(seg_t.sum())
        if total <= 0.0:
            return 0.0, None
        # A smoothstep of duration T over a length L peaks at 6 L / T^2 m/s^2: keep it under
        # max_accel (the leg runs 1.5 x total; timed by speed alone, the 2 cm up leg from a
        # lift took 0.06 s and peaked at 3.4 g, which shook a 202 g clamp out of the pads).
        length = float(seg_len.sum())
        total = max(total, np.sqrt(6.0 * length / c.max_accel) / 1.5)
        knots = np.concatenate([[0.0], np.cumsum(seg_t)]) / float(seg_t.sum())
        keep = np.concatenate([[True], np.diff(knots) > 1e-9])
        # Through the waypoints on a monotone cubic (continuous velocity, no overshoot): a
        # polyline jolted the hand at every waypoint (3-10 m/s^2 spikes every 8 steps).
        curve = PchipInterpolator(knots[keep], path[keep], axis=0)
        slope = curve.derivative()
        n = max(1, int(np.ceil(1.5 * total / self.dt)))
        elapsed = 0.0
        for i in range(1, n + 1):
            tau = i / n
            u = min(3 * tau**2 - 2 * tau**3, 1.0)
            ud = 6 * tau * (1 - tau) / (n * self.dt)
            hit = self._drive(curve(u), slope(u) * ud, monitor)
            elapsed += self.dt
            if hit is not None:
                return elapsed, hit
        return elapsed, None

    def transit(self, q_goal: np.ndarray, transit_z: float, monitor=None):
        """Move to ``q_goal`` up, across at ``transit_z`` (else at the lower heights of
        ``transit_lower_by``) and down (transit.py), or by a plain joint-space move when no
        such path solves. Returns (simulated s, monitor's finding)."""
        path = lowering_transit_path(
            self.kin,
            self.robot.arm_positions(),
            q_goal,
            transit_z,
            self.control.transit_lower_by,
        )
        self.transit_fallbacks += path is None
        if path is None:
            return self.move(q_goal, monitor=monitor)
        return self.move_path(path, self.control.transit_speed, monitor)

    def fingers(self, opening: float, seconds: float) -> float:
        c = self.control
        self.robot.command_fingers(opening, c.gripper_force_n, c.gripper_speed)
        return self.step(seconds)[0]


def _legs(tips: np.ndarray, corner_deg: float) -> list[slice]:
    """Index slices of a waypoint path (K, 3 gripper positions), cut at the waypoints where
    the direction of travel turns by more than corner_deg (consecutive legs share the
    waypoint); segments shorter than 0.1 mm keep the direction before them."""
    d = np.diff(tips, axis=0)
    length = np.linalg.norm(d, axis=1)
    cuts, last = [0], None
    cos_max = np.cos(np.radians(corner_deg))
    for i, (v, n) in enumerate(zip(d, length, strict=True)):
        if n < 1e-4:
            continue
        u = v / n
        if last is not None and float(u @ last) < cos_max:
            cuts.append(i)
        last = u
    cuts.append(len(tips) - 1)
    return [slice(a, b + 1) for a, b in pairwise(cuts) if b > a]


def pad_contacts(client: int, robot: Baxter, bodies: dict[int, int]) -> dict[int, set[int]]:
    """{object id: set of pad links touching it} for objects (body -> object id) in contact."""
    out: dict[int, set[int]] = {}
    for pad in robot.pads:
        for c in pb.getContactPoints(bodyA=robot.body, linkIndexA=pad, physicsClientId=client):
            oid = bodies.get(c[2])
            if oid is not None:
                out.setdefault(oid, set()).add(pad)
    return out


class CollisionMonitor:
    """Finds the first contact of the robot with an object, the tray or the table above a
    force threshold; returns a description of what was hit, else None."""

    def __init__(self, client: int, robot: Baxter, targets: dict[int, str], force_n: float) -> None:
        self.client, self.robot, self.targets, self.force = client, robot, targets, force_n
        self.link: str | None = None  # the robot link of the contact found

    def __call__(self) -> str | None:
        for c in pb.getContactPoints(bodyA=self.robot.body, physicsClientId=self.client):
            name = self.targets.get(c[2])
            if name is not None and c[9] > self.force:
                info = pb.getJointInfo(self.robot.body, c[3], physicsClientId=self.client)
                self.link = info[12].decode() if c[3] >= 0 else "base"
                return name
        return None


def execute(
    client: int,
    controller: ArmController,
    objects: list[SceneObject],
    plan_q: tuple[np.ndarray, np.ndarray, np.ndarray],
    opening: float,
    home: np.ndarray,
    layout: LayoutSettings,
    static_bodies: dict[str, int],
) -> ExecutionOutcome:
    """Run pre-grasp -> grasp -> close -> lift -> hold -> (bin | home) and judge it."""
    t_wall = time.perf_counter()
    c = controller.control
    robot = controller.robot
    pre, grasp, lift = plan_q
    live = [o for o in objects if not o.removed]
    by_body = {o.body: o.object_id for o in live}
    names = {o.object_id: o.name for o in live}
    was_in_tray = {o.object_id for o in live if in_tray(body_pose(client, o.body)[0], layout)}
    targets = {o.body: f"object {o.object_id} ({o.name})" for o in live}
    targets[static_bodies["tray"]] = "tray"
    targets[static_bodies["table"]] = "table"
    if "bin" in static_bodies:
        targets[static_bodies["bin"]] = "bin"
    transit_z = layout.tray_floor_top_z + c.transit_height
    monitor = CollisionMonitor(client, robot, targets, c.collision_force_n)
    sim: dict[str, float] = {}
    outcome = ExecutionOutcome(False, "none", None, None)

    robot.command_fingers(opening, c.gripper_force_n, c.gripper_speed)
    sim["to_pre_grasp"], hit = controller.transit(pre, transit_z, monitor=monitor)
    phase = "to_pre_grasp"
    if hit is None:
        sim["approach"], hit = controller.move(grasp, c.approach_speed, monitor=monitor)
        phase = "approach"
    if hit is not None:
        outcome.cause, outcome.collision_with = "collision_before_closing", hit
        outcome.collision_detail = f"{monitor.link} during {phase}"
        sim["retreat"] = controller.move(pre)[0]
        sim["to_home"] = controller.transit(home, transit_z)[0]
        return _finish(client, outcome, objects, was_in_tray, layout, sim, t_wall, names)

    sim["close"] = controller.fingers(0.0, c.gripper_close_s)
    touched = pad_contacts(client, robot, by_body)
    sim["lift"] = controller.move(lift, c.lift_speed)[0]
    if touched:
        sim["hold"] = controller.step(c.hold_s)[0]
    held = {
        oid: pads for oid, pads in pad_contacts(client, robot, by_body).items() if len(pads) == 2
    }
    floor = layout.tray_floor_top_z
    heights = {oid: lowest_point_z(client, objects[oid]) - floor for oid in held}
    if held:
        # Everything the pads still hold is carried, whatever its height: a long object
        # gripped off its centre pivots between the pads and may rest a tip on the tray while
        # still held, and the real protocol judges it by whether it reaches the box.
        oid = max(held, key=lambda i: heights[i])
        outcome.grasped_object_id = oid
        outcome.held_height = heights[oid]
        sim["to_bin"] = controller.transit(home, transit_z)[0]
        sim["release"] = controller.fingers(1.0, c.release_s)
        obj = objects[oid]
        outcome.released_in_bin = _in_bin(body_pose(client, obj.body)[0], layout)
        if outcome.released_in_bin:
            outcome.success = True
            pb.removeBody(obj.body, physicsClientId=client)
            obj.removed = True
        else:
            outcome.cause = "slipped_or_dropped"
    else:
        both = [oid for oid, pads in touched.items() if len(pads) == 2]
        if both:
            outcome.grasped_object_id = both[0]
        outcome.cause = "slipped_or_dropped" if touched else "no_contact"
        sim["open"] = controller.fingers(1.0, c.gripper_open_s)
        sim["to_home"] = controller.transit(home, transit_z)[0]
    return _finish(client, outcome, objects, was_in_tray, layout, sim, t_wall, names)


def _finish(client, outcome, objects, was_in_tray, layout, sim, t_wall, names):
    knocked = [
        o.object_id
        for o in objects
        if o.object_id in was_in_tray
        and not o.removed
        and o.object_id != outcome.grasped_object_id
        and not in_tray(body_pose(client, o.body)[0], layout)
    ]
    outcome.knocked_out_object_ids = knocked
    if knocked and outcome.cause in ("no_contact", "slipped_or_dropped"):
        outcome.cause = "object_knocked_out"
    if outcome.grasped_object_id is not None:
        outcome.grasped_object_name = names.get(outcome.grasped_object_id)
    outcome.sim_seconds = {k: round(v, 4) for k, v in sim.items()}
    outcome.sim_seconds["total"] = round(sum(sim.values()), 4)
    outcome.wall_seconds = time.perf_counter() - t_wall
    return outcome


def _in_bin(position: np.ndarray, layout: LayoutSettings) -> bool:
    cx, cy = layout.bin_center_xy
    sx, sy = layout.bin_size_xy
    x, y, z = position
    return bool(
        abs(x - cx) < sx / 2
        and abs(y - cy) < sy / 2
        and z < layout.table_top_z + layout.bin_wall_height + 0.05
    )
