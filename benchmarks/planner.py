"""Planner benchmark: IK accuracy and speed, and plan time on a synthetic tray scene.

    python -m benchmarks.planner [--ik-poses 10000] [--grasps 500] [--points 30000] --json

IK: --ik-poses poses from forward kinematics of uniform random joint vectors within limits
(seeded); a pose counts as solved when at least one returned solution reproduces it within
1 mm and 0.5 degrees by forward kinematics. Errors are measured on every returned solution.
The time is the median over --repeat runs of solving the first 1,000 poses (after a warm-up).

--arm panda|ur5|xarm7|kinova: that arm's IK (services/arms) against pybullet's on the same
poses, and its plan time (services/arms/planning.py) on the same tray scene placed at the
arm's tray centre, with the same JSON keys (benchmarks/arm_ik.py says how pybullet is timed).

Plan: plan_grasps for --grasps grasps on the boxes of a seeded synthetic tray scene of
--points points (services/planner/scenes.py), median over --repeat runs after a warm-up;
plan_stage_seconds are the medians of PlanResult.seconds (collision_gripper: the gripper's
approach sweep, included in collision). Wall-clock figures are the targets; the *_cpu_*
figures (process CPU time) and load_average_1min help read them on a shared machine.
"""

from __future__ import annotations

import argparse
import json
import os
import statistics
import sys
import time

import numpy as np

from graspd.schema.machine import benchmark_fields
from services.planner.ik import ArmIk, IkParams
from services.planner.kinematics import pose_errors, tool_pose
from services.planner.params import PlannerParams
from services.planner.planning import plan_grasps
from services.planner.robot_model import right_arm
from services.planner.scenes import box_grasps, tray_scene

Q_NOW = np.array([0.0, -0.55, 0.0, 0.75, 0.0, 1.26, 0.0])


def parse_args(argv: list[str] | None = None) -> argparse.Namespace:
    p = argparse.ArgumentParser(
        prog="python -m benchmarks.planner",
        description=__doc__,
        formatter_class=argparse.RawDescriptionHelpFormatter,
    )
    p.add_argument("--ik-poses", type=int, default=10_000)
    p.add_argument("--free-samples", type=int, default=IkParams().free_samples)
    p.add_argument("--grasps", type=int, default=500)
    p.add_argument("--points", type=int, default=30_000)
    p.add_argument("--boxes", type=int, default=12)
    p.add_argument("--seed", type=int, default=0)
    p.add_argument("--repeat", type=int, default=5, help="timed runs (median reported)")
    p.add_argument("--json", action="store_true", help="print one JSON object")
    p.add_argument(
        "--arm",
        default="baxter",
        choices=("baxter", "panda", "ur5", "xarm7", "kinova"),
        help="baxter: the planner's IK and plan time; another arm: its IK (services/arms) "
        "against pybullet's (benchmarks/arm_ik.py)",
    )
    p.add_argument(
        "--pybullet-poses", type=int, default=300, help="with --arm: poses pybullet solves"
    )
    return p.parse_args(argv)


def _median_seconds(fn, repeat: int) -> tuple[float, list[float], float, list]:
    """Median wall-clock seconds over ``repeat`` runs after a warm-up, the runs, the median
    process CPU seconds (less sensitive to other jobs on a shared machine) and the results."""
    fn()  # warm-up
    runs, cpu, results = [], [], []
    for _ in range(max(1, repeat)):
        t, c = time.perf_counter(), time.process_time()
        results.append(fn())
        runs.append(time.perf_counter() - t)
        cpu.append(time.process_time() - c)
    return statistics.median(runs), runs, statistics.median(cpu), results


def main(argv: list[str] | None = None) -> int:
    args = parse_args(argv)
    if args.arm != "baxter":
        from benchmarks.arm_ik import arm_benchmark, plan_benchmark

        out = {
            **arm_benchmark(args.arm, args.ik_poses, args.pybullet_poses, args.repeat, args.seed),
            **plan_benchmark(
                args.arm, args.grasps, args.points, args.boxes, args.seed, args.repeat
            ),
            **benchmark_fields(),
            "load_average_1min": os.getloadavg()[0] if hasattr(os, "getloadavg") else None,
        }
        _print(out, args.json)
        return 0
    arm = right_arm()
    rng = np.random.default_rng(args.seed)
    q = rng.uniform(arm.lower, arm.upper, (args.ik_poses, 7))
    r, p = tool_pose(arm, q)
    ik = ArmIk(arm, IkParams(free_samples=args.free_samples))
    sol = ik.solve(r, p)
    r_fk, p_fk = tool_pose(arm, sol.q)
    pos_err, rot_err = pose_errors(r_fk, p_fk, r[sol.pose_index], p[sol.pose_index])
    good = (pos_err <= 1e-3) & (rot_err <= np.deg2rad(0.5)) & arm.within_limits(sol.q)
    solved = np.bincount(sol.pose_index[good], minlength=args.ik_poses) > 0
    n_time = min(1000, args.ik_poses)
    ik_s, ik_runs, ik_cpu, _ = _median_seconds(
        lambda: ik.solve(r[:n_time], p[:n_time]), args.repeat
    )

    scene = tray_scene(args.points, args.boxes, seed=args.seed)
    grasps = box_grasps(scene, args.grasps, seed=args.seed + 1)
    params = PlannerParams()
    result = plan_grasps(grasps, scene.points, Q_NOW, params)
    plan_s, plan_runs, plan_cpu, runs = _median_seconds(
        lambda: plan_grasps(grasps, scene.points, Q_NOW, params), args.repeat
    )
    stages = {k: statistics.median(run.seconds[k] for run in runs) for k in runs[0].seconds}
    out = {
        "ik_poses": args.ik_poses,
        "ik_free_samples": args.free_samples,
        "ik_success_rate": float(solved.mean()),
        "ik_max_position_error_m": float(pos_err.max()) if len(pos_err) else None,
        "ik_max_rotation_error_rad": float(rot_err.max()) if len(rot_err) else None,
        "ik_solutions_per_pose_median": float(np.median(sol.counts())),
        "ik_seconds_per_1000_poses": ik_s * 1000.0 / n_time,
        "ik_runs_s": ik_runs,
        "ik_cpu_seconds_per_1000_poses": ik_cpu * 1000.0 / n_time,
        "plan_grasps": args.grasps,
        "plan_cloud_points": len(scene.points),
        "plan_seconds": plan_s,
        "plan_runs_s": plan_runs,
        "plan_cpu_seconds": plan_cpu,
        "plan_stage_seconds": stages,
        "plans": len(result.plans),
        "pruned": result.pruned,
        **benchmark_fields(),
        # other jobs on a shared machine slow every figure above; this says how busy it was
        "load_average_1min": os.getloadavg()[0] if hasattr(os, "getloadavg") else None,
    }
    _print(out, args.json)
    return 0


def _print(out: dict, as_json: bool) -> None:
    if as_json:
        print(json.dumps(out))
    else:
        for k, v in out.items():
            print(f"{k}: {v}")


if __name__ == "__main__":
    sys.exit(main())
