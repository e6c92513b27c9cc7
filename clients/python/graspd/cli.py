"""The ``graspd`` command.

graspd demo                     start the three services, clear one tray (active), stop them
graspd demo-scan                detection on a real scan (or a synthetic scene), best first
graspd bench clutter            the paper's clutter-removal protocol against running services
graspd bench summarize DIR...   recorded runs (different seeds) pooled, with 95% intervals
graspd bench compare A B        two recorded runs on the same seeds, paired difference
graspd candidates SCAN.pcd      grasp candidates of a point-cloud file, as a table or JSON
graspd detect SCAN.pcd          scored grasps, in-process or via --server; --json, --png
"""

from __future__ import annotations

import argparse
import json
import os
import sys
from pathlib import Path

import numpy as np

from services.common.errors import InvalidArgumentError
from services.common.files import write_atomic
from services.detection.cloud import ViewCloud
from services.detection.cloud_files import read_points
from services.detection.params import REPRESENTATIONS, CandidateParams, ImageParams
from services.detection.pipeline import DetectionRun, run_detection

_REPO = Path(__file__).resolve().parents[3]
DEMO_SCAN = _REPO.parent / "shared" / "data" / "real-scans" / "table_mug.pcd"
MIRROR_AVERAGE_HELP = (
    "score each candidate as the mean over its image and its three mirror images "
    "(4x the classify stage)"
)


def candidates_json(run: DetectionRun) -> list[dict]:
    g = run.candidates.grasps
    held = run.points_held
    quats = g.quaternions
    return [
        {
            "position": g.positions[i].tolist(),
            "quaternion": dict(zip("xyzw", quats[i].tolist(), strict=True)),
            "approach": g.approaches[i].tolist(),
            "binormal": g.binormals[i].tolist(),
            "axis": g.axes[i].tolist(),
            "width_m": float(g.widths[i]),
            "score": None if np.isnan(g.scores[i]) else float(g.scores[i]),
            "sample_point": g.sample_points[i].tolist(),
            "points_between_fingers": int(held[i]),
        }
        for i in range(len(g))
    ]


def _print_table(run: DetectionRun, top: int) -> None:
    g = run.candidates.grasps
    held = run.points_held
    # No classifier has scored these yet: list those holding the most points first, a plain
    # geometric order, not a grasp quality.
    order = np.lexsort((np.arange(len(g)), -held))[:top]
    print(f"{'#':>3}  {'position (m)':<26} {'approach':<22} {'width':>7} {'points':>6}")
    for rank, i in enumerate(order, 1):
        p = " ".join(f"{v:+.3f}" for v in g.positions[i])
        a = " ".join(f"{v:+.2f}" for v in g.approaches[i])
        print(f"{rank:>3}  {p:<26} {a:<22} {g.widths[i] * 100:5.1f}cm {held[i]:>6}")


def _summary(run: DetectionRun, label: str) -> None:
    cs = run.candidates
    s = run.seconds
    print(
        f"{label}: {len(cs.prepared.voxel_of_input)} points, {len(cs.prepared.points)} after "
        f"3 mm voxels; {len(cs.grasps)} candidates from {cs.num_samples} samples"
    )
    stages = ", ".join(f"{k} {v * 1000:.0f} ms" for k, v in s.items() if v is not None)
    print(f"time: {stages}")


def _cloud_from_args(path: str, viewpoints: list[list[float]] | None) -> ViewCloud:
    vps = np.array(viewpoints) if viewpoints else None
    return ViewCloud.create(read_points(path), viewpoints=vps, frame_id=Path(path).stem)


def _synthetic_scene() -> ViewCloud:
    """A box and a can on a table seen by two cameras 53 degrees apart."""
    import open3d as o3d

    from services.detection.raycast import look_at_viewpoints, multi_view_cloud

    table = o3d.geometry.TriangleMesh.create_box(0.6, 0.6, 0.02)
    table.translate([-0.3, -0.3, -0.02])
    box = o3d.geometry.TriangleMesh.create_box(0.05, 0.07, 0.12)
    box.translate([-0.08, -0.035, 0.0])
    can = o3d.geometry.TriangleMesh.create_cylinder(0.03, 0.11, resolution=64)
    can.translate([0.06, 0.02, 0.055])
    target = np.array([0.0, 0.0, 0.05])
    vps = look_at_viewpoints(target, 0.7, [-26.5, 26.5], 35.0)
    return multi_view_cloud([table, box, can], vps, target, width=480, height=360)


def _default_classifier():
    from services.detection.classifier import DEFAULT_WEIGHTS, GraspClassifier

    path = DEFAULT_WEIGHTS["15"]
    return GraspClassifier.load(path) if path.is_file() else None


def _print_scored(run: DetectionRun, top: int) -> None:
    g = run.candidates.grasps
    print(f"{'#':>3}  {'score':>5}  {'position (m)':<26} {'approach':<22} {'width':>7}")
    for i in range(min(top, len(g))):
        p = " ".join(f"{v:+.3f}" for v in g.positions[i])
        a = " ".join(f"{v:+.2f}" for v in g.approaches[i])
        print(f"{i + 1:>3}  {g.scores[i]:5.3f}  {p:<26} {a:<22} {g.widths[i] * 100:5.1f}cm")


def cmd_demo_scan(args: argparse.Namespace) -> int:
    scan = Path(args.cloud) if args.cloud else DEMO_SCAN
    if scan.is_file():
        cloud, label = _cloud_from_args(str(scan), None), str(scan)
    else:
        print(f"{scan} not found: using a synthetic scene (box and can on a table)")
        cloud, label = _synthetic_scene(), "synthetic scene"
    classifier = _default_classifier()
    params = CandidateParams(num_samples=args.num_samples, seed=args.seed)
    run = run_detection(cloud, params, classifier=classifier)
    _summary(run, label)
    if classifier is None:
        print("No trained weights found: candidates are unscored; listed: those with the most")
        print("points between the fingers.")
        _print_table(run, args.top)
    else:
        g = run.candidates.grasps
        print(
            f"scored by LeNet ({classifier.representation} channels): "
            f"{int((g.scores >= 0.5).sum())} of {len(g)} candidates above 0.5; best first:"
        )
        _print_scored(run, args.top)
    return 0


def cmd_candidates(args: argparse.Namespace) -> int:
    cloud = _cloud_from_args(args.scan, args.viewpoint)
    params = CandidateParams(num_samples=args.num_samples, seed=args.seed, workers=args.workers)
    run = run_detection(cloud, params, ImageParams(representation=args.channels))
    if args.json:
        doc = {"frame_id": cloud.frame_id, "seconds": run.seconds, "grasps": candidates_json(run)}
        write_atomic(args.json, json.dumps(doc, indent=1))
        print(f"wrote {len(run.candidates.grasps)} candidates to {args.json}")
    else:
        _summary(run, args.scan)
        _print_table(run, args.top)
    return 0


def detect_scan(args: argparse.Namespace):
    """(points, GraspSet, stats) for a scan, through the server or the in-process detector.

    Both paths build the same DetectGraspsRequest, so they give the same grasps."""
    from graspd.client import DetectionClient, build_detect_request
    from graspd.grasps import GraspSet

    points = read_points(args.scan)
    viewpoints = np.array(args.viewpoint) if args.viewpoint else None
    req = build_detect_request(
        points,
        viewpoints,
        frame_id=Path(args.scan).stem,
        num_samples=args.num_samples,
        seed=args.seed,
        representation=args.channels,
        min_score=args.min_score,
        max_grasps=args.max_grasps or None,
        cluster=args.cluster,
        mirror_average=args.mirror_average or None,
    )
    if args.server:
        with DetectionClient(args.server) as client:
            resp = client.detect_request(req, timeout_s=args.timeout)
    else:
        from services.detection.detector import Detector, DetectorConfig
        from services.detection.wire import decode_request, encode_result

        detector = Detector(
            DetectorConfig(
                representations=(args.channels,), backend=args.backend, device=args.device
            )
        )
        detector.load()
        resp = encode_result(detector.detect(decode_request(req, max_points=len(points))))
    return points, viewpoints, GraspSet.from_response(resp), resp.stats


def add_backend_arguments(p: argparse.ArgumentParser, note: str = "") -> None:
    """--backend and --device, as the detection service's flags of the same names."""
    suffix = f"; {note}" if note else ""
    p.add_argument(
        "--backend",
        choices=("auto", "torch", "openvino"),
        default="auto",
        help="where the network runs (auto: torch in bfloat16 where the CPU has it natively, "
        f"else openvino where installed, else torch; env GRASPD_DETECTION_BACKEND){suffix}",
    )
    p.add_argument(
        "--device",
        choices=("auto", "cpu", "cuda"),
        default="auto",
        help=f"auto: cuda where torch sees a GPU (torch backend){suffix}",
    )


def cmd_detect(args: argparse.Namespace) -> int:
    from graspd.client import GraspdError

    try:
        points, viewpoints, grasps, stats = detect_scan(args)
    except (GraspdError, InvalidArgumentError) as exc:
        print(f"error: {exc}", file=sys.stderr)
        return 2
    where = args.server or "in-process"
    print(
        f"{args.scan}: {len(points)} points, {stats.candidate_count} candidates, "
        f"{len(grasps)} grasps ({where}, {stats.total_seconds:.2f} s, {stats.model})"
    )
    print(f"{'#':>3}  {'score':>5}  {'position (m)':<26} {'approach':<22} {'width':>7}")
    for i in range(min(args.top, len(grasps))):
        p = " ".join(f"{v:+.3f}" for v in grasps.positions[i])
        a = " ".join(f"{v:+.2f}" for v in grasps.approaches[i])
        width = grasps.widths_m[i] * 100
        print(f"{i + 1:>3}  {grasps.scores[i]:5.3f}  {p:<26} {a:<22} {width:5.1f}cm")
    if args.json:
        doc = {
            "scan": str(args.scan),
            "frame_id": grasps.frame_id,
            "candidate_count": stats.candidate_count,
            "seconds": dict(stats.stage_seconds, total=stats.total_seconds),
            "model": stats.model,
            "grasps": grasps.to_dicts(),
        }
        write_atomic(args.json, json.dumps(doc, indent=1))
        print(f"wrote {len(grasps)} grasps to {args.json}")
    if args.png:
        from graspd.render import render_grasps_png

        eye = viewpoints[0] if viewpoints is not None else None
        render_grasps_png(args.png, points, grasps, eye=eye, top=args.top)
        print(f"wrote {args.png}")
    return 0


def _clutter_config(args: argparse.Namespace, **addresses: str):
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
        **addresses,
    )


def _print_summary(summary: dict) -> None:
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


def cmd_bench_clutter(args: argparse.Namespace) -> int:
    from graspd.clutter import ClutterRunner, summary_png

    runner = ClutterRunner(
        _clutter_config(
            args,
            detection=args.detection,
            planner=args.planner,
            robot=args.robot,
            robot_token=os.environ.get("GRASPD_ROBOT_TOKEN") or None,
        )
    )
    try:
        summary = runner.run()
    finally:
        runner.close()
    summary_png(summary, Path(args.out) / "summary.png")
    if args.json:
        print(json.dumps(summary.get(args.scenario, {})))
    else:
        _print_summary(summary)
        print(
            f"results: {Path(args.out) / 'results.jsonl'}, chart: {Path(args.out) / 'summary.png'}"
        )
    return 0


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
    from graspd.clutter_stats import check_disjoint

    runs = {folder: _recorded_run(folder, field) for folder in folders}
    check_disjoint(runs)
    return [r for records in runs.values() for r in records]


def cmd_bench_summarize(args: argparse.Namespace) -> int:
    from graspd.clutter import summarize, summary_png

    summary = summarize(_pooled_runs(args.runs, "runs"))
    if args.png:
        summary_png(summary, Path(args.png))
    if args.json:
        print(json.dumps(summary))
    else:
        _print_summary(summary)
    return 0


def cmd_bench_compare(args: argparse.Namespace) -> int:
    from graspd.clutter_stats import paired_difference, round_totals

    diff = paired_difference(
        round_totals(_pooled_runs(args.a.split(","), "a")),
        round_totals(_pooled_runs(args.b.split(","), "b")),
    )
    if not any(d["rounds"] for d in diff.values()):
        raise InvalidArgumentError("b", f"{args.a} and {args.b} share no round (same --seed?)")
    if args.json:
        print(json.dumps(diff))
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


def scene_png(runner, path: Path) -> Path | None:
    """The first capture's cloud with the grasps the round executed (green held, red not)."""
    from graspd.clutter import read_results
    from graspd.grasps import GraspSet
    from graspd.render import render_grasps_png
    from graspd.wire import decode_point_cloud, vectors_from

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
    from contextlib import ExitStack

    from graspd.clutter import ClutterRunner, summary_png
    from graspd.processes import service_process

    out = Path(args.out)
    # A demo starts afresh (bench clutter is the resumable one): drop an earlier demo's records.
    for old in ("results.jsonl", "robot_session.json", "summary.json"):
        (out / old).unlink(missing_ok=True)
    logs = out / "logs"
    logs.mkdir(parents=True, exist_ok=True)
    print(f"starting the detection, planner and robot services on 127.0.0.1 (logs in {logs})")
    with ExitStack() as stack:
        addr = {
            name: stack.enter_context(service_process(name, log_path=logs / f"{name}.log"))[0]
            for name in ("detection", "planner", "robot")
        }
        print("  " + ", ".join(f"{k} {v}" for k, v in addr.items()))
        print(f"running {args.rounds} {args.scenario} round(s), seed {args.seed}")
        runner = ClutterRunner(_clutter_config(args, **addr))
        try:
            summary = runner.run()
            png = scene_png(runner, out / "scene.png")
        finally:
            runner.close()
    summary_png(summary, out / "summary.png")
    _print_summary(summary)
    print(f"results: {out / 'results.jsonl'}; chart: {out / 'summary.png'}")
    if png is not None:
        print(f"scene with the executed grasps: {png}")
    return 0


def cmd_dataset_generate(args: argparse.Namespace) -> int:
    import logging

    from services.common.objects import resolve_object_set
    from services.common.validation import positive_int
    from services.detection.training.dataset import run_generation, shard_specs

    logging.basicConfig(level=logging.WARNING, format="%(levelname)s %(name)s: %(message)s")
    objects = resolve_object_set(args.objects)
    positive_int(args.views, "views")
    kind = args.kind or ("cad" if args.objects == "cad" else "real")
    specs = shard_specs(
        objects, args.views, args.seed, kind, args.samples_per_view, args.max_examples
    )
    manifest = run_generation(
        specs, args.out, args.workers, args.scheduler, progress=not args.quiet
    )
    print(json.dumps(manifest, indent=1))
    return 0


def cmd_dataset_relabel(args: argparse.Namespace) -> int:
    from services.detection.training.antipodal import AntipodalParams
    from services.detection.training.relabel import run_relabel

    params = AntipodalParams(
        perturbation_m=args.perturbation_m,
        normal_tolerance_deg=args.normal_tolerance_deg,
        contact_band_m=args.contact_band_m,
        colinearity_m=args.colinearity_m,
        sample_spacing_m=args.sample_spacing_m,
        max_samples=args.max_samples,
    )
    manifest = run_relabel(args.data, args.out, params, args.workers, progress=not args.quiet)
    print(json.dumps(manifest, indent=1))
    return 0


def _view_range(text: str) -> range:
    from services.detection.training.dataset import parse_view_range

    try:
        return parse_view_range(text)
    except ValueError as exc:
        raise argparse.ArgumentTypeError(str(exc)) from None


VIEWS_HELP = "only the shards of these views, FIRST-LAST with both ends included (e.g. 160-239)"


def cmd_train(args: argparse.Namespace) -> int:
    from services.detection.training.dataset import load_split
    from services.detection.training.train import SolverParams, train

    views = args.views
    data = load_split(args.data, "train", args.channels, views=views)
    test = load_split(args.data, "test", args.channels, views=views) if not args.no_eval else None
    solver = SolverParams(
        iterations=args.iterations,
        base_lr=args.base_lr,
        seed=args.seed,
        eval_every=args.eval_every,
        checkpoint_every=args.checkpoint_every,
        mirror=args.mirror,
        precision=args.precision,
        device=args.device,
    )
    meta = train(data, args.out, args.channels, solver, test, args.init, progress=not args.quiet)
    last = meta["curve"][-1] if meta["curve"] else {}
    print(
        json.dumps(
            {
                "weights": args.out,
                "iterations": meta["iterations"],
                "train_examples": meta["train_examples"],
                **last,
            }
        )
    )
    return 0


def cmd_calibrate(args: argparse.Namespace) -> int:
    from services.detection.training.calibrate import calibrate_int8

    doc = calibrate_int8(args.weights, args.data, args.channels, args.examples, args.seed, args.out)
    print(json.dumps(doc, indent=1))
    return 0


def cmd_evaluate(args: argparse.Namespace) -> int:
    from services.detection.training.evaluate import evaluate

    split = None if args.split == "all" else args.split
    result = evaluate(
        args.weights,
        args.data,
        split,
        args.channels,
        precision=args.precision,
        mirror_average=args.mirror_average,
        baseline_weights=args.baseline,
        backend=args.backend,
        device=args.device,
        baseline_backend=args.baseline_backend,
        baseline_precision=args.baseline_precision,
        bootstrap=args.bootstrap,
        views=args.views,
        baseline_one_pass=args.baseline_one_pass,
    )
    if args.json:
        print(json.dumps(result))
        return 0
    print(
        f"{result['examples']} examples ({result['split']}): accuracy "
        f"{result['accuracy']:.3f}, recall at 99% precision {result['rahp_99']:.3f}"
    )
    if result.get("accuracy_ci95"):
        a, r = result["accuracy_ci95"], result["rahp_99_ci95"]
        print(
            f"  95% intervals over {result['resampled_views']} views: accuracy "
            f"{a[0]:.3f}-{a[1]:.3f}, recall at 99% precision {r[0]:.3f}-{r[1]:.3f}"
        )
    base = result.get("baseline")
    if base:
        line = (
            f"  baseline {base['weights']}: accuracy {base['accuracy']:.3f}, recall at 99% "
            f"precision {base['rahp_99']:.3f}"
        )
        if base.get("rahp_99_difference_ci95"):
            a, r = base["accuracy_difference_ci95"], base["rahp_99_difference_ci95"]
            line += (
                f"; this minus baseline, 95%: accuracy {a[0]:+.3f} to {a[1]:+.3f}, "
                f"recall {r[0]:+.3f} to {r[1]:+.3f}"
            )
        print(line)
    return 0


def add_viewpoint_argument(p: argparse.ArgumentParser) -> None:
    """--viewpoint X Y Z, repeatable (the CLI's and the benchmarks' cameras)."""
    p.add_argument(
        "--viewpoint",
        type=float,
        nargs=3,
        action="append",
        metavar=("X", "Y", "Z"),
        help="camera position in the cloud's frame (repeat for several; default: the origin)",
    )


def _scan_arguments(p: argparse.ArgumentParser) -> None:
    p.add_argument("scan", help="PCD or PLY file")
    add_viewpoint_argument(p)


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


def build_parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(
        prog="graspd", description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter
    )
    sub = p.add_subparsers(dest="command", required=True)

    demo = sub.add_parser(
        "demo", help="start the three services, clear a tray (one active round), stop them"
    )
    demo.add_argument("--scenario", choices=("passive", "active"), default="active")
    demo.add_argument("--rounds", type=int, default=1)
    demo.add_argument("--seed", type=int, default=0)
    demo.add_argument("--num-samples", type=int, default=500)
    demo.add_argument("--max-attempts", type=int, default=30, help="bound on attempts per round")
    _add_retry_options(demo)
    demo.add_argument("--out", default="runs/demo", help="results, summary, PNGs and logs")
    demo.set_defaults(fn=cmd_demo)

    scan_demo = sub.add_parser("demo-scan", help="detection on the demo scan, no services")
    scan_demo.add_argument("--cloud", help=f"point-cloud file (default: {DEMO_SCAN})")
    scan_demo.add_argument("--num-samples", type=int, default=500)
    scan_demo.add_argument("--seed", type=int, default=0)
    scan_demo.add_argument("--top", type=int, default=10)
    scan_demo.set_defaults(fn=cmd_demo_scan)

    bench = sub.add_parser("bench", help="benchmarks against running services").add_subparsers(
        dest="bench", required=True
    )
    clutter = bench.add_parser("clutter", help="the paper's clutter-removal protocol")
    clutter.add_argument("--scenario", choices=("passive", "active"), required=True)
    clutter.add_argument("--rounds", type=int, default=15)
    clutter.add_argument("--seed", type=int, default=0)
    clutter.add_argument("--out", required=True, help="results.jsonl, summary.json/png (resumes)")
    clutter.add_argument("--num-samples", type=int, default=500)
    clutter.add_argument("--max-attempts", type=int, default=30, help="bound on attempts per round")
    _add_retry_options(clutter)
    clutter.add_argument("--detection", default="127.0.0.1:50051")
    clutter.add_argument("--planner", default="127.0.0.1:50052")
    clutter.add_argument("--robot", default="127.0.0.1:50053")
    clutter.add_argument("--json", action="store_true", help="print the summary as one object")
    clutter.set_defaults(fn=cmd_bench_clutter)

    pooled = bench.add_parser(
        "summarize", help="one summary of recorded clutter runs (different seeds), with intervals"
    )
    pooled.add_argument("runs", nargs="+", help="folders holding a results.jsonl each")
    pooled.add_argument("--json", action="store_true", help="print the summary as one object")
    pooled.add_argument("--png", help="also write the chart here")
    pooled.set_defaults(fn=cmd_bench_summarize)

    compare = bench.add_parser(
        "compare", help="run A minus run B on the rounds both recorded (same seeds), paired"
    )
    compare.add_argument("a", help="run A's folder (results.jsonl); DIR,DIR,... pools seeds")
    compare.add_argument("b", help="run B's folder, or folders, the same way")
    compare.add_argument("--json", action="store_true", help="print the comparison as one object")
    compare.set_defaults(fn=cmd_bench_compare)

    cand = sub.add_parser("candidates", help="grasp candidates of a point-cloud file")
    _scan_arguments(cand)
    cand.add_argument("--num-samples", type=int, default=500)
    cand.add_argument("--seed", type=int, default=0)
    cand.add_argument("--workers", type=int, default=0)
    cand.add_argument("--channels", choices=REPRESENTATIONS, default="15")
    cand.add_argument("--top", type=int, default=10)
    cand.add_argument("--json", metavar="OUT.json", help="write every candidate as JSON")
    cand.set_defaults(fn=cmd_candidates)

    det = sub.add_parser("detect", help="scored grasps of a point-cloud file")
    _scan_arguments(det)
    det.add_argument("--server", help="detection service: host:port (gRPC) or http://host:port")
    det.add_argument("--timeout", type=float, default=60.0, help="seconds (with --server)")
    det.add_argument("--num-samples", type=int, default=500)
    det.add_argument("--seed", type=int, default=0)
    det.add_argument("--channels", choices=("15", "3"), default="15")
    det.add_argument("--min-score", type=float, default=None)
    det.add_argument("--max-grasps", type=int, default=0, help="0: all")
    det.add_argument("--cluster", action="store_true", help="GPD's grasp clustering")
    det.add_argument("--mirror-average", action="store_true", help=MIRROR_AVERAGE_HELP)
    add_backend_arguments(det, "in-process only; a server has its own")
    det.add_argument("--top", type=int, default=10, help="grasps printed and drawn")
    det.add_argument("--json", metavar="OUT.json", help="write the grasps, best first")
    det.add_argument("--png", metavar="OUT.png", help="draw the cloud and the best grasps")
    det.set_defaults(fn=cmd_detect)

    ds = sub.add_parser("dataset", help="training data").add_subparsers(
        dest="action", required=True
    )
    gen = ds.add_parser("generate", help="render views, label candidates, store images")
    gen.add_argument(
        "--objects",
        required=True,
        help="train, test, cad, or a comma-separated list of object names",
    )
    gen.add_argument("--views", type=int, required=True, help="stereo views per object")
    gen.add_argument("--seed", type=int, default=0)
    gen.add_argument("--out", required=True, help="dataset folder (resumable)")
    gen.add_argument(
        "--kind",
        choices=("real", "cad"),
        help="noisy or ideal views (default: cad for --objects cad, else real)",
    )
    gen.add_argument("--samples-per-view", type=int, default=60)
    gen.add_argument("--max-examples", type=int, default=100, help="per view, balanced")
    gen.add_argument("--workers", type=int, default=0, help="processes (0: one per CPU)")
    gen.add_argument("--scheduler", help="Dask scheduler address (default: a process pool)")
    gen.add_argument("--quiet", action="store_true", help="no progress bar")
    gen.set_defaults(fn=cmd_dataset_generate)

    rel = ds.add_parser(
        "relabel", help="copy a dataset with its candidates labelled under other tolerances"
    )
    rel.add_argument("--data", required=True, help="source dataset folder (not modified)")
    rel.add_argument("--out", required=True, help="destination folder (resumable)")
    rel.add_argument("--perturbation-m", type=float, default=0.001)
    rel.add_argument("--normal-tolerance-deg", type=float, default=15.0)
    rel.add_argument("--contact-band-m", type=float, help="default: 2 x --perturbation-m")
    rel.add_argument("--colinearity-m", type=float, help="grid cell; default: 2 x --perturbation-m")
    rel.add_argument(
        "--sample-spacing-m",
        type=float,
        default=0.0015,
        help="spacing of the mesh surface samples the test runs on",
    )
    rel.add_argument("--max-samples", type=int, default=120_000, help="surface samples at most")
    rel.add_argument("--workers", type=int, default=0, help="processes (0: one per CPU)")
    rel.add_argument("--quiet", action="store_true", help="no progress bar")
    rel.set_defaults(fn=cmd_dataset_relabel)

    tr = sub.add_parser("train", help="train LeNet on a dataset folder (resumes)")
    tr.add_argument("--data", required=True)
    tr.add_argument("--channels", choices=REPRESENTATIONS, default="15")
    tr.add_argument("--out", required=True, help="weights file (.pt); checkpoint beside it")
    tr.add_argument("--iterations", type=int, default=10000)
    tr.add_argument("--init", help="weights to start from (pretraining)")
    tr.add_argument(
        "--base-lr",
        type=float,
        default=0.00025,
        help="SGD base learning rate (default: the paper's 0.00025)",
    )
    tr.add_argument("--seed", type=int, default=0)
    tr.add_argument("--eval-every", type=int, default=500)
    tr.add_argument("--checkpoint-every", type=int, default=500)
    tr.add_argument("--no-eval", action="store_true", help="no learning curve on the test split")
    tr.add_argument(
        "--mirror",
        action="store_true",
        help="reflect examples along the binormal and hand axis at random (augmentation)",
    )
    tr.add_argument(
        "--precision",
        choices=("auto", "float32", "bfloat16"),
        default="auto",
        help="products in bfloat16 autocast (auto: where the CPU has it natively; "
        "weights stay float32)",
    )
    tr.add_argument(
        "--device",
        choices=("auto", "cpu", "cuda"),
        default="auto",
        help="where to train (auto: cuda where torch sees a GPU)",
    )
    tr.add_argument("--views", type=_view_range, help=VIEWS_HELP)
    tr.add_argument("--quiet", action="store_true")
    tr.set_defaults(fn=cmd_train)

    ev = sub.add_parser("evaluate", help="accuracy and recall at 99%% precision")
    ev.add_argument("--weights", help="weights file (default: the shipped model)")
    ev.add_argument("--data", required=True)
    ev.add_argument(
        "--channels",
        choices=REPRESENTATIONS,
        default="15",
        help="which shipped model without --weights",
    )
    ev.add_argument("--split", choices=("test", "train", "all"), default="test")
    ev.add_argument("--views", type=_view_range, help=VIEWS_HELP)
    ev.add_argument(
        "--precision",
        choices=("auto", "float32", "bfloat16", "int8"),
        default="auto",
        help="the dtype the network runs in (auto: bfloat16 where the CPU has it natively; "
        "int8: openvino with the weights' calibration file)",
    )
    ev.add_argument(
        "--mirror-average",
        action="store_true",
        help="score each example as the mean over it and its three mirror images (4x cost)",
    )
    ev.add_argument(
        "--baseline", help="another weights file scored on the same examples (paired differences)"
    )
    add_backend_arguments(ev)
    ev.add_argument(
        "--baseline-backend",
        choices=("torch", "openvino"),
        help="score the baseline (default: the same weights) on this backend: a backend "
        "paired against another on the same examples",
    )
    ev.add_argument(
        "--baseline-precision",
        choices=("float32", "bfloat16", "int8"),
        help="score the baseline (default: the same weights) in this precision",
    )
    ev.add_argument(
        "--baseline-one-pass",
        action="store_true",
        help="score the baseline in one pass even with --mirror-average (the same weights as "
        "--baseline: the effect of the averaging alone)",
    )
    ev.add_argument(
        "--bootstrap",
        type=int,
        default=1000,
        help="resamples of the views for the 95%% intervals (0: none)",
    )
    ev.add_argument("--json", action="store_true")
    ev.set_defaults(fn=cmd_evaluate)

    cal = sub.add_parser(
        "calibrate", help="the int8 network's calibration file, from training images"
    )
    cal.add_argument("--weights", help="weights file (default: the shipped model)")
    cal.add_argument("--data", required=True, help="dataset folder (its train split is used)")
    cal.add_argument("--channels", choices=("15", "3"), default="15")
    cal.add_argument("--examples", type=int, default=4096)
    cal.add_argument("--seed", type=int, default=0)
    cal.add_argument("--out", help="default: <weights>.int8.json beside the weights")
    cal.set_defaults(fn=cmd_calibrate)
    return p


def main(argv: list[str] | None = None) -> int:
    args = build_parser().parse_args(argv)
    try:
        return args.fn(args)
    except InvalidArgumentError as exc:
        print(f"graspd: error: {exc}", file=sys.stderr)
        return 2


if __name__ == "__main__":
    os.environ.setdefault("PYTHONUNBUFFERED", "1")
    sys.exit(main())
