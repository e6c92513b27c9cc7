"""IK of any arm against pybullet's, for ``python -m benchmarks.planner --arm NAME``.

Poses: forward kinematics of --ik-poses uniform random joint vectors within limits (seeded), as
TCP poses. A pose counts as solved when at least one returned solution reproduces it within
1 mm and 0.5 degrees and lies within the limits; errors are measured on every returned
solution. Time: the median over --repeat runs of solving the first 1,000 poses (after a
warm-up), reported per 1,000 poses.

pybullet (calculateInverseKinematics on the same URDF, the same poses, the first
--pybullet-poses of them): per call with its defaults, from the home pose, and what that call
solves; and per solved pose when each pose is retried from the solver's seed grid (reset to a
seed, call with 100 iterations) until a solution meets the same tolerances, up to 16 tries, as
a user wanting an answer would have to. Both ratios are reported.

Arms: the presets (panda, ur5; baxter is ``benchmarks.planner`` without --arm) and, for the
numerical IK on arms without a closed form, xarm7 and kinova.
"""

from __future__ import annotations

import statistics
import tempfile
import time
from pathlib import Path

import numpy as np

from benchmarks.timing import median_seconds
from services.arms.description import ArmDescription, load_description, preset, share

# Arms without a preset, for the numerical IK: (URDF under robots/, base, tool, the TCP's
# offset along the tool link's z: xArm's flange carries no gripper, so one of xArm's own
# gripper's length; Kinova's end-effector link is already between its fingers).
OTHER_ARMS = {
    "xarm7": ("xarm_description/urdf/xarm7.urdf", "link_base", "link_eef", 0.17),
    "kinova": (
        "kinova_description/robots/kinova.urdf",
        "j2s6s200_link_base",
        "j2s6s200_end_effector",
        0.0,
    ),
}
ARMS = ("panda", "ur5", *OTHER_ARMS)


def description(name: str) -> ArmDescription:
    """A preset, or an arm of example-robot-data described as a user would (numerical IK)."""
    if name not in OTHER_ARMS:
        return preset(name)
    from services.arms.urdf_chain import load_chain

    urdf, base, tool, tcp = OTHER_ARMS[name]
    path = share() / "robots" / urdf
    chain = load_chain(path, base, tool)
    home = np.clip(np.zeros(chain.dof), chain.lower, chain.upper).tolist()
    spec = {
        "name": name,
        "urdf": str(path),
        "base_link": base,
        "tool_link": tool,
        "home": home,
        "tcp": [0.0, 0.0, tcp],
    }
    return load_description(spec)


def _pose_errors(d: ArmDescription, q: np.ndarray, poses: np.ndarray):
    f = d.tcp_poses(q)
    pos = np.linalg.norm(f[:, :3, 3] - poses[:, :3, 3], axis=1)
    tr = np.einsum("nij,nij->n", f[:, :3, :3], poses[:, :3, :3])
    return pos, np.arccos(np.clip((tr - 1) / 2, -1, 1))


def _pybullet(d: ArmDescription, poses: np.ndarray, tries: int = 16) -> dict:
    import pybullet as pb

    from services.arms.numeric_ik import seed_grid
    from services.common.native_output import quiet_stdout
    from services.common.robot_data import with_absolute_mesh_paths

    chain = d.chain
    with tempfile.TemporaryDirectory() as tmp:
        text = with_absolute_mesh_paths(Path(d.urdf).read_text())
        path = Path(tmp) / "arm.urdf"
        path.write_text(text)
        cid = pb.connect(pb.DIRECT)
        try:
            with quiet_stdout():
                robot = pb.loadURDF(str(path), useFixedBase=True, physicsClientId=cid)
            index, links = {}, {}
            for i in range(pb.getNumJoints(robot, physicsClientId=cid)):
                info = pb.getJointInfo(robot, i, physicsClientId=cid)
                index[info[1].decode()] = i
                links[info[12].decode()] = i
            movable = [
                i
                for i in range(pb.getNumJoints(robot, physicsClientId=cid))
                if pb.getJointInfo(robot, i, physicsClientId=cid)[2] != pb.JOINT_FIXED
            ]
            ours = [movable.index(index[j.name]) for j in chain.joints]
            from scipy.spatial.transform import Rotation

            tool = poses @ np.linalg.inv(d.tcp)
            if d.base_link in links:  # the chain starts below the URDF's root: targets in world
                state = pb.getLinkState(
                    robot, links[d.base_link], computeForwardKinematics=True, physicsClientId=cid
                )
                world_base = np.eye(4)
                world_base[:3, :3] = Rotation.from_quat(state[5]).as_matrix()
                world_base[:3, 3] = state[4]
                tool = world_base @ tool
            quats = Rotation.from_matrix(tool[:, :3, :3]).as_quat()
            tip = links[d.tool_link]

            def reset(q):
                for j, v in zip(chain.joints, q, strict=True):
                    pb.resetJointState(robot, index[j.name], float(v), physicsClientId=cid)

            def call(i, **kw):
                out = pb.calculateInverseKinematics(
                    robot,
                    tip,
                    tool[i, :3, 3].tolist(),
                    quats[i].tolist(),
                    physicsClientId=cid,
                    **kw,
                )
                return np.array(out)[ours]

            def good(q, i):
                pos, rot = _pose_errors(d, q[None], poses[i : i + 1])
                inside = np.all((q >= chain.lower - 1e-9) & (q <= chain.upper + 1e-9))
                return bool(pos[0] <= 1e-3 and rot[0] <= np.radians(0.5) and inside)

            n = len(poses)
            t = time.perf_counter()
            results = []
            for i in range(n):
                reset(d.home)
                results.append(call(i))
            per_call = (time.perf_counter() - t) / n
            solved_once = sum(good(q, i) for i, q in enumerate(results))
            seeds = seed_grid(chain, tries)
            t = time.perf_counter()
            solved = 0
            for i in range(n):
                for s in seeds:
                    reset(s)
                    if good(call(i, maxNumIterations=100, residualThreshold=1e-6), i):
                        solved += 1
                        break
            retried = time.perf_counter() - t
        finally:
            pb.disconnect(cid)
    return {
        "pybullet_poses": n,
        "pybullet_seconds_per_call": per_call,
        "pybullet_one_call_success_rate": solved_once / n,
        "pybullet_retried_success_rate": solved / n,
        "pybullet_seconds_per_solved_pose_retried": retried / max(solved, 1),
    }


def arm_benchmark(name: str, poses_count: int, pybullet_poses: int, repeat: int, seed: int) -> dict:
    d = description(name)
    chain = d.chain
    rng = np.random.default_rng(seed)
    q = rng.uniform(chain.lower, chain.upper, (poses_count, chain.dof))
    poses = d.tcp_poses(q)
    t = time.perf_counter()
    sol, valid = d.solve(poses)
    solve_all_s = time.perf_counter() - t
    flat = sol[valid]
    target = np.repeat(poses, valid.sum(axis=1), axis=0)
    pos, rot = _pose_errors(d, flat, target)
    good = (pos <= 1e-3) & (rot <= np.radians(0.5))
    solved = np.zeros(len(poses), dtype=bool)
    solved[np.repeat(np.arange(len(poses)), valid.sum(axis=1))[good]] = True
    n_time = min(1000, poses_count)
    ik_s, runs = median_seconds(lambda: d.solve(poses[:n_time]), repeat)
    out = {
        "arm": name,
        "ik": d.ik,
        "ik_poses": poses_count,
        "ik_success_rate": float(solved.mean()),
        "ik_max_position_error_m": float(pos.max()) if len(pos) else None,
        "ik_max_rotation_error_rad": float(rot.max()) if len(rot) else None,
        "ik_solutions_per_pose_median": float(np.median(valid.sum(axis=1))),
        "ik_seconds_per_1000_poses": ik_s * 1000.0 / n_time,
        "ik_runs_s": runs,
        "ik_all_poses_s": solve_all_s,
    }
    pyb = _pybullet(d, poses[:pybullet_poses])
    per_pose = ik_s / n_time
    out.update(pyb)
    out["speedup_vs_pybullet_call"] = pyb["pybullet_seconds_per_call"] / per_pose
    out["speedup_vs_pybullet_solved_pose"] = (
        pyb["pybullet_seconds_per_solved_pose_retried"] / per_pose
    )
    return out


def plan_benchmark(name: str, grasps: int, points: int, boxes: int, seed: int, repeat: int) -> dict:
    """Plan time of services/arms/planning.py: ``grasps`` grasps on the boxes of a seeded tray
    scene of ``points`` points placed at the arm's tray centre, from its home pose."""
    from services.arms.planning import ArmPlanner
    from services.planner.params import PlannerParams, SceneParams
    from services.planner.scenes import box_grasps, tray_scene

    d = description(name)
    cx, cy, z = d.tray_center
    scene = SceneParams(table_top_z=z, tray_centre_xy=(cx, cy), table_x=(cx - 0.4, cx + 0.4))
    s = tray_scene(points, boxes, seed=seed, scene=scene)
    batch = box_grasps(s, grasps, seed=seed + 1)
    planner = ArmPlanner(d)
    params = PlannerParams()
    q = np.array(d.home)
    results = []

    def run():
        results.append(planner.plan(batch, s.points, q, params))

    plan_s, runs = median_seconds(run, repeat)
    stages = {k: statistics.median(r.seconds[k] for r in results) for k in results[0].seconds}
    last = results[-1]
    return {
        "plan_grasps": grasps,
        "plan_cloud_points": len(s.points),
        "plan_seconds": plan_s,
        "plan_runs_s": runs,
        "plan_stage_seconds": stages,
        "plans": len(last.plans),
        "pruned": last.pruned,
    }
