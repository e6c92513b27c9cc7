"""Planner variants on simulated tray scenes: how many plans each leaves, and whether its best
plan holds the object in physics.

    python -m benchmarks.planner_variants [--seeds 0,1,2] [--objects a,b,c] [--execute 1] --json

In process, no services: the robot simulation pours a scene (ten objects drawn by the seed, or
--objects), captures it with the passive sensors, the detector finds grasps as the clutter
runner asks for them on a first attempt (graspd.clutter.ClutterConfig: its hand, apertures,
sampling, min_score and max_grasps), and every variant plans the same grasps on the same cloud
with the runner's width range. With --execute K the best K plans of each variant are
executed, each on the scene poured again from its seed.
Variants (PlannerParams): default; floor_points_kept (the tray's own points kept as
obstacles); fixed_pads (pads at the closing region's middle); paper_2cm_cubes (the paper's
obstacle cubes instead of the default 1 cm); open_fingers_only (the closing fingers not
checked against the table and tray: seeds 20-31, execute 2, 155 plans and 18 of 24 held,
against 153 and the same 18 of 24); no_taper (the taper check off: seeds 20-51, execute 2,
539 plans and 48 of 64 held, against 432 and 49 of 63 with it); score_2 ... score_20 (the
utility's score weight, default 5, at 2, 10 or 20; score_0 without it: seeds 20-51, execute
2, 44 of 62 held without the term, 47, 50, 49 and 48 of 62 at 2, 5, 10 and 20).
"""

from __future__ import annotations

import argparse
import json
import sys
from dataclasses import replace

from graspd.clutter import ClutterConfig
from services.detection.cloud import ViewCloud
from services.detection.detector import Detector, DetectRequest
from services.detection.hand import HandGeometry
from services.detection.params import CandidateParams
from services.detection.wire import _HAND_FIELDS as HAND_FIELDS
from services.planner.inputs import GraspBatch
from services.planner.params import PlannerParams, SceneParams, UtilityWeights
from services.planner.planning import plan_grasps
from services.robot.sim import GraspPlan, RobotSim

VARIANTS = {
    "default": PlannerParams(),
    "floor_points_kept": PlannerParams(scene=SceneParams(surface_points_band=0.0)),
    "fixed_pads": PlannerParams(fit_pads=False),
    "paper_2cm_cubes": PlannerParams(voxel_size=0.02),
    "open_fingers_only": PlannerParams(check_closing=False),
    "no_taper": PlannerParams(check_taper=False),
    "score_0": PlannerParams(utility=UtilityWeights(score=0.0)),
    "score_2": PlannerParams(utility=UtilityWeights(score=2.0)),
    "score_10": PlannerParams(utility=UtilityWeights(score=10.0)),
    "score_20": PlannerParams(utility=UtilityWeights(score=20.0)),
    "lever_25": PlannerParams(utility=UtilityWeights(lever_arm=25.0)),
    "lever_50": PlannerParams(utility=UtilityWeights(lever_arm=50.0)),
    "lever_100": PlannerParams(utility=UtilityWeights(lever_arm=100.0)),
}


def parse_args(argv: list[str] | None = None) -> argparse.Namespace:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--seeds", default="0,1,2")
    p.add_argument("--objects", default=None, help="comma-separated names (default: drawn)")
    p.add_argument("--variants", default=",".join(VARIANTS))
    p.add_argument("--execute", type=int, default=0, help="best plans to execute per variant")
    p.add_argument("--json", action="store_true")
    return p.parse_args(argv)


def runner_hand() -> HandGeometry:
    """The runner's hand (its proto field names) as the detection service decodes it."""
    return HandGeometry(**{HAND_FIELDS[name]: v for name, v in ClutterConfig().hand})


def first_attempt_grasps(sim: RobotSim, detector: Detector, seed: int, names) -> tuple:
    """(capture, GraspBatch): the scene poured from ``seed`` (``names``, or ten drawn),
    captured by the passive sensors, and the grasps the detector gives the clutter runner's
    first attempt on it (its hand, apertures, sampling, min_score and max_grasps)."""
    cfg = ClutterConfig()
    params = CandidateParams(
        num_samples=cfg.num_samples,
        min_aperture=cfg.min_aperture_m,
        max_aperture=cfg.max_aperture_m,
        sample_above_plane=cfg.above_plane_after(0),
        seed=seed,
    )
    sim.reset_scene(seed, object_names=names)
    cap = sim.capture("passive")
    cloud = ViewCloud.create(cap.points, viewpoints=cap.viewpoints, camera_index=cap.camera_index)
    g = detector.detect(
        DetectRequest(
            cloud=cloud,
            hand=runner_hand(),
            params=params,
            min_score=cfg.min_score,
            max_grasps=cfg.max_grasps,
        )
    ).grasps
    return cap, GraspBatch(g.positions, g.rotations, g.widths, g.scores)


def main(argv: list[str] | None = None) -> int:
    args = parse_args(argv)
    names = args.objects.split(",") if args.objects else None
    variants = args.variants.split(",")
    unknown = [v for v in variants if v not in VARIANTS]
    if unknown:
        print(f"unknown variants {unknown}; known: {list(VARIANTS)}", file=sys.stderr)
        return 2
    cfg = ClutterConfig()
    detector = Detector()
    detector.load()
    rows = []
    with RobotSim() as sim:
        for seed in map(int, args.seeds.split(",")):
            cap, batch = first_attempt_grasps(sim, detector, seed, names)
            q = sim.state().joint_positions
            for name in variants:
                variant = replace(
                    VARIANTS[name], min_width=cfg.min_aperture_m, max_width=cfg.max_aperture_m
                )
                result = plan_grasps(batch, cap.points, q, variant)
                outcomes, grasped = [], []
                for plan in result.plans[: args.execute]:
                    sim.reset_scene(seed, object_names=names)
                    out = sim.execute_plan(GraspPlan(plan.pregrasp, plan.grasp, plan.lift))
                    outcomes.append(out.cause if not out.success else "success")
                    grasped.append(out.grasped_object_name or None)
                row = {
                    "seed": seed,
                    "variant": name,
                    "grasps": len(batch.widths),
                    "plans": len(result.plans),
                    "pruned": result.pruned,
                    "executed": outcomes,
                    "objects": grasped,
                    "plan_seconds": round(result.seconds["total"], 3),
                }
                rows.append(row)
                if not args.json:
                    print(json.dumps(row), flush=True)
            sim.reset_scene(seed, object_names=names)
    totals = {
        v: {
            "plans": sum(r["plans"] for r in rows if r["variant"] == v),
            "executed": sum(len(r["executed"]) for r in rows if r["variant"] == v),
            "successes": sum(r["executed"].count("success") for r in rows if r["variant"] == v),
        }
        for v in variants
    }
    if args.json:
        print(json.dumps({"scenes": rows, "totals": totals}))
    else:
        print(json.dumps(totals))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
