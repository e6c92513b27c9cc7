"""``graspd demo``: start the three services, clear a tray, print the summary, stop them."""

from __future__ import annotations

import argparse
from contextlib import ExitStack
from pathlib import Path

import numpy as np

from graspd.cli.bench import (
    add_round_options,
    clutter_config,
    print_summary,
    run_clutter,
    write_chart,
)
from graspd.cli.output import Progress
from graspd.cli.services import start_local_services


def register(sub: argparse._SubParsersAction, hooks: dict) -> None:
    demo = sub.add_parser(
        "demo", help="start the three services, clear a tray (one active round), stop them"
    )
    demo.add_argument("--scenario", choices=("passive", "active"), default="active")
    demo.add_argument("--rounds", type=int, default=1)
    demo.add_argument("--seed", type=int, default=0)
    add_round_options(demo)
    demo.add_argument("--out", default="runs/demo", help="results, summary, PNGs and logs")
    demo.set_defaults(fn=cmd_demo)


def scene_png(runner, path: Path) -> Path | None:
    """The first capture's cloud with the grasps the round executed (green held, red not)."""
    from graspd.clutter import read_results
    from graspd.grasps import GraspSet
    from graspd.render import render_grasps_png
    from graspd.schema.wire import decode_point_cloud, vectors_from

    cap = runner.first_capture
    if cap is None:
        return None
    points = decode_point_cloud(cap.cloud.cloud)["points"]
    done = [
        a
        for a in read_results(runner.results_path)
        if a["type"] == "attempt" and a.get("grasp") and a["scenario"] == runner.config.scenario
    ]
    grasps = GraspSet(
        positions=np.array([a["grasp"]["position"] for a in done]).reshape(-1, 3),
        quaternions=np.array([[a["grasp"]["quaternion"][k] for k in "xyzw"] for a in done]).reshape(
            -1, 4
        ),
        widths_m=np.array([a["grasp"]["width_m"] for a in done]),
        scores=np.array([a["grasp"]["score"] for a in done]),
        sample_points=np.zeros((len(done), 3)),
    )
    eyes = vectors_from(v.position for v in cap.cloud.viewpoints)
    colors = ["#2ecc40" if a["outcome"] == "success" else "#ff4136" for a in done]
    return render_grasps_png(
        path,
        points,
        grasps,
        eye=eyes[0] if len(eyes) else None,
        top=len(done),
        outer_diameter_m=0.09,
        title=f"executed grasps: {len(done)} (green held, red not)",
        colors=colors,
    )


def cmd_demo(args: argparse.Namespace) -> int:
    """Start the three services, run clutter-removal round(s), print the summary, stop."""
    from graspd.clutter import summary_png

    out = Path(args.out)
    # A demo starts afresh (bench clutter is the resumable one): drop an earlier demo's records.
    for old in ("results.jsonl", "robot_session.json", "summary.json", "manifest.json"):
        (out / old).unlink(missing_ok=True)
    logs = out / "logs"
    logs.mkdir(parents=True, exist_ok=True)
    print(f"starting the detection, planner and robot services on 127.0.0.1 (logs in {logs})")
    with ExitStack() as stack:
        addr = start_local_services(stack, logs)
        print("  " + ", ".join(f"{k} {v}" for k, v in addr.items()))
        print(f"running {args.rounds} {args.scenario} round(s), seed {args.seed}")
        summary, runner = run_clutter(
            clutter_config(args, **addr), Progress(args.rounds, f"{args.scenario} rounds")
        )
        try:
            png = scene_png(runner, out / "scene.png")
        except ImportError:
            png = None
    chart = write_chart(summary, out / "summary.png", summary_png)
    print_summary(summary)
    print(f"results: {out / 'results.jsonl'}" + (f"; chart: {chart}" if chart else ""))
    if png is not None:
        print(f"scene with the executed grasps: {png}")
    return 0
