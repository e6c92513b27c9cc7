"""The same plans on the same pours under two or more robot physics settings, executed pairwise.

    python -m benchmarks.physics_pairs --seeds 200-219 --execute 3 --pad-frictions 1.0,1.4 \
        --out runs/physics_pairs.jsonl

Why: a whole clutter run diverges after the first attempt whose outcome differs, so two runs
with different physics compare different scenes from then on, and their figures differ by
several points for that alone (docs/clutter.md, "How sure the figures are"). Here every plan is
executed once per setting, each time on the scene poured again from its seed, so a difference
is the physics' alone. In process, no services: per seed the robot simulation pours 3-10 test
objects (the count and the objects drawn from the seed: trays at every stage of a round, not
only full ones), captures them with the passive sensors, the detector and the planner find
plans as the clutter runner asks for them on a first attempt, and the best --execute plans are
run under each --pad-frictions value. One JSON line per plan, the file rewritten atomically
as each seed finishes (a seed already in --out is skipped, so an interrupted run resumes); the
totals are printed.
"""

from __future__ import annotations

import argparse
import json
from dataclasses import replace
from pathlib import Path

import numpy as np

from benchmarks.planner_variants import first_attempt_grasps
from graspd.clutter import ClutterConfig
from graspd.schema.files import write_atomic
from services.common.objects import TEST_OBJECTS
from services.detection.detector import Detector
from services.planner.params import PlannerParams
from services.planner.planning import plan_grasps
from services.robot.settings import PhysicsSettings, SimSettings
from services.robot.sim import GraspPlan, RobotSim


def parse_args(argv: list[str] | None = None) -> argparse.Namespace:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--seeds", default="200-219", help="first-last, inclusive")
    p.add_argument("--execute", type=int, default=3, help="best plans executed per pour")
    p.add_argument("--pad-frictions", default="1.0,1.4", help="comma-separated, the first is B")
    p.add_argument("--out", required=True, help="JSON lines, rewritten per seed (resumes)")
    args = p.parse_args(argv)
    try:
        first, last = (int(x) for x in args.seeds.split("-"))
        frictions = [float(x) for x in args.pad_frictions.split(",")]
    except ValueError as exc:
        p.error(f"--seeds FIRST-LAST and --pad-frictions F,F,...: {exc}")
    if not 0 <= first <= last:
        p.error(f"--seeds: need 0 <= first <= last, got {args.seeds}")
    if len(frictions) < 2 or not all(0 < f <= 10 for f in frictions):
        p.error("--pad-frictions: need two or more values in (0, 10]")
    args.seed_range, args.frictions = range(first, last + 1), frictions
    return args


def scene_objects(seed: int) -> list[str]:
    """3-10 test objects drawn from the seed."""
    rng = np.random.default_rng([seed, 7])
    names = list(TEST_OBJECTS)
    return [names[i] for i in rng.choice(len(names), 3 + seed % 8, replace=False)]


def main(argv: list[str] | None = None) -> int:
    args = parse_args(argv)
    out = Path(args.out)
    rows = [json.loads(line) for line in out.read_text().splitlines()] if out.is_file() else []
    done = {r["seed"] for r in rows}
    cfg = ClutterConfig()
    planner = replace(PlannerParams(), min_width=cfg.min_aperture_m, max_width=cfg.max_aperture_m)
    detector = Detector()
    detector.load()
    sims = [
        RobotSim(SimSettings(physics=PhysicsSettings(finger_lateral_friction=f)))
        for f in args.frictions
    ]
    try:
        for seed in args.seed_range:
            if seed in done:
                continue
            names = scene_objects(seed)
            first = sims[0]
            cap, batch = first_attempt_grasps(first, detector, seed, names)
            plans = plan_grasps(batch, cap.points, first.state().joint_positions, planner).plans
            new = []
            for k, plan in enumerate(plans[: args.execute]):
                row = {"seed": seed, "objects": len(names), "plan": k, "width_m": plan.width}
                for f, sim in zip(args.frictions, sims, strict=True):
                    sim.reset_scene(seed, object_names=names)
                    o = sim.execute_plan(GraspPlan(plan.pregrasp, plan.grasp, plan.lift))
                    row[f"pad_friction_{f:g}"] = {
                        "success": bool(o.success),
                        "cause": o.cause,
                        "object": o.grasped_object_name or None,
                        "collided_with": o.collision_with,
                    }
                new.append(row)
            rows += new
            write_atomic(out, "".join(json.dumps(r) + "\n" for r in rows))
            print(f"seed {seed}: {len(new)} plans", flush=True)
    finally:
        for sim in sims:
            sim.close()
    keys = [f"pad_friction_{f:g}" for f in args.frictions]
    totals = {
        "plans": len(rows),
        "held": {k: sum(r[k]["success"] for r in rows) for k in keys},
        "outcomes_differ": sum(len({r[k]["cause"] for k in keys}) > 1 for r in rows),
    }
    print(json.dumps(totals))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
