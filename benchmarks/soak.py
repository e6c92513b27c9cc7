"""Soak test: one service under steady concurrent load for minutes, watching errors, latency
over time and the server's resident memory.

    python -m benchmarks.soak --service detection|planner|robot [--clients 16]
        [--duration 600] [--window 60] [--cloud PATH] --json

The server runs as a child process on loopback (free ports). Every client sends one request
at a time until --duration has passed (at most 1800 s), so the run is bounded in time and, by
the clients' count, in load. Workloads:

- detection: table_mug.pcd (or --cloud) at 500 samples with the 15-channel network; clients
  alternate between gRPC and HTTP (binary protobuf). ``--light-clients N`` adds N clients
  sending krylon.pcd at 30 samples with a 10 s deadline beside them (``--num-samples`` sets
  the heavy ones' size), and the summary reports the light requests apart ("light"): how a
  small request fares while heavy ones hold the detection slot.
- planner: PlanGrasps for 300 grasps on a seeded 30,000-point synthetic tray scene; clients
  alternate between the transports.
- robot: the robot has one driver (the session lease), so one client loops ResetScene (a new
  seed each time) and a passive Capture, while the others read GetState and a 64 x 48 Render.

Prints one JSON object: per window (default a minute) the requests, errors and p50/p95/p99
latency; the server's resident memory (VmRSS) after the warm-up, at the end of the first
window and at the end, and rss_growth_pct between those two; errors by code.
"""

from __future__ import annotations

import argparse
import itertools
import json
import sys
import threading
import time
from collections.abc import Callable
from pathlib import Path

import numpy as np

from graspd.client import (
    DetectionClient,
    GraspdError,
    PlannerClient,
    RobotClient,
    build_detect_request,
)
from graspd.processes import percentiles, rss_bytes, service_process
from graspd.schema.machine import benchmark_fields

DEFAULT_CLOUD = Path(__file__).resolve().parents[1] / "examples" / "scans" / "table_mug.pcd"
LIGHT_CLOUD = DEFAULT_CLOUD.with_name("krylon.pcd")
MAX_DURATION_S = 1800.0


def parse_args(argv: list[str] | None = None) -> argparse.Namespace:
    p = argparse.ArgumentParser(
        prog="python -m benchmarks.soak",
        description=__doc__,
        formatter_class=argparse.RawDescriptionHelpFormatter,
    )
    p.add_argument("--service", choices=("detection", "planner", "robot"), required=True)
    p.add_argument("--clients", type=int, default=16)
    p.add_argument("--duration", type=float, default=600.0, help="seconds (at most 1800)")
    p.add_argument("--window", type=float, default=60.0, help="seconds per reported window")
    p.add_argument("--cloud", default=str(DEFAULT_CLOUD), help="detection: PCD or PLY file")
    p.add_argument("--num-samples", type=int, default=500, help="detection samples")
    p.add_argument(
        "--light-clients",
        type=int,
        default=0,
        help="detection: clients sending krylon.pcd at 30 samples with a 10 s deadline",
    )
    p.add_argument("--sample-every", type=float, default=2.0, help="seconds between RSS reads")
    p.add_argument("--json", action="store_true")
    args = p.parse_args(argv)
    if not 0 < args.duration <= MAX_DURATION_S:
        p.error(f"--duration must lie in (0, {MAX_DURATION_S:.0f}] s")
    if not 1 <= args.clients <= 64:
        p.error("--clients must lie in [1, 64]")
    if not 0 < args.window <= args.duration:
        p.error("--window must lie in (0, --duration]")
    return args


Operation = Callable[[], object]


def detection_workload(args, server) -> tuple[list[Operation], list]:
    from services.detection.cloud_files import read_points

    req = build_detect_request(read_points(args.cloud), num_samples=args.num_samples, seed=0)
    addresses = itertools.cycle((server.grpc_address, server.http_url))
    clients = [DetectionClient(next(addresses), timeout_s=300.0) for _ in range(args.clients)]
    ops = [lambda c=c: c.detect_request(req) for c in clients]
    light = build_detect_request(read_points(LIGHT_CLOUD), num_samples=30, seed=0)
    light_clients = [
        DetectionClient(next(addresses), timeout_s=10.0) for _ in range(args.light_clients)
    ]
    for c in light_clients:
        op = lambda c=c: c.detect_request(light)  # noqa: E731
        op.light = True
        ops.append(op)
    return ops, clients + light_clients


def planner_request():
    from graspd.schema import wire
    from graspd.schema.transforms import quaternions_from_rotations
    from graspd.v1 import joints_pb2, planning_pb2
    from services.planner.robot_model import joint_names
    from services.planner.scenes import box_grasps, tray_scene

    scene = tray_scene(num_points=30_000, num_boxes=8, seed=0)
    batch = box_grasps(scene, 300, seed=1)
    quats = quaternions_from_rotations(batch.rotations)
    return planning_pb2.PlanGraspsRequest(
        grasps=wire.grasp_messages(batch.positions, quats, batch.widths, batch.scores),
        cloud=wire.encode_point_cloud(scene.points),
        joint_state=joints_pb2.JointState(
            names=list(joint_names()), positions_rad=[0.0, -0.55, 0.0, 0.75, 0.0, 1.26, 0.0]
        ),
    )


def planner_workload(args, server) -> tuple[list[Operation], list]:
    req = planner_request()
    addresses = itertools.cycle((server.grpc_address, server.http_url))
    clients = [PlannerClient(next(addresses), timeout_s=300.0) for _ in range(args.clients)]
    return [lambda c=c: c.plan(req) for c in clients], clients


def robot_workload(args, server) -> tuple[list[Operation], list]:
    driver = RobotClient(server.grpc_address, timeout_s=300.0)
    seeds = itertools.count()

    def drive() -> None:
        driver.reset(next(seeds) % 50)
        driver.capture("passive")

    addresses = itertools.cycle((server.http_url, server.grpc_address))
    readers = [RobotClient(next(addresses), timeout_s=300.0) for _ in range(args.clients - 1)]
    ops: list[Operation] = [drive]
    for i, r in enumerate(readers):
        ops.append(r.state if i % 2 else (lambda r=r: r.render(width_px=64, height_px=48)))
    return ops, [driver, *readers]


WORKLOADS = {"detection": detection_workload, "planner": planner_workload, "robot": robot_workload}


def run(args) -> dict:
    flags = ["--max-concurrent", "1"] if args.service == "detection" else []
    with service_process(args.service, *flags) as server:
        ops, clients = WORKLOADS[args.service](args, server)
        try:
            for op in ops:  # warm-up: one call of each kind
                op()
            rss_start = rss_bytes(server.pid)
            records: list[tuple[float, float, str]] = []  # (start offset, seconds, code)
            rss: list[tuple[float, int]] = []
            lock = threading.Lock()
            t0 = time.perf_counter()
            stop_at = t0 + args.duration
            stop = threading.Event()

            def client(op: Operation) -> None:
                kind = "light" if getattr(op, "light", False) else "regular"
                while time.perf_counter() < stop_at:
                    t = time.perf_counter()
                    try:
                        op()
                        code = "OK"
                    except GraspdError as exc:
                        code = exc.code or "ERROR"
                    with lock:
                        records.append((t - t0, time.perf_counter() - t, code, kind))

            def sampler() -> None:
                while not stop.wait(args.sample_every):
                    value = rss_bytes(server.pid)
                    if value is not None:
                        rss.append((time.perf_counter() - t0, value))

            threads = [threading.Thread(target=client, args=(op,), daemon=True) for op in ops]
            watcher = threading.Thread(target=sampler, daemon=True)
            watcher.start()
            for t in threads:
                t.start()
            for t in threads:
                t.join()
            stop.set()
            watcher.join()
            wall = time.perf_counter() - t0
            rss_end = rss_bytes(server.pid)
        finally:
            for c in clients:
                c.close()
    return summarize(args, records, rss, rss_start, rss_end, wall)


def summarize(args, records, rss, rss_start, rss_end, wall) -> dict:
    windows = []
    for k in range(int(np.ceil(args.duration / args.window))):
        lo, hi = k * args.window, min((k + 1) * args.window, args.duration)
        inside = [r for r in records if lo <= r[0] < hi]
        ok = [r[1] for r in inside if r[2] == "OK"]
        windows.append(
            {
                "start_s": lo,
                "requests": len(inside),
                "errors": len(inside) - len(ok),
                **percentiles(ok),
                "rss_mib": _rss_at(rss, hi),
            }
        )
    by_code: dict[str, int] = {}
    for r in records:
        if r[2] != "OK":
            by_code[r[2]] = by_code.get(r[2], 0) + 1
    after_first = _rss_at(rss, args.window)
    end_mib = None if rss_end is None else rss_end / 2**20
    growth = None
    if after_first and end_mib:
        growth = 100.0 * (end_mib - after_first) / after_first
    ok_all = [r[1] for r in records if r[2] == "OK"]
    light = [r for r in records if r[3] == "light"]
    light_ok = [r[1] for r in light if r[2] == "OK"]
    return {
        "service": args.service,
        "clients": args.clients,
        "duration_s": args.duration,
        "wall_s": wall,
        "requests": len(records),
        "errors": sum(by_code.values()),
        "errors_by_code": by_code,
        "throughput_rps": len(ok_all) / wall if wall else 0.0,
        **percentiles(ok_all),
        "rss_mib": {
            "after_warm_up": None if rss_start is None else rss_start / 2**20,
            "after_first_window": after_first,
            "end": end_mib,
        },
        "rss_growth_pct": growth,
        "windows": windows,
        "light": {
            "clients": args.light_clients,
            "requests": len(light),
            "errors": len(light) - len(light_ok),
            **percentiles(light_ok),
        }
        if args.service == "detection"
        else None,
        **benchmark_fields(),
    }


def _rss_at(samples: list[tuple[float, int]], t: float) -> float | None:
    """The last resident-memory reading at or before t, in MiB."""
    before = [v for s, v in samples if s <= t]
    return before[-1] / 2**20 if before else None


def main(argv: list[str] | None = None) -> int:
    args = parse_args(argv)
    result = run(args)
    if args.json:
        print(json.dumps(result))
    else:
        for w in result["windows"]:
            print(w)
        print({k: v for k, v in result.items() if k != "windows"})
    return 0 if result["errors"] == 0 else 1


if __name__ == "__main__":
    sys.exit(main())
