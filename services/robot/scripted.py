"""Scripted top-down grasps from the simulator's true object poses (tests, benchmark, demos).

Not a planner: it reads ground truth, checks no collisions and uses pybullet's IK. The
gripper link ``right_gripper`` sits at the fingertips with z along the approach and y along
the closing direction; the pads span its z from -33.5 to +3.5 mm.
"""

from __future__ import annotations

import numpy as np

from graspd.schema.transforms import rotations_from_quaternions
from services.robot.sim import GraspPlan, RobotSim

PRE_GRASP_HEIGHT = 0.10
LIFT_HEIGHT = 0.20


def topdown_plan(
    sim: RobotSim,
    center_xy: np.ndarray,
    z: float,
    closing_xy: np.ndarray,
    width_m: float | None = None,
    max_error: float = 0.005,
) -> GraspPlan:
    """A plan putting the fingertip frame at (center_xy, z) pointing down, fingers closing
    along the horizontal ``closing_xy``; pre-grasp 10 cm above, lift 20 cm above."""
    closing = np.array([closing_xy[0], closing_xy[1], 0.0], dtype=np.float64)
    closing /= np.linalg.norm(closing)
    down = np.array([0.0, 0.0, -1.0])
    rotation = np.stack([np.cross(closing, down), closing, down], axis=1)
    joints, seed = [], None
    for dz in (PRE_GRASP_HEIGHT, 0.0, LIFT_HEIGHT):
        q, err, _ = sim.inverse_kinematics(np.array([*center_xy, z + dz]), rotation, seed)
        if err > max_error:
            raise RuntimeError(f"IK missed a top-down pose by {err * 1000:.1f} mm")
        joints.append(q)
        seed = q
    return GraspPlan(joints[0], joints[1], joints[2], width_m)


def object_footprint(sim: RobotSim, object_id: int) -> dict[str, np.ndarray | float]:
    """Horizontal principal axes and extents of an object's hulls at its current pose."""
    obj = sim.objects[object_id]
    state = {o.object_id: o for o in sim.state().objects_in_tray + sim.state().objects_out_of_tray}
    o = state[object_id]
    pts = obj.model.hull_points @ rotations_from_quaternions(o.quaternion)[0].T + o.position
    xy = pts[:, :2] - pts[:, :2].mean(axis=0)
    _, vecs = np.linalg.eigh(np.cov(xy.T))
    narrow, wide = vecs[:, 0], vecs[:, 1]
    return {
        "centre": o.position,
        "narrow_axis": narrow,
        "wide_axis": wide,
        "narrow": float(np.ptp(xy @ narrow)),
        "wide": float(np.ptp(xy @ wide)),
        "top": float(pts[:, 2].max()),
        "bottom": float(pts[:, 2].min()),
    }


def topdown_grasp_on(
    sim: RobotSim, object_id: int, offset: float = 0.0, across_wide: bool = False
) -> GraspPlan:
    """A top-down grasp on an object: fingers closing across its narrow horizontal side (or
    the wide one), the fingertips 1 cm below its centre (at most 1.2 cm above the floor's
    top), the hand shifted ``offset`` metres along the closing direction."""
    f = object_footprint(sim, object_id)
    closing = f["wide_axis"] if across_wide else f["narrow_axis"]
    centre = np.asarray(f["centre"])[:2] + offset * np.asarray(closing)
    floor = sim.settings.layout.tray_floor_top_z
    z = max(float(f["centre"][2]) - 0.01, floor + 0.012)
    return topdown_plan(sim, centre, z, closing)
