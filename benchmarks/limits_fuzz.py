"""Requests at the limits: sizes drawn at and near what each service accepts, short deadlines.

    python -m benchmarks.limits_fuzz --service detection|planner|robot --cases N [--seed S]
        [--deadline-s 2] [--max-request-memory-mb 2048] [--json]

Starts the service as a child process on loopback with the given memory budget, then sends N
requests whose sizes are drawn from each field's edge values (points: 1 to the 2,000,000 the
services accept, dense or spread out; samples: 1 to 20,000; orientations: 1 to 64; batches;
grasps: up to 20,000; scenes of up to 20 objects; renders up to 1920 x 1080), each with a
deadline of --deadline-s, alternately over gRPC and HTTP. Every answer must be a result or a
refusal (INVALID_ARGUMENT, RESOURCE_EXHAUSTED, DEADLINE_EXCEEDED, FAILED_PRECONDITION, or
UNAVAILABLE when the service sheds load); a server error (INTERNAL, UNKNOWN, HTTP 5xx other
than 503/504) or a dead process counts against it. Prints the cases, answers by code, server
errors, crashes and the process's idle and peak resident memory (VmHWM). Bounded: N cases,
each with its deadline.
"""

from __future__ import annotations

import argparse
import json
import random
import sys
import time
from collections import Counter
from typing import ClassVar

import numpy as np

from graspd.client import build_detect_request
from graspd.processes import peak_rss_bytes, rss_bytes, service_process
from graspd.rpc import GraspdError, ServiceClient
from graspd.schema import wire
from graspd.schema.machine import benchmark_fields
from graspd.v1 import detection_pb2, joints_pb2, planning_pb2, robot_pb2

# UNAVAILABLE is the services' load shedding (--max-in-flight calls already running or
# waiting): a client whose call timed out leaves it running, so the next ones queue behind it.
REFUSALS = {
    "INVALID_ARGUMENT",
    "RESOURCE_EXHAUSTED",
    "DEADLINE_EXCEEDED",
    "FAILED_PRECONDITION",
    "UNAVAILABLE",
}
POINTS = [1, 1000, 50_000, 300_000, 2_000_000]
SAMPLES = [1, 100, 1000, 5000, 20_000]
ORIENTATIONS = [1, 8, 64]
Q_HOME = [0.0, -0.55, 0.0, 0.75, 0.0, 1.26, 0.0]


class Client(ServiceClient):
    """Every RPC of the three services, by name (the SDK's clients name one service each)."""

    http_paths: ClassVar[dict[str, str]] = {
        "DetectGrasps": "/v1/grasps:detect",
        "BatchDetectGrasps": "/v1/grasps:batchDetect",
        "PlanGrasps": "/v1/plans:compute",
        "ResetScene": "/v1/scene:reset",
        "Capture": "/v1/scene:capture",
        "Render": "/v1/scene:render",
    }

    def __init__(self, service_full_name: str, address: str) -> None:
        self.service_full_name = service_full_name
        super().__init__(address, timeout_s=None)


def _cloud(rng: np.random.Generator, n: int) -> np.ndarray:
    spread = rng.choice([0.01, 0.2, 1.0])  # a dense ball, a tabletop's size, a room
    pts = rng.uniform(-spread, spread, (n, 3)).astype(np.float32)
    pts[:, 2] += 1.2
    return pts


def detection_case(rng: np.random.Generator, pick: random.Random):
    n = pick.choice(POINTS)
    req = build_detect_request(
        _cloud(rng, n),
        [[0, 0, 0]],
        num_samples=pick.choice(SAMPLES),
        num_orientations=pick.choice(ORIENTATIONS),
        seed=1,
        max_grasps=pick.choice([0, 100]),
    )
    if pick.random() < 0.2 and n <= 300_000:
        items = pick.choice([2, 8])
        return "BatchDetectGrasps", detection_pb2.BatchDetectGraspsRequest(requests=[req] * items)
    return "DetectGrasps", req


def planner_case(rng: np.random.Generator, pick: random.Random):
    from graspd.v1 import grasp_pb2

    n = pick.choice([1, 1000, 5000, 20_000])
    pos = rng.normal([0.6, -0.35, -0.15], 0.1, (n, 3))
    q = rng.normal(size=(n, 4))
    q /= np.linalg.norm(q, axis=1, keepdims=True)
    grasps = [
        grasp_pb2.Grasp(pose=wire.pose(p, qq), width_m=0.05, score=0.5)
        for p, qq in zip(pos, q, strict=True)
    ]
    cloud = wire.encode_point_cloud(_cloud(rng, pick.choice(POINTS)) * 0.3 + [0.6, -0.35, -0.6])
    req = planning_pb2.PlanGraspsRequest(
        grasps=grasps, cloud=cloud, joint_state=joints_pb2.JointState(positions_rad=Q_HOME)
    )
    return "PlanGrasps", req


def robot_case(rng: np.random.Generator, pick: random.Random, session: str):
    from services.common.objects import TEST_OBJECTS

    kind = pick.choice(["reset", "render", "capture"])
    if kind == "reset":
        names = pick.sample(list(TEST_OBJECTS), pick.choice([1, 10, 20]))
        return "ResetScene", robot_pb2.ResetSceneRequest(
            seed=pick.randrange(100), object_names=names, session_id=session
        )
    if kind == "render":
        w, h = pick.choice([(16, 16), (640, 480), (1920, 1080), (1921, 1080)])
        return "Render", robot_pb2.RenderRequest(width_px=w, height_px=h)
    mode = pick.choice([robot_pb2.CAPTURE_MODE_PASSIVE, robot_pb2.CAPTURE_MODE_ACTIVE])
    return "Capture", robot_pb2.CaptureRequest(session_id=session, mode=mode)


RESPONSES = {
    "DetectGrasps": detection_pb2.DetectGraspsResponse,
    "BatchDetectGrasps": detection_pb2.BatchDetectGraspsResponse,
    "PlanGrasps": planning_pb2.PlanGraspsResponse,
    "ResetScene": robot_pb2.ResetSceneResponse,
    "Capture": robot_pb2.CaptureResponse,
    "Render": robot_pb2.RenderResponse,
}
FULL_NAMES = {
    "detection": "graspd.v1.DetectionService",
    "planner": "graspd.v1.PlannerService",
    "robot": "graspd.v1.RobotService",
}


def run(service: str, cases: int, seed: int, deadline_s: float, budget_mb: float) -> dict:
    rng, pick = np.random.default_rng(seed), random.Random(seed)
    codes: Counter = Counter()
    server_errors: list[dict] = []
    crashes = 0
    flags = ["--max-request-memory-mb", str(budget_mb)]
    if service == "detection":
        flags += ["--representations", "15"]
    t0 = time.perf_counter()
    with service_process(service, *flags) as svc:
        idle = rss_bytes(svc.pid)
        clients = [Client(FULL_NAMES[service], a) for a in (svc.grpc_address, svc.http_url)]
        session = ""
        try:
            for i in range(cases):
                if service == "detection":
                    method, req = detection_case(rng, pick)
                elif service == "planner":
                    method, req = planner_case(rng, pick)
                else:
                    method, req = robot_case(rng, pick, session)
                client = clients[i % 2]
                try:
                    resp = client._call(method, req, RESPONSES[method], deadline_s)
                    code = "OK"
                    if method == "ResetScene":
                        session = resp.session_id
                except GraspdError as exc:
                    code = exc.code
                codes[code] += 1
                if code not in REFUSALS | {"OK"}:
                    server_errors.append({"case": i, "method": method, "code": code})
                if rss_bytes(svc.pid) is None:
                    crashes += 1
                    break
            peak = peak_rss_bytes(svc.pid)
        finally:
            for c in clients:
                c.close()
    return {
        "service": service,
        "cases": sum(codes.values()),
        "codes": dict(codes),
        "server_errors": len(server_errors),
        "examples": server_errors[:5],
        "crashes": crashes,
        "deadline_s": deadline_s,
        "max_request_memory_mb": budget_mb,
        "idle_rss_mib": None if idle is None else idle / 2**20,
        "peak_rss_mib": None if peak is None else peak / 2**20,
        "seconds": time.perf_counter() - t0,
    }


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(
        description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter
    )
    p.add_argument("--service", choices=sorted(FULL_NAMES), required=True)
    p.add_argument("--cases", type=int, default=50)
    p.add_argument("--seed", type=int, default=0)
    p.add_argument("--deadline-s", type=float, default=2.0)
    p.add_argument("--max-request-memory-mb", type=float, default=2048.0)
    p.add_argument("--json", action="store_true")
    args = p.parse_args(argv)
    if not 1 <= args.cases <= 100_000 or not 0 < args.deadline_s <= 60:
        p.error("--cases must be in [1, 100000] and --deadline-s in (0, 60]")
    result = run(args.service, args.cases, args.seed, args.deadline_s, args.max_request_memory_mb)
    result.update(benchmark_fields())
    print(json.dumps(result) if args.json else json.dumps(result, indent=1))
    return 0 if not result["server_errors"] and not result["crashes"] else 1


if __name__ == "__main__":
    sys.exit(main())
