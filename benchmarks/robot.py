"""Robot simulation benchmark: seconds to pour a scene, capture it and execute one grasp.

    python -m benchmarks.robot [--seed 0] [--repeat 3] [--no-noise] --json

Each timed round: ``reset_scene(seed + round)`` (ten objects poured and settled), a passive
capture (two static sensors), an active capture (wrist sensor, 12 frames, TSDF) and one
successful grasp execution: scripted top-down grasps (from the true poses) on the objects
whose narrow side fits the gripper, highest first, each on a fresh pour of the same seed, until
one succeeds; its execution (approach, close, lift, 1 s hold, carry to the bin, release) is
the one timed, the longest path an execution takes. The failed tries are listed with their
causes (most are collisions with neighbours: a scripted grasp is not a planner). Prints one
JSON object with the median seconds per step over --repeat rounds, after a warm-up round
(which loads the object meshes). Targets on a 2-core machine: 3 s, 0.5 s, 4 s and 5 s.
"""

from __future__ import annotations

import argparse
import json
import statistics
import sys
import time

from graspd.schema.machine import benchmark_fields
from services.robot.baxter import PAD_GAP_CLOSED, PAD_GAP_OPEN
from services.robot.scripted import object_footprint, topdown_grasp_on
from services.robot.sim import RobotSim

STEPS = ("reset_and_pour", "passive_capture", "active_capture", "grasp_execution")
TARGETS_S = {
    "reset_and_pour": 3.0,
    "passive_capture": 0.5,
    "active_capture": 4.0,
    "grasp_execution": 5.0,
}


def parse_args(argv: list[str] | None = None) -> argparse.Namespace:
    p = argparse.ArgumentParser(
        prog="python -m benchmarks.robot",
        description=__doc__,
        formatter_class=argparse.RawDescriptionHelpFormatter,
    )
    p.add_argument("--seed", type=int, default=0, help="scene seed of the first round")
    p.add_argument("--repeat", type=int, default=3, help="timed rounds (median reported)")
    p.add_argument("--no-noise", action="store_true", help="captures without sensor noise")
    p.add_argument("--json", action="store_true", help="print one JSON object")
    return p.parse_args(argv)


MAX_TRIES = 6


def grasp_targets(sim: RobotSim) -> list[int]:
    """Objects in the tray whose narrow horizontal side fits between the pads, highest first."""
    fits = []
    for o in sim.state().objects_in_tray:
        f = object_footprint(sim, o.object_id)
        if PAD_GAP_CLOSED + 0.002 < f["narrow"] < PAD_GAP_OPEN - 0.004:
            fits.append((-f["top"], o.object_id))
    return [oid for _, oid in sorted(fits)]


def run_round(sim: RobotSim, seed: int, noise: bool) -> dict:
    out: dict = {"seed": seed}
    t = time.perf_counter()
    sim.reset_scene(seed)
    out["reset_and_pour"] = time.perf_counter() - t
    out["objects_in_tray"] = len(sim.state().objects_in_tray)
    t = time.perf_counter()
    passive = sim.capture("passive", noise=noise)
    out["passive_capture"] = time.perf_counter() - t
    out["passive_points"] = len(passive.points)
    t = time.perf_counter()
    active = sim.capture("active", noise=noise)
    out["active_capture"] = time.perf_counter() - t
    out["active_points"] = len(active.points)
    out["grasp_execution"] = None
    out["grasp_tries"] = []
    for target in grasp_targets(sim)[:MAX_TRIES]:
        if out["grasp_tries"]:
            sim.reset_scene(seed)  # the same scene again
        name = sim.objects[target].name
        try:
            plan = topdown_grasp_on(sim, target)
        except RuntimeError:  # IK out of reach for this object's pose
            out["grasp_tries"].append([name, "unreachable", None])
            continue
        t = time.perf_counter()
        outcome = sim.execute_plan(plan)
        seconds = time.perf_counter() - t
        cause = "success" if outcome.success else outcome.cause
        out["grasp_tries"].append([name, cause, seconds])
        if outcome.success:
            out["grasp_execution"] = seconds
            out["grasp_sim_seconds"] = outcome.sim_seconds.get("total")
            break
    return out


def main(argv: list[str] | None = None) -> int:
    args = parse_args(argv)
    noise = not args.no_noise
    t = time.perf_counter()
    sim = RobotSim()
    startup = time.perf_counter() - t
    try:
        run_round(sim, args.seed + 1000, noise)  # warm-up: meshes, hull files, caches
        rounds = [run_round(sim, args.seed + r, noise) for r in range(max(1, args.repeat))]
    finally:
        sim.close()
    seconds = {}
    for step in STEPS:
        values = [r[step] for r in rounds if r[step] is not None]
        seconds[step] = statistics.median(values) if values else None
    result = {
        "seconds": seconds,
        "targets_s": TARGETS_S,
        "startup_s": startup,
        "noise": noise,
        "rounds": rounds,
        **benchmark_fields(),
    }
    if args.json:
        print(json.dumps(result))
    else:
        for step, value in seconds.items():
            shown = "-" if value is None else f"{value:.3f} s"
            print(f"  {step:<17} {shown}  (target {TARGETS_S[step]:.1f} s)")
    return 0


if __name__ == "__main__":
    sys.exit(main())
