"""Load test of the detection service: fixed-duration runs at several concurrencies over gRPC
and HTTP, then two replicas behind gRPC client-side round-robin.

    python -m benchmarks.load --cloud examples/scans/table_mug.pcd \\
        [--levels 1,4,16] [--duration 30] [--num-samples 500] [--replicas 2] --json

Loopback only; bounded: each level runs --duration seconds (at most 600) and every client
sends one request at a time, so at most (levels x 2 + 1) x duration seconds plus the last
requests in flight. Prints p50/p95/p99 latency, throughput, errors and the server's peak
resident memory (VmHWM) per level and transport.
"""

from __future__ import annotations

import argparse
import json
import sys
import threading
import time
from contextlib import ExitStack

from graspd.client import DetectionClient, GraspdError, build_detect_request
from graspd.processes import peak_rss_bytes, percentiles, service_process
from graspd.schema.machine import benchmark_fields
from services.detection.cloud_files import read_points


def parse_args(argv: list[str] | None = None) -> argparse.Namespace:
    p = argparse.ArgumentParser(
        description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter
    )
    p.add_argument("--cloud", required=True)
    p.add_argument("--levels", default="1,4,16")
    p.add_argument("--duration", type=float, default=30.0)
    p.add_argument("--num-samples", type=int, default=500)
    p.add_argument("--replicas", type=int, default=2, help="0 skips the round-robin run")
    p.add_argument("--replica-threads", type=int, default=1, help="CPU threads per replica")
    p.add_argument("--json", action="store_true")
    args = p.parse_args(argv)
    args.levels = [int(x) for x in args.levels.split(",") if x]
    if not 0 < args.duration <= 600 or not all(1 <= c <= 64 for c in args.levels):
        p.error("--duration must be in (0, 600] and each level in [1, 64]")
    return args


def run_level(address: str, req, concurrency: int, duration: float) -> dict:
    latencies: list[tuple[float, float]] = []  # (start offset, seconds)
    errors: dict[str, int] = {}
    lock = threading.Lock()
    with DetectionClient(address, timeout_s=120.0) as client:
        model = client.detect_request(req).stats.model  # warm-up; names the backend
        t0 = time.perf_counter()
        stop_at = t0 + duration

        def worker() -> None:
            while time.perf_counter() < stop_at:
                t = time.perf_counter()
                try:
                    client.detect_request(req)
                    with lock:
                        latencies.append((t - t0, time.perf_counter() - t))
                except GraspdError as exc:
                    with lock:
                        errors[exc.code] = errors.get(exc.code, 0) + 1

        threads = [threading.Thread(target=worker) for _ in range(concurrency)]
        for th in threads:
            th.start()
        for th in threads:
            th.join()
        wall = time.perf_counter() - t0
    return {
        "concurrency": concurrency,
        **percentiles([s for _, s in latencies]),
        "requests": len(latencies),
        "throughput_rps": len(latencies) / wall,
        "errors": sum(errors.values()),
        "errors_by_code": errors,
        "wall_s": wall,
        "model": model,
    }


def main(argv: list[str] | None = None) -> int:
    args = parse_args(argv)
    points = read_points(args.cloud)
    req = build_detect_request(points, num_samples=args.num_samples, seed=0)
    result: dict = {
        "cloud": args.cloud,
        "num_samples": args.num_samples,
        "duration_s": args.duration,
        "single": [],
    }
    with service_process("detection", "--representations", "15") as svc:
        for level in args.levels:
            for transport, address in (("grpc", svc.grpc_address), ("http", svc.http_url)):
                r = run_level(address, req, level, args.duration)
                r["transport"] = transport
                r["server_peak_rss_bytes"] = peak_rss_bytes(svc.pid)
                result["single"].append(r)
                print(json.dumps(r), file=sys.stderr)
    if args.replicas > 1:
        with ExitStack() as stack:
            reps = [
                stack.enter_context(
                    service_process(
                        "detection",
                        "--representations",
                        "15",
                        "--threads",
                        str(args.replica_threads),
                    )
                )
                for _ in range(args.replicas)
            ]
            target = ",".join(r.grpc_address for r in reps)
            level = max(args.levels)
            r = run_level(target, req, level, args.duration)
            r.update(
                transport="grpc round_robin",
                replicas=args.replicas,
                replica_threads=args.replica_threads,
                server_peak_rss_bytes=[peak_rss_bytes(x.pid) for x in reps],
            )
            result["round_robin"] = r
    result.update(benchmark_fields())
    if args.json:
        print(json.dumps(result))
    else:
        for r in result["single"] + ([result["round_robin"]] if "round_robin" in result else []):
            print(
                f"{r['transport']:>16} c={r['concurrency']:<3} p50 {r['p50_s'] or 0:.2f} s "
                f"p95 {r['p95_s'] or 0:.2f} s p99 {r['p99_s'] or 0:.2f} s "
                f"{r['throughput_rps']:.2f} req/s errors {r['errors']}"
            )
    return 0


if __name__ == "__main__":
    sys.exit(main())
