"""Detection service benchmark: latency and throughput over gRPC and HTTP against the same
work in-process.

    python -m benchmarks.service --cloud examples/scans/table_mug.pcd \\
        --requests 20 --concurrency 1 [--num-samples 500] [--channels 15] --json

The server runs as a child process (`python -m services.detection`, loopback, free ports), so
client and server do not share one interpreter. In-process time: the median of the same
requests through the detector core in this process before the server starts (decode + detect
+ encode, what the server does minus transport). overhead_pct compares each transport's p50
with it; it is meaningful at --concurrency 1 (with more, requests queue for the server's
detection slots and latency includes the wait).
"""

from __future__ import annotations

import argparse
import concurrent.futures as cf
import json
import sys
import time

import numpy as np

from graspd.cli.arguments import add_viewpoint_argument
from graspd.client import DetectionClient, GraspdError, build_detect_request
from graspd.processes import percentiles, service_process
from graspd.schema.machine import benchmark_fields
from services.detection.cloud_files import read_points


def parse_args(argv: list[str] | None = None) -> argparse.Namespace:
    p = argparse.ArgumentParser(
        description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter
    )
    p.add_argument("--cloud", required=True)
    p.add_argument("--requests", type=int, default=20)
    p.add_argument("--concurrency", type=int, default=1)
    p.add_argument("--num-samples", type=int, default=500)
    p.add_argument("--channels", choices=("15", "3"), default="15")
    add_viewpoint_argument(p)
    p.add_argument("--max-concurrent", type=int, default=1, help="the server's detection slots")
    p.add_argument("--json", action="store_true")
    args = p.parse_args(argv)
    if not 1 <= args.requests <= 10_000 or not 1 <= args.concurrency <= 64:
        p.error("--requests must be in [1, 10000] and --concurrency in [1, 64]")
    return args


def in_process(req, repeats: int, channels: str) -> list[float]:
    from services.detection.detector import Detector, DetectorConfig
    from services.detection.wire import decode_request, encode_result

    det = Detector(DetectorConfig(representations=(channels,)))
    det.load()
    encode_result(det.detect(decode_request(req, 10**8)))  # warm-up
    out = []
    for _ in range(repeats):
        t0 = time.perf_counter()
        encode_result(det.detect(decode_request(req, 10**8)))
        out.append(time.perf_counter() - t0)
    return out


def load(address: str, req, n: int, concurrency: int) -> dict:
    latencies: list[float] = []
    errors: dict[str, int] = {}
    with DetectionClient(address, timeout_s=120.0) as client:
        # warm-up: connection, first-call costs; its stats name the network's backend
        model = client.detect_request(req).stats.model

        def one(_: int) -> None:
            t0 = time.perf_counter()
            try:
                client.detect_request(req)
                latencies.append(time.perf_counter() - t0)
            except GraspdError as exc:
                errors[exc.code] = errors.get(exc.code, 0) + 1

        t0 = time.perf_counter()
        with cf.ThreadPoolExecutor(concurrency) as pool:
            list(pool.map(one, range(n)))
        wall = time.perf_counter() - t0
    return {
        **percentiles(latencies),
        "throughput_rps": len(latencies) / wall,
        "ok": len(latencies),
        "errors": sum(errors.values()),
        "errors_by_code": errors,
        "model": model,
    }


def main(argv: list[str] | None = None) -> int:
    args = parse_args(argv)
    points = read_points(args.cloud)
    req = build_detect_request(
        points,
        np.array(args.viewpoint) if args.viewpoint else None,
        num_samples=args.num_samples,
        representation=args.channels,
        seed=0,
    )
    local = in_process(req, max(3, min(args.requests, 10)), args.channels)
    base = float(np.median(local))
    result = {
        "cloud": args.cloud,
        "points": len(points),
        "num_samples": args.num_samples,
        "channels": args.channels,
        "requests": args.requests,
        "concurrency": args.concurrency,
        "in_process_s": base,
    }
    flags = ["--max-concurrent", str(args.max_concurrent), "--representations", args.channels]
    with service_process("detection", *flags) as (grpc_addr, http_url, _pid):
        for name, address in (("grpc", grpc_addr), ("http", http_url)):
            r = load(address, req, args.requests, args.concurrency)
            r["overhead_pct"] = 100.0 * (r["p50_s"] / base - 1.0) if r["p50_s"] else None
            result[name] = r
    result.update(benchmark_fields())
    if args.json:
        print(json.dumps(result))
    else:
        print(f"in-process {base:.3f} s")
        for name in ("grpc", "http"):
            r = result[name]
            print(
                f"{name}: p50 {r['p50_s']:.3f} s p95 {r['p95_s']:.3f} s p99 {r['p99_s']:.3f} s, "
                f"{r['throughput_rps']:.2f} req/s, {r['errors']} errors, "
                f"overhead {r['overhead_pct']:+.1f}%"
            )
    return 0


if __name__ == "__main__":
    sys.exit(main())
