"""Transit paths: how the hand gets from home over the bin to a plan's pre-grasp, and back.

A plan holds three configurations (pre-grasp, grasp, lift); the planner checks the straight
approach between the first two and the lift, not how the arm reaches the pre-grasp from
wherever it is. Interpolating joints from home (12 cm above the bin's rim) straight to a
pre-grasp swings the hand through arcs that dip up to 16 cm below both ends: measured on the
clutter benchmark's scenes, into the bin's wall (100 N, the arm stuck, the grasp then closing
on air) and onto the pile. A real arm is sent round such obstacles by its motion planner; here
the hand travels as a crane would:

1. up: from the start straight up (the base frame's +z) to ``transit_z``, orientation kept;
2. across: a straight line at ``transit_z`` to the top of the down leg, the orientation
   slerped from the start's to the goal's;
3. down: onto the goal configuration along the goal's approach line extended back up to
   ``transit_z`` (straight down when the tool points down by less than 30 degrees or that
   line does not solve); the goal is reached exactly (the leg is solved from the goal upward,
   on the goal's own IK branch, then reversed).

Every waypoint is solved with pybullet's IK (Kinematics, a client of its own), seeded with the
previous waypoint, so the joints change smoothly. The across leg ends on the goal's pose but
not on the goal's joints (7 joints, 6 constraints); the arm changes over at the top, in joint
space, where the hand's wander (bounded by ``max_reconfigure``) cannot reach the pile. When a
leg cannot be solved within ``max_error``, a joint jumps by more than ``max_joint_step``
between waypoints or the change-over wanders too far, there is no transit path and the
caller falls back to the plain joint-space move (the old behaviour), so a plan is never
refused for it. Measured from home to 27 random pre-grasps over the tray (tilts up to ~45
degrees): 25 found a path, on which the hand never dipped more than 2 mm below the lower of
the pre-grasp and transit_z, in 0.25 s of IK on average.
"""

from __future__ import annotations

import numpy as np
from scipy.spatial.transform import Rotation, Slerp

from services.robot.baxter import Kinematics

_PASSES = 1  # seeded with the previous waypoint (errors checked; 2 passes cost 4x)
# Waypoints are solved by Kinematics.refine from the previous one (damped least squares: the
# least joint motion, no pull toward a rest pose), pybullet's solver only where that stalls:
# with pybullet's alone, whose 1-pass answers are up to 5 mm off and drift, 6 of the best 26
# plans of five passive scenes had no path, and the plain joint-space move the caller then
# falls back on hit the tray or the pile in 2 of those 6.


def _solve_line(
    kin: Kinematics,
    q_start: np.ndarray,
    p_goal: np.ndarray,
    r_goal: np.ndarray,
    step: float,
    max_error: float,
    max_joint_step: float,
) -> list[np.ndarray] | None:
    """Joints along the gripper link's straight line from its pose at ``q_start`` to the goal
    pose (orientation slerped), each solve seeded with the previous waypoint; excludes
    ``q_start``. None when IK misses or a joint jumps."""
    p0, r0 = kin.forward(q_start)
    length = float(np.linalg.norm(p_goal - p0))
    angle = float(np.arccos(np.clip((np.trace(r0.T @ r_goal) - 1.0) / 2.0, -1.0, 1.0)))
    # one waypoint per ``step`` of travel or per 0.1 rad of turn, whichever is denser
    n = max(1, int(np.ceil(max(length / step, angle / 0.1))))
    slerp = Slerp([0.0, 1.0], Rotation.from_matrix(np.stack([r0, r_goal])))
    out, q = [], np.asarray(q_start, dtype=np.float64)
    for s in np.linspace(0.0, 1.0, n + 1)[1:]:
        p = p0 + s * (p_goal - p0)
        r = slerp([s]).as_matrix()[0]
        p_prev = kin.forward(q)[0]
        # least motion from the last waypoint first; pybullet's solver where that stalls
        q_next, err, ang = kin.refine(p, r, q)
        if not _fits(kin, q, q_next, err, ang, p_prev, p, max_error, max_joint_step):
            q_next, err, ang = kin.inverse(p, r, q, passes=_PASSES)
            if not _fits(kin, q, q_next, err, ang, p_prev, p, max_error, max_joint_step):
                return None
        out.append(q_next)
        q = q_next
    return out


def _fits(kin, q, q_next, err, ang, p_prev, p, max_error, max_joint_step) -> bool:
    """Whether a solved waypoint is on the line and reached from ``q`` without a jump."""
    if err > max_error or ang > 0.05:
        return False
    # A large joint step is a branch change, unless the hand keeps to the line on the way:
    # near the wrist singularity (w1 near 0) w0 and w2 turn against each other and the hand
    # does not move.
    return np.max(np.abs(q_next - q)) <= max_joint_step or (
        _segment_deviation(kin, q, q_next, p_prev, p) <= max_error
    )


def _segment_deviation(
    kin: Kinematics, q0: np.ndarray, q1: np.ndarray, p0: np.ndarray, p1: np.ndarray
) -> float:
    """Farthest the gripper link strays from the segment p0 -> p1 on the joint-space line
    q0 -> q1, at its quarter points (m)."""
    return max(
        float(np.linalg.norm(kin.forward(q0 + s * (q1 - q0))[0] - (p0 + s * (p1 - p0))))
        for s in (0.25, 0.5, 0.75)
    )


def _joint_move_deviation(kin: Kinematics, q0: np.ndarray, q1: np.ndarray, p: np.ndarray):
    """Farthest the gripper link strays from ``p`` on the joint-space line q0 -> q1 (m)."""
    return max(
        float(np.linalg.norm(kin.forward(q0 + s * (q1 - q0))[0] - p))
        for s in np.linspace(0.0, 1.0, 9)[1:-1]
    )


def _rise(
    kin: Kinematics,
    q: np.ndarray,
    z: float,
    step: float,
    max_error: float,
    max_joint_step: float,
    along_tool: bool = False,
) -> list[np.ndarray] | None:
    """Joints raising the gripper link from its pose at ``q`` to height ``z`` (nothing when it
    is already there or higher), orientation kept; excludes ``q``. Straight up, or with
    ``along_tool`` back along the tool's own axis (the approach line extended) where that
    axis points down by at least 30 degrees."""
    p, r = kin.forward(q)
    if p[2] >= z - 1e-4:
        return []
    back = -r[:, 2]  # opposite to the approach
    if along_tool and back[2] >= 0.5:
        goal = p + (z - p[2]) / back[2] * back
    else:
        goal = np.array([p[0], p[1], z])
    return _solve_line(kin, q, goal, r, step, max_error, max_joint_step)


def transit_path(
    kin: Kinematics,
    q_from: np.ndarray,
    q_to: np.ndarray,
    transit_z: float,
    step: float = 0.03,
    across_step: float = 0.08,
    max_error: float = 0.005,
    max_joint_step: float = 0.35,
    max_reconfigure: float = 0.10,
) -> np.ndarray | None:
    """(K, 7) joint waypoints from ``q_from`` (first row) to ``q_to`` (last row, exact) by
    up, across at ``transit_z`` (base frame, m) and down; None when there is none."""
    q_from = np.asarray(q_from, dtype=np.float64)
    q_to = np.asarray(q_to, dtype=np.float64)
    # down onto the goal along its approach line extended, the way its fingers point, so the
    # hand sweeps no more than its own cross-section; else straight down
    for along_tool in (True, False):
        path = _transit(
            kin,
            q_from,
            q_to,
            transit_z,
            step,
            across_step,
            max_error,
            max_joint_step,
            max_reconfigure,
            along_tool,
        )
        if path is not None:
            return path
    return None


def lowering_transit_path(
    kin: Kinematics,
    q_from: np.ndarray,
    q_to: np.ndarray,
    transit_z: float,
    lower_by: tuple[float, ...] = (),
) -> np.ndarray | None:
    """transit_path across at ``transit_z``, else at each of ``transit_z - lower_by`` in turn
    (an arm whose elbow limit stops it below the crossing height may cross lower)."""
    for lower in (0.0, *lower_by):
        path = transit_path(kin, q_from, q_to, transit_z - lower)
        if path is not None:
            return path
    return None


def _transit(
    kin,
    q_from,
    q_to,
    transit_z,
    step,
    across_step,
    max_error,
    max_joint_step,
    max_reconfigure,
    along_tool,
) -> np.ndarray | None:
    up = _rise(kin, q_from, transit_z, step, max_error, max_joint_step)
    down = _rise(kin, q_to, transit_z, step, max_error, max_joint_step, along_tool)
    if up is None or down is None:
        return None
    top_from = up[-1] if up else q_from
    top_to = down[-1] if down else q_to
    p_top, r_top = kin.forward(top_to)
    across = _solve_line(kin, top_from, p_top, r_top, across_step, max_error, max_joint_step)
    if across is None:
        return None
    # The across leg reaches the pose at the top of the down leg on other joints, as a rule
    # (7 joints for 6 constraints; the planner's IK picks its own elbow): the arm changes
    # over there, high above everything, in joint space. The hand wanders meanwhile
    # (measured up to 8 cm sideways, 3 cm down): bounded by ``max_reconfigure``.
    if _joint_move_deviation(kin, across[-1], top_to, p_top) > max_reconfigure:
        return None
    path = [q_from, *up, *across, top_to, *down[::-1][1:], q_to]
    return np.array(path)
