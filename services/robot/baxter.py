"""Baxter in pybullet: joint and link indices, limits, loading, and an IK helper.

The right arm (right_s0 ... right_w2) and its electric gripper are used; the left arm is parked
out of the way. pybullet ignores ``<mimic>``, so both finger joints are driven. Finger joint
value 0 is closed (pad gap 30.0 mm in the wide slot), 0.020833 m each way is open (71.7 mm).

IK: pybullet's damped-least-squares ``calculateInverseKinematics`` on a robot of its own in a
separate client (so solving never disturbs a running scene), with limits, ranges and rest
poses, in several passes that clip to the limits and restart from the last solution: one call
leaves up to 4 mm; 8 passes bring it under 2 mm (docs/robot.md, "Where the tray goes").
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import numpy as np
import pybullet as pb
from scipy.spatial.transform import Rotation

from graspd.schema.transforms import quaternions_from_rotations, rotations_from_quaternions
from services.common.gripper_geometry import GPD_HAND_DEPTH
from services.robot.baxter_urdf import processed_urdf

ARM_JOINTS = ("right_s0", "right_s1", "right_e0", "right_e1", "right_w0", "right_w1", "right_w2")
FINGER_JOINTS = ("r_gripper_l_finger_joint", "r_gripper_r_finger_joint")
FINGER_OPEN = (0.020833, -0.020833)  # joint values, metres; closed is (0, 0)
FINGER_STROKE = 0.020833  # per finger
PAD_GAP_CLOSED = 0.0300  # metres between the pads' inner surfaces (measured, see tests)
PAD_GAP_OPEN = PAD_GAP_CLOSED + 2 * FINGER_STROKE
GRIPPER_LINK = "right_gripper"  # at the fingertips: the pads span z -33.5 .. +3.5 mm of it
WRIST_CAMERA_LINK = "right_hand_camera_link"
PAD_LINKS = ("r_gripper_l_finger_tip", "r_gripper_r_finger_tip")
# Left arm parked up and out to the left, clear of the tray and of the right arm.
LEFT_PARK = {
    "left_s0": 0.8,
    "left_s1": -1.2,
    "left_e0": 0.0,
    "left_e1": 1.9,
    "left_w0": 0.0,
    "left_w1": 0.8,
    "left_w2": 0.0,
}
IK_PASSES = 8


@dataclass(frozen=True)
class JointLimits:
    """Right-arm limits from the URDF, in ARM_JOINTS order (rad, rad/s, N m)."""

    lower: np.ndarray
    upper: np.ndarray
    velocity: np.ndarray
    effort: np.ndarray


class Baxter:
    """Indices and commands of one loaded Baxter body in one pybullet client."""

    def __init__(self, client: int, cache_dir: Path, visuals: bool = False) -> None:
        self.client = client
        self.body = pb.loadURDF(
            str(processed_urdf(cache_dir, visuals)),
            useFixedBase=True,
            flags=pb.URDF_USE_IMPLICIT_CYLINDER,  # true cylinders for the finger pads
            physicsClientId=client,
        )
        self.joint_index: dict[str, int] = {}
        self.link_index: dict[str, int] = {}
        arm_info: dict[str, tuple] = {}
        self.movable: list[int] = []  # every non-fixed joint, the order IK answers in
        parent: dict[int, int] = {}
        for j in range(pb.getNumJoints(self.body, physicsClientId=client)):
            info = pb.getJointInfo(self.body, j, physicsClientId=client)
            name = info[1].decode()
            self.joint_index[name] = j
            parent[j] = info[16]
            self.link_index[info[12].decode()] = j
            if info[2] != pb.JOINT_FIXED:
                self.movable.append(j)
            if name in ARM_JOINTS:
                arm_info[name] = info
        self.limits = JointLimits(
            *(np.array([arm_info[n][k] for n in ARM_JOINTS]) for k in (8, 9, 11, 10))
        )
        self.arm = [self.joint_index[n] for n in ARM_JOINTS]
        self.fingers = [self.joint_index[n] for n in FINGER_JOINTS]
        self.pads = [self.link_index[n] for n in PAD_LINKS]
        self.gripper_link = self.link_index[GRIPPER_LINK]
        self.camera_link = self.link_index[WRIST_CAMERA_LINK]
        # Links the right arm's motors carry (right_s0's link and everything beyond it) and
        # their masses (kg), for compensate_gravity.
        s0 = self.joint_index[ARM_JOINTS[0]]
        self.arm_links = [j for j in parent if _descends_from(j, s0, parent)]
        self.arm_link_masses = np.array(
            [pb.getDynamicsInfo(self.body, j, physicsClientId=client)[0] for j in self.arm_links]
        )

    # --- state -------------------------------------------------------------------------------
    def arm_positions(self) -> np.ndarray:
        states = pb.getJointStates(self.body, self.arm, physicsClientId=self.client)
        return np.array([s[0] for s in states])

    def finger_positions(self) -> np.ndarray:
        states = pb.getJointStates(self.body, self.fingers, physicsClientId=self.client)
        return np.array([s[0] for s in states])

    def link_pose(self, link: int) -> tuple[np.ndarray, np.ndarray]:
        """(position (3,), rotation (3, 3)) of a link frame in the base frame."""
        s = pb.getLinkState(
            self.body, link, computeForwardKinematics=True, physicsClientId=self.client
        )
        return np.array(s[4]), rotations_from_quaternions(np.array(s[5]))[0]

    def reset_arm(self, q: np.ndarray, fingers: np.ndarray | None = None) -> None:
        """Teleport the arm (and fingers) to ``q`` with zero velocity; motors follow."""
        for j, v in zip(self.arm, q, strict=True):
            pb.resetJointState(self.body, j, float(v), 0.0, physicsClientId=self.client)
        if fingers is not None:
            for j, v in zip(self.fingers, fingers, strict=True):
                pb.resetJointState(self.body, j, float(v), 0.0, physicsClientId=self.client)

    def park_left_arm(self) -> None:
        """Put the left arm (and every other joint) where it stays, held by its motors."""
        for name, j in self.joint_index.items():
            if j not in self.movable or j in self.arm or j in self.fingers:
                continue
            target = LEFT_PARK.get(name, 0.0)
            pb.resetJointState(self.body, j, target, 0.0, physicsClientId=self.client)
            pb.setJointMotorControl2(
                self.body,
                j,
                pb.POSITION_CONTROL,
                targetPosition=target,
                force=500.0,
                physicsClientId=self.client,
            )

    # --- commands ----------------------------------------------------------------------------
    def command_arm(
        self, q: np.ndarray, qd: np.ndarray, position_gain: float, velocity_gain: float
    ) -> None:
        pb.setJointMotorControlArray(
            self.body,
            self.arm,
            pb.POSITION_CONTROL,
            targetPositions=[float(v) for v in q],
            targetVelocities=[float(v) for v in qd],
            forces=[float(v) for v in self.limits.effort],
            positionGains=[position_gain] * 7,
            velocityGains=[velocity_gain] * 7,
            physicsClientId=self.client,
        )

    def compensate_gravity(self, gravity_mps2: float) -> None:
        """Hold the right arm's links up against their weight for the next simulation step (a
        force at each link's centre of mass; pybullet clears applied forces after every step).

        Baxter's joint controller adds gravity-compensation torques to every command (the SDK
        publishes them as ``gravity_compensation_torques``), so its 50 / 15 N m efforts are left
        for motion. Without them the shoulder (s1) saturates at 50 N m holding the arm out over
        the tray (48 N m at home): measured on active seeds 1013 and 1025, the hand sagged
        12-23 cm below its transit path and the fingers hit the pile on the way down."""
        states = pb.getLinkStates(self.body, self.arm_links, physicsClientId=self.client)
        for link, state, mass in zip(self.arm_links, states, self.arm_link_masses, strict=True):
            pb.applyExternalForce(
                self.body,
                link,
                [0.0, 0.0, float(mass) * gravity_mps2],
                state[0],
                pb.WORLD_FRAME,
                physicsClientId=self.client,
            )

    def command_fingers(self, opening: float, force: float, speed: float) -> None:
        """``opening`` 0 (closed) .. 1 (open); each finger under a force limit and a speed cap."""
        for j, full in zip(self.fingers, FINGER_OPEN, strict=True):
            pb.setJointMotorControl2(
                self.body,
                j,
                pb.POSITION_CONTROL,
                targetPosition=float(opening) * full,
                force=force,
                maxVelocity=speed,
                physicsClientId=self.client,
            )


# GPD's hand: fingertips ``hand_depth`` (GPD_HAND_DEPTH, 6 cm) ahead of the hand base along the
# approach. The
# pads' tips are 3.5 mm beyond the ``right_gripper`` link origin along its z.
PAD_TIP_BEYOND_LINK = 0.0035


def _descends_from(link: int, ancestor: int, parent: dict[int, int]) -> bool:
    while link >= 0:
        if link == ancestor:
            return True
        link = parent[link]
    return False


def gripper_link_pose_from_hand(
    position: np.ndarray, rotation: np.ndarray, hand_depth: float = GPD_HAND_DEPTH
) -> tuple[np.ndarray, np.ndarray]:
    """A GPD grasp (hand-base position; rotation columns approach, binormal, axis) -> the
    ``right_gripper`` link pose (z = approach, y = closing direction) with the pads' tips
    where GPD's fingertips are."""
    r = np.asarray(rotation, dtype=np.float64)
    approach, binormal, axis = r[:, 0], r[:, 1], r[:, 2]
    link_rotation = np.stack([-axis, binormal, approach], axis=1)
    link_position = np.asarray(position) + (hand_depth - PAD_TIP_BEYOND_LINK) * approach
    return link_position, link_rotation


def opening_for_width(width_m: float) -> float:
    """Finger command (0 closed .. 1 open) for a pad gap of ``width_m``."""
    return float(np.clip((width_m - PAD_GAP_CLOSED) / (PAD_GAP_OPEN - PAD_GAP_CLOSED), 0, 1))


class Kinematics:
    """IK and FK of the right arm on a Baxter in a pybullet client of its own."""

    def __init__(self, cache_dir: Path) -> None:
        self.client = pb.connect(pb.DIRECT)
        self.robot = Baxter(self.client, cache_dir, visuals=False)
        self.robot.park_left_arm()
        lim = self.robot.limits
        self._dof = len(self.robot.movable)
        self._arm_slots = [self.robot.movable.index(j) for j in self.robot.arm]
        lower = np.full(self._dof, -10.0)
        upper = np.full(self._dof, 10.0)
        for j in self.robot.movable:
            info = pb.getJointInfo(self.robot.body, j, physicsClientId=self.client)
            lower[self.robot.movable.index(j)] = info[8]
            upper[self.robot.movable.index(j)] = info[9]
        lower[self._arm_slots] = lim.lower
        upper[self._arm_slots] = lim.upper
        self._lower, self._upper = lower, upper

    def refine(
        self,
        position: np.ndarray,
        rotation: np.ndarray,
        seed: np.ndarray,
        link: str = GRIPPER_LINK,
        iterations: int = 40,
        damping: float = 0.02,
    ) -> tuple[np.ndarray, float, float]:
        """Damped least squares on pybullet's Jacobian from ``seed`` to the pose: the arm moves
        the least it can, so it stays on the seed's branch. Returns (q, position error m,
        angle rad). Why beside ``inverse``: pybullet's solver, with limits and its pull toward
        the rest pose, left 9-14 mm after a 6 cm move from some pre-grasps even in 6 passes."""
        target_r = np.asarray(rotation, dtype=np.float64)
        target_p = np.asarray(position, dtype=np.float64)
        lower, upper = self.robot.limits.lower, self.robot.limits.upper
        q = np.clip(np.asarray(seed, dtype=np.float64), lower, upper)
        link_i = self.robot.link_index[link]
        zeros = [0.0] * self._dof
        err_p = ang = np.inf
        for _ in range(iterations):
            p, r = self.forward(q, link)
            e_p = target_p - p
            e_r = Rotation.from_matrix(target_r @ r.T).as_rotvec()
            err_p, ang = float(np.linalg.norm(e_p)), float(np.linalg.norm(e_r))
            if err_p < 1e-4 and ang < 1e-3:
                break
            full = [
                s[0]
                for s in pb.getJointStates(
                    self.robot.body, self.robot.movable, physicsClientId=self.client
                )
            ]
            jt, jr = pb.calculateJacobian(
                self.robot.body,
                link_i,
                [0.0, 0.0, 0.0],
                full,
                zeros,
                zeros,
                physicsClientId=self.client,
            )
            jac = np.vstack([np.array(jt)[:, self._arm_slots], np.array(jr)[:, self._arm_slots]])
            e = np.concatenate([e_p, e_r])
            dq = jac.T @ np.linalg.solve(jac @ jac.T + damping**2 * np.eye(6), e)
            q = np.clip(q + dq, lower, upper)
        else:
            p, r = self.forward(q, link)
            err_p = float(np.linalg.norm(target_p - p))
            ang = float(np.linalg.norm(Rotation.from_matrix(target_r @ r.T).as_rotvec()))
        return q, err_p, ang

    def close(self) -> None:
        if self.client >= 0:
            pb.disconnect(self.client)
            self.client = -1

    def forward(self, q: np.ndarray, link: str = GRIPPER_LINK) -> tuple[np.ndarray, np.ndarray]:
        """(position, rotation) of ``link`` at arm joints ``q`` in the base frame."""
        self.robot.reset_arm(q)
        return self.robot.link_pose(self.robot.link_index[link])

    def inverse(
        self,
        position: np.ndarray,
        rotation: np.ndarray,
        seed: np.ndarray,
        link: str = GRIPPER_LINK,
        passes: int = IK_PASSES,
        rest: np.ndarray | None = None,
    ) -> tuple[np.ndarray, float, float]:
        """Arm joints putting ``link`` at the pose; returns (q, position error m, angle rad).

        The solver starts from ``seed`` and is pulled toward ``rest`` (default: the seed) in
        the arm's redundant direction. The result is within the joint limits; check the
        errors before trusting it.
        """
        rest_poses = np.zeros(self._dof)
        rest_poses[self._arm_slots] = seed if rest is None else rest
        quat = quaternions_from_rotations(np.asarray(rotation))[0]
        q = np.clip(
            np.asarray(seed, dtype=np.float64), self.robot.limits.lower, self.robot.limits.upper
        )
        link_i = self.robot.link_index[link]
        for _ in range(passes):
            self.robot.reset_arm(q)
            sol = pb.calculateInverseKinematics(
                self.robot.body,
                link_i,
                [float(v) for v in position],
                [float(v) for v in quat],
                lowerLimits=self._lower.tolist(),
                upperLimits=self._upper.tolist(),
                jointRanges=(self._upper - self._lower).tolist(),
                restPoses=rest_poses.tolist(),
                maxNumIterations=100,
                residualThreshold=1e-5,
                physicsClientId=self.client,
            )
            q = np.clip(
                np.array(sol)[self._arm_slots], self.robot.limits.lower, self.robot.limits.upper
            )
        p, r = self.forward(q, link)
        err_p = float(np.linalg.norm(p - position))
        cos = (np.trace(r.T @ np.asarray(rotation)) - 1.0) / 2.0
        return q, err_p, float(np.arccos(np.clip(cos, -1.0, 1.0)))


def look_at_rotation(eye: np.ndarray, target: np.ndarray, down_hint=(0.0, 0.0, -1.0)) -> np.ndarray:
    """Optical-frame rotation (+x right, +y down, +z forward) at ``eye`` looking at ``target``."""
    z = np.asarray(target, dtype=np.float64) - np.asarray(eye, dtype=np.float64)
    z /= np.linalg.norm(z)
    y = np.asarray(down_hint, dtype=np.float64) - np.dot(down_hint, z) * z
    if np.linalg.norm(y) < 1e-6:
        y = np.array([1.0, 0.0, 0.0]) - z[0] * z
    y /= np.linalg.norm(y)
    x = np.cross(y, z)
    return np.stack([x, y, z], axis=1)
