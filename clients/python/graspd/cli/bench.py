"""``graspd bench clutter|summarize|compare``: the paper's clutter-removal protocol against
running services, and the statistics of recorded runs."""

from __future__ import annotations

import argparse
import json
import os
from contextlib import ExitStack
from pathlib import Path

from graspd.cli.arguments import MIRROR_AVERAGE_HELP
from graspd.cli.output import Progress, add_json_argument, emit_json, note
from graspd.cli.services import (
    services_missing_message,
    start_local_services,
    unreachable,
)
from graspd.schema.errors import InvalidArgumentError


def register(sub: argparse._SubParsersAction, hooks: dict) -> None:
    bench = sub.add_parser("bench", help="benchmarks against running services").add_subparsers(
        dest="bench", required=True
    )
    clutter = bench.add_parser("clutter", help="the paper's clutter-removal protocol")
    clutter.add_argument("--scenario", choices=("passive", "active"), required=True)
    clutter.add_argument("--rounds", type=int, default=15)
    clutter.add_argument("--seed", type=int, default=0)
    clutter.add_argument(
        "--out", required=True, help="results.jsonl, manifest.json, summary.json/png (resumes)"
    )
    add_round_options(clutter)
    clutter.add_argument("--detection", default="127.0.0.1:50051")
    clutter.add_argument("--planner", default="127.0.0.1:50052")
    clutter.add_argument("--robot", default="127.0.0.1:50053")
    clutter.add_argument(
        "--start-services",
        action="store_true",
        help="start local detection, planner and robot services for this run (logs in OUT/logs)",
    )
    clutter.add_argument(
        "--record-scenes",
        action="store_true",
        help="keep each attempt's scene (cloud, grasps, plans, outcome) in OUT/scenes/, for "
        "`graspd view OUT`",
    )
    clutter.add_argument(
        "--view",
        action="store_true",
        help="show the scenes in the browser as the run goes (a viewer on 127.0.0.1)",
    )
    clutter.add_argument(
        "--view-port", type=int, default=8090, help="the --view viewer's port (0: any free one)"
    )
    add_json_argument(clutter, "the summary")
    clutter.set_defaults(fn=cmd_bench_clutter)

    pooled = bench.add_parser(
        "summarize", help="one summary of recorded clutter runs (different seeds), with intervals"
    )
    pooled.add_argument("runs", nargs="+", help="folders holding a results.jsonl each")
    add_json_argument(pooled, "the summary")
    pooled.add_argument("--png", help="also write the chart here")
    pooled.set_defaults(fn=cmd_bench_summarize)

    compare = bench.add_parser(
        "compare", help="run A minus run B on the rounds both recorded (same seeds), paired"
    )
    compare.add_argument("a", help="run A's folder (results.jsonl); DIR,DIR,... pools seeds")
    compare.add_argument("b", help="run B's folder, or folders, the same way")
    add_json_argument(compare, "the comparison")
    compare.set_defaults(fn=cmd_bench_compare)


def add_round_options(p: argparse.ArgumentParser) -> None:
    """The options of a clutter round (the demo and the benchmark share them)."""
    p.add_argument("--num-samples", type=int, default=500)
    p.add_argument("--max-attempts", type=int, default=30, help="bound on attempts per round")
    _add_retry_options(p)


def _add_retry_options(p: argparse.ArgumentParser) -> None:
    """What the runner does after a failed attempt (the demo and the benchmark share them)."""
    p.add_argument(
        "--retry-sample-factor",
        type=int,
        default=1,
        help="after an attempt with no feasible plan, sample this many times more (1: never)",
    )
    p.add_argument(
        "--avoid-failed-m",
        type=float,
        default=0.02,
        help="pass over plans this close (and within 20 degrees) to a grasp that failed in the "
        "round (0: never)",
    )
    p.add_argument(
        "--min-score",
        type=float,
        default=0.5,
        help="detect only grasps the classifier scores at least this (0-1)",
    )
    p.add_argument("--mirror-average", action="store_true", help=MIRROR_AVERAGE_HELP)
    p.add_argument(
        "--same-failure-in-a-row",
        action="store_true",
        help="end a round on the same failure on the same object 3 times in consecutive "
        "attempts (the paper's text) instead of 3 times in the round (its table; the default)",
    )
    p.add_argument(
        "--keep-poured-poses",
        action="store_true",
        help="leave objects as they land; by default the robot takes the paper's step after "
        "the pour and turns over boxes and cans that no hand from above can grasp",
    )
    p.add_argument(
        "--sample-above-plane-m",
        type=float,
        default=0.01,
        help="where --above-plane says, sample only points this far above the tray's floor",
    )
    p.add_argument(
        "--above-plane",
        choices=("auto", "always", "never", "after-no-plan"),
        default="auto",
        help="which attempts pass the floor over (auto: every attempt when active, none when "
        "passive; after-no-plan: those after an attempt without a feasible plan)",
    )


def clutter_config(args: argparse.Namespace, **addresses: str):
    from graspd.clutter import ClutterConfig

    return ClutterConfig(
        scenario=args.scenario,
        rounds=args.rounds,
        seed=args.seed,
        out=Path(args.out),
        num_samples=args.num_samples,
        retry_sample_factor=args.retry_sample_factor,
        avoid_failed_m=args.avoid_failed_m,
        sample_above_plane_m=args.sample_above_plane_m,
        above_plane=args.above_plane.replace("-", "_"),
        min_score=args.min_score,
        mirror_average=args.mirror_average,
        max_attempts=args.max_attempts,
        keep_poured_poses=args.keep_poured_poses,
        same_failure_in_a_row=args.same_failure_in_a_row,
        record_scenes=getattr(args, "record_scenes", False),
        **addresses,
    )


def print_summary(summary: dict) -> None:
    for scenario, s in summary.items():
        rate = s["grasp_success_rate"]
        clear = s["clearance_rate"]
        print(
            f"{scenario}: {s['rounds']} round(s), {s['objects']} objects, "
            f"{s['objects_removed']} removed, {s['attempts']} attempts, {s['failures']} failures; "
            f"grasp success rate {'-' if rate is None else f'{100 * rate:.0f}%'}, "
            f"cleared {'-' if clear is None else f'{100 * clear:.0f}%'}"
        )
        ci_s, ci_c = s.get("grasp_success_rate_ci95"), s.get("clearance_rate_ci95")
        if ci_s and ci_c:
            print(
                f"  95% intervals over rounds: success {100 * ci_s[0]:.0f}-{100 * ci_s[1]:.0f}%, "
                f"cleared {100 * ci_c[0]:.0f}-{100 * ci_c[1]:.0f}% (seeds {s['runner_seeds']})"
            )
        causes = ", ".join(f"{k} {v}" for k, v in s["failure_causes"].items() if v)
        if causes:
            print(f"  failures: {causes}")
        if s.get("objects_righted"):
            print(f"  turned over after the pour (paper, section V-A): {s['objects_righted']}")


def run_clutter(config, progress: Progress, on_scene=None):
    """Play the configured rounds, reporting on standard error; the summary."""
    from graspd.clutter import ClutterRunner

    runner = ClutterRunner(
        config, report=progress.say, on_round=lambda line: progress.step(), on_scene=on_scene
    )
    try:
        return runner.run(), runner
    finally:
        runner.close()
        progress.close()


def cmd_bench_clutter(args: argparse.Namespace) -> int:
    from graspd.clutter import summary_png
    from graspd.clutter.records import check_resumable, config_record

    out = Path(args.out)
    # The settings first: a run that may not resume here is refused before any service is
    # looked for or started.
    check_resumable(out, config_record(clutter_config(args)))
    with ExitStack() as stack:
        viewer = start_viewer(stack, args) if args.view else None
        if args.start_services:
            note(f"starting the detection, planner and robot services (logs in {out / 'logs'})")
            addresses = start_local_services(stack, out / "logs")
        else:
            addresses = {"detection": args.detection, "planner": args.planner, "robot": args.robot}
            down = unreachable(addresses)
            if down:
                raise SystemExit(services_missing_message(addresses, down))
        config = clutter_config(
            args, **addresses, robot_token=os.environ.get("GRASPD_ROBOT_TOKEN") or None
        )
        summary, _ = run_clutter(
            config,
            Progress(args.rounds, f"{args.scenario} rounds"),
            on_scene=None if viewer is None else viewer_feed(viewer, config),
        )
    chart = write_chart(summary, out / "summary.png", summary_png)
    if args.json:
        emit_json(args.json, summary.get(args.scenario, {}))
    else:
        print_summary(summary)
        print(f"results: {out / 'results.jsonl'}" + (f", chart: {chart}" if chart else ""))
    return 0


def start_viewer(stack: ExitStack, args: argparse.Namespace):
    """The --view viewer, on 127.0.0.1, closed with ``stack``; its address on standard error."""
    from graspd.viewer.server import ViewerServer

    try:
        viewer = ViewerServer(
            "127.0.0.1",
            args.view_port,
            title=f"graspd bench clutter: {args.scenario}, {args.out}",
            live=True,  # the page follows the attempts as they come
        )
    except InvalidArgumentError as exc:
        # the server names its own option (--port): here it is --view-port
        problem = exc.problem.replace("--port", "--view-port")
        raise InvalidArgumentError("--view-port", problem) from None
    stack.callback(viewer.close)
    viewer.start()
    note(f"viewer: {viewer.url}")
    return viewer


def viewer_feed(viewer, config):
    """What the runner hands each attempt's scene to: the viewer, which holds the scene itself,
    or, with --record-scenes, only a loader of the file just written (memory stays flat)."""
    if not config.record_scenes:
        return viewer.add
    from graspd.viewer.scene import Scene, scene_path

    def add(label: str, scene) -> None:
        info = scene.info
        path = scene_path(config.out, info["round"], info["attempt"])
        viewer.add(label, lambda: Scene.from_npz(path, field="scene"))

    return add


def write_chart(summary: dict, path: Path, draw) -> Path | None:
    """The summary chart, when matplotlib is installed (the SDK's ``render`` extra)."""
    try:
        return draw(summary, path)
    except ImportError:
        note(f"no chart at {path}: it needs matplotlib (pip install 'graspd[render]')")
        return None


def _recorded_run(folder: str, field: str) -> list[dict]:
    from graspd.clutter import read_results

    path = Path(folder) / "results.jsonl"
    if not path.is_file():
        raise InvalidArgumentError(field, f"{path} does not exist (not a clutter run's folder)")
    try:
        records = read_results(path)
    except (json.JSONDecodeError, UnicodeDecodeError) as exc:
        raise InvalidArgumentError(field, f"{path} is not JSON lines: {exc}") from exc
    for i, r in enumerate(records, 1):
        if not (isinstance(r, dict) and r.get("type") in ("round", "attempt") and "scenario" in r):
            raise InvalidArgumentError(field, f"{path} line {i} is not a clutter record")
    if not any(r["type"] == "round" for r in records):
        raise InvalidArgumentError(field, f"{path} holds no finished round")
    return records


def _pooled_runs(folders: list[str], field: str) -> list[dict]:
    """The records of one or more runs, refused when two of them recorded the same round."""
    from graspd.clutter.stats import check_disjoint

    runs = {folder: _recorded_run(folder, field) for folder in folders}
    check_disjoint(runs)
    return [r for records in runs.values() for r in records]


def cmd_bench_summarize(args: argparse.Namespace) -> int:
    from graspd.clutter import summarize, summary_png
    from graspd.clutter.records import is_legacy

    for folder in args.runs:
        if is_legacy(Path(folder)):
            note(f"{folder}: legacy records (no manifest.json): how they were made is unknown")
    summary = summarize(_pooled_runs(args.runs, "runs"))
    if args.png:
        write_chart(summary, Path(args.png), summary_png)
    if args.json:
        emit_json(args.json, summary)
    else:
        print_summary(summary)
    return 0


def cmd_bench_compare(args: argparse.Namespace) -> int:
    from graspd.clutter.stats import paired_difference, round_totals

    diff = paired_difference(
        round_totals(_pooled_runs(args.a.split(","), "a")),
        round_totals(_pooled_runs(args.b.split(","), "b")),
    )
    if not any(d["rounds"] for d in diff.values()):
        raise InvalidArgumentError("b", f"{args.a} and {args.b} share no round (same --seed?)")
    if args.json:
        emit_json(args.json, diff)
        return 0
    for scenario, d in diff.items():
        print(f"{scenario}: {d['rounds']} round(s) in both")
        for name in ("grasp_success_rate", "clearance_rate"):
            e = d[name]
            if e["difference"] is None:
                print(f"  {name}: -")
                continue
            ci = e["difference_ci95"]
            span = f" [95%: {100 * ci[0]:+.1f}, {100 * ci[1]:+.1f}]" if ci else ""
            print(
                f"  {name}: A {100 * e['a']:.1f}%, B {100 * e['b']:.1f}%, "
                f"A - B {100 * e['difference']:+.1f} points{span}"
            )
    return 0
