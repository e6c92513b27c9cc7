"""Structured fuzzing of a service over both transports.

    python -m benchmarks.fuzz --service detection|planner|robot --cases N [--seed S] --json

Starts the service as a child process on loopback, then sends N requests built by hypothesis
strategies derived from the .proto descriptors (every field with edge values: NaN, infinities,
huge and negative numbers, unknown enum values, random bytes and strings; nested messages and
repeated fields), half of them as mutations of a valid request (packed clouds with wrong
strides, types, counts and contents), spread over the service's RPCs and sent alternately over
gRPC (binary) and HTTP (JSON or binary). A tenth are raw garbage bodies. Prints cases,
server_errors (HTTP 5xx other than 503/504, gRPC INTERNAL/UNKNOWN/DATA_LOSS), crashes (the
process died or stopped answering its health check), the answers by code, and examples of
server errors. Then schemathesis sends --schemathesis-cases cases generated from the
service's OpenAPI document (benchmarks/schema_fuzz.py); cases and server_errors count both,
protobuf_* and schemathesis give each part. Bounded: every call has a 30 s deadline.
"""

from __future__ import annotations

import argparse
import json
import random
import sys
import time
from collections import Counter

import grpc
import httpx
import numpy as np
from google.protobuf import json_format
from google.protobuf.descriptor import FieldDescriptor
from hypothesis import HealthCheck, given, seed, settings
from hypothesis import strategies as st

from graspd.client import DepthCamera, build_detect_request
from graspd.processes import service_process
from graspd.schema import wire
from graspd.v1 import detection_pb2, joints_pb2, planning_pb2, robot_pb2

SERVICES = {
    "detection": (
        "graspd.v1.DetectionService",
        {
            "DetectGrasps": (detection_pb2.DetectGraspsRequest, "/v1/grasps:detect"),
            "BatchDetectGrasps": (detection_pb2.BatchDetectGraspsRequest, "/v1/grasps:batchDetect"),
        },
    ),
    "planner": (
        "graspd.v1.PlannerService",
        {"PlanGrasps": (planning_pb2.PlanGraspsRequest, "/v1/plans:compute")},
    ),
    "robot": (
        "graspd.v1.RobotService",
        {
            "ResetScene": (robot_pb2.ResetSceneRequest, "/v1/scene:reset"),
            "Capture": (robot_pb2.CaptureRequest, "/v1/scene:capture"),
            "ExecutePlan": (robot_pb2.ExecutePlanRequest, "/v1/plans:execute"),
            "GetState": (robot_pb2.GetStateRequest, "/v1/state:get"),
            "Render": (robot_pb2.RenderRequest, "/v1/scene:render"),
        },
    ),
}
SERVER_ERRORS_GRPC = {"INTERNAL", "UNKNOWN", "DATA_LOSS"}

FLOATS = st.one_of(
    st.floats(allow_nan=True, allow_infinity=True, width=64),
    st.sampled_from([0.0, -0.0, 1e-9, 0.05, 1.0, -1.0, 1e9, 1e308]),
)


def _scalar(f: FieldDescriptor):
    t = f.type
    if t in (FieldDescriptor.TYPE_DOUBLE, FieldDescriptor.TYPE_FLOAT):
        return FLOATS if t == FieldDescriptor.TYPE_DOUBLE else st.floats(width=32)
    if t in (FieldDescriptor.TYPE_UINT32, FieldDescriptor.TYPE_FIXED32):
        return st.one_of(st.integers(0, 64), st.integers(0, 2**32 - 1))
    if t in (FieldDescriptor.TYPE_UINT64, FieldDescriptor.TYPE_FIXED64):
        return st.one_of(st.integers(0, 64), st.integers(0, 2**64 - 1))
    if t in (
        FieldDescriptor.TYPE_INT32,
        FieldDescriptor.TYPE_SINT32,
        FieldDescriptor.TYPE_SFIXED32,
    ):
        return st.integers(-(2**31), 2**31 - 1)
    if t in (
        FieldDescriptor.TYPE_INT64,
        FieldDescriptor.TYPE_SINT64,
        FieldDescriptor.TYPE_SFIXED64,
    ):
        return st.integers(-(2**63), 2**63 - 1)
    if t == FieldDescriptor.TYPE_BOOL:
        return st.booleans()
    if t == FieldDescriptor.TYPE_STRING:
        return st.one_of(
            st.text(max_size=16),
            st.sampled_from(["x", "y", "z", "camera_index", "right_s0", "061_foam_brick", ""]),
        )
    if t == FieldDescriptor.TYPE_BYTES:
        return st.binary(max_size=512)
    if t == FieldDescriptor.TYPE_ENUM:
        return st.integers(-3, 12)
    raise TypeError(t)


def message_strategy(descriptor, depth: int = 0):
    """Dicts {field: value} for a message; nested messages recurse to a bounded depth."""
    fields = {}
    for f in descriptor.fields:
        if f.type == FieldDescriptor.TYPE_MESSAGE:
            if f.message_type.GetOptions().map_entry:
                single = st.dictionaries(st.text(max_size=8), FLOATS, max_size=3)
                fields[f.name] = st.one_of(st.none(), single)
                continue
            if depth >= 4:
                continue
            single = st.deferred(lambda m=f.message_type: message_strategy(m, depth + 1))
        else:
            single = _scalar(f)
        value = st.lists(single, max_size=4) if f.is_repeated else single
        fields[f.name] = st.one_of(st.none(), value)
    return st.fixed_dictionaries({}, optional=fields)


def fill(msg, values: dict) -> None:
    for name, value in values.items():
        if value is None:
            continue
        f = msg.DESCRIPTOR.fields_by_name[name]
        if f.type == FieldDescriptor.TYPE_MESSAGE and f.message_type.GetOptions().map_entry:
            for k, v in value.items():
                getattr(msg, name)[k] = v
        elif f.type == FieldDescriptor.TYPE_MESSAGE:
            target = getattr(msg, name)
            for item in value if f.is_repeated else [value]:
                fill(target.add() if f.is_repeated else target, item)
        elif f.is_repeated:
            getattr(msg, name).extend(value)
        else:
            setattr(msg, name, value)


def valid_request(service: str, method: str, rng: random.Random):
    """A well-formed request to mutate (small, so a valid case costs little)."""
    if service == "detection":
        g = np.random.default_rng(rng.randrange(2**32))
        kind = rng.choice(["cloud", "cloud", "depth", "organized"])
        samples = rng.choice([1, 5, 20])
        if kind == "depth":  # a 32 x 24 depth image of a bump, with or without a mask
            depth = (600 + 30 * g.standard_normal((24, 32))).astype(np.uint16)
            depth[g.random((24, 32)) < 0.2] = 0
            cam = DepthCamera(depth, (30.0, 30.0, 15.5, 11.5), camera_pose=np.eye(4))
            mask = (depth > 0) if rng.random() < 0.5 else None
            req = build_detect_request(
                None,
                depth_images=[cam],
                mask=mask,
                num_samples=samples,
                seed=1,
                tabletop=rng.random() < 0.3,
            )
        elif kind == "organized":
            pts = g.normal([0, 0, 0.6], 0.03, (12, 16, 3))
            pts[g.random((12, 16)) < 0.2] = np.nan
            req = build_detect_request(
                pts, [[0, 0, 0]], mask=g.random((12, 16)) < 0.5, num_samples=samples, seed=1
            )
        else:
            pts = g.normal([0, 0, 0.6], 0.03, (rng.choice([1, 50, 400]), 3))
            req = build_detect_request(pts, [[0, 0, 0]], num_samples=samples, seed=1)
        if method == "BatchDetectGrasps":
            return detection_pb2.BatchDetectGraspsRequest(requests=[req, req])
        return req
    if service == "planner":
        from graspd.v1 import grasp_pb2

        js = joints_pb2.JointState(positions_rad=[0.0, -0.55, 0.0, 0.75, 0.0, 1.26, 0.0])
        gs = [
            grasp_pb2.Grasp(pose=wire.pose([0.6, -0.35, -0.15], [1, 0, 0, 0]), width_m=0.05)
        ] * rng.choice([0, 1, 3])
        cloud = wire.encode_point_cloud(
            np.random.default_rng(1).normal([0.6, -0.35, -0.2], 0.05, (300, 3))
        )
        return planning_pb2.PlanGraspsRequest(grasps=gs, cloud=cloud, joint_state=js)
    cls = SERVICES[service][1][method][0]
    msg = cls()
    if method == "ResetScene":
        msg.seed = rng.randrange(5)
        msg.object_names.extend(rng.choice([["061_foam_brick"], [], ["bogus"]]))
    if method == "Render":
        msg.width_px, msg.height_px = rng.choice([(32, 24), (0, 0), (4000, 10)])
    return msg


def mutate(msg, values: dict, rng: random.Random):
    """Overlay generated values on a valid request, and maybe damage its packed cloud."""
    out = type(msg)()
    out.CopyFrom(msg)
    try:
        fill(out, {k: v for k, v in values.items() if rng.random() < 0.3})
    except (ValueError, TypeError, OverflowError):
        pass
    clouds = []
    if isinstance(out, detection_pb2.DetectGraspsRequest):
        clouds = [out.cloud.cloud]
        images = [d.depth for d in out.depth_images]
        if out.region.HasField("mask"):
            images.append(out.region.mask.mask)
        for im in images:
            _damage_image(im, rng)
        for d in out.depth_images:
            r = rng.random()
            if r < 0.1:
                d.depth_scale = rng.choice([0.0, -1.0, 1.0, 1e-9, float("nan"), 1e300])
            elif r < 0.2:
                setattr(
                    d.intrinsics,
                    rng.choice(["fx", "fy", "cx", "cy"]),
                    rng.choice([0.0, -5.0, float("inf"), 1e-300]),
                )
            elif r < 0.3:
                d.camera_pose.orientation.w = rng.choice([0.0, 2.0, float("nan")])
    elif isinstance(out, planning_pb2.PlanGraspsRequest):
        clouds = [out.cloud]
    for c in clouds:
        r = rng.random()
        if r < 0.15 and c.data:
            c.data = c.data[: rng.randrange(len(c.data))]
        elif r < 0.3:
            c.point_stride_bytes = rng.choice([0, 1, 4, 11, 13, 2**31])
        elif r < 0.4 and c.fields:
            c.fields[rng.randrange(len(c.fields))].data_type = rng.randrange(0, 9)
        elif r < 0.5 and c.fields:
            c.fields[rng.randrange(len(c.fields))].offset_bytes = rng.choice([3, 100, 2**32 - 1])
        elif r < 0.6 and c.data:
            buf = bytearray(c.data)
            for _ in range(8):
                buf[rng.randrange(len(buf))] = rng.randrange(256)
            c.data = bytes(buf)
        elif r < 0.7:
            c.point_count = rng.choice([0, 1, 2**32 - 1])
    return out


def _damage_image(im, rng: random.Random) -> None:
    """Wrong sizes, encodings and bytes for an Image message."""
    r = rng.random()
    if r < 0.1 and im.data:
        im.data = im.data[: rng.randrange(len(im.data))]
    elif r < 0.2:
        im.width, im.height = rng.choice([(0, 0), (1, 10**6), (2**32 - 1, 2), (16, 12)])
    elif r < 0.3:
        im.encoding = rng.randrange(0, 8)
    elif r < 0.4:
        im.data = rng.choice([b"", b"\x89PNG\r\n\x1a\n" + bytes(40), bytes(rng.randrange(64))])


class Fuzzer:
    def __init__(self, service: str, grpc_address: str, http_url: str, seed: int) -> None:
        self.service = service
        self.full_name, self.methods = SERVICES[service]
        self.channel = grpc.insecure_channel(
            grpc_address, options=[("grpc.max_send_message_length", 100 * 2**20)]
        )
        self.http = httpx.Client(base_url=http_url, trust_env=False, timeout=35.0)
        self.rng = random.Random(seed)
        self.codes: Counter = Counter()
        self.server_errors: list[dict] = []
        self.cases = 0

    def send(self, method: str, body: bytes, json_body: str | None, transport: str) -> str:
        if transport == "grpc":
            call = self.channel.unary_unary(f"/{self.full_name}/{method}")
            try:
                call(body, timeout=30)
                return "OK"
            except grpc.RpcError as exc:
                return exc.code().name
        path = self.methods[method][1]
        content_type = "application/json" if json_body is not None else "application/x-protobuf"
        try:
            r = self.http.post(
                path,
                content=json_body if json_body is not None else body,
                headers={"content-type": content_type, "x-server-timeout": "30"},
            )
        except httpx.TimeoutException:
            return "HTTP no answer within 35 s"
        if r.status_code >= 400:
            try:
                assert r.json()["error"]["message"]
            except (ValueError, KeyError, AssertionError):
                return f"HTTP {r.status_code} without an error message"
        return f"HTTP {r.status_code}"

    def one(self, method: str, values: dict) -> None:
        rng = self.rng
        cls = self.methods[method][0]
        kind = rng.random()
        if kind < 0.1:
            body = rng.randbytes(rng.randrange(64))
            msg_json = rng.choice(
                [None, '{"cloud": [1, 2]}', "[]", '{"params": {"numSamples": -1}}']
            )
        else:
            if kind < 0.55:
                msg = mutate(valid_request(self.service, method, rng), values, rng)
            else:
                msg = cls()
                try:
                    fill(msg, values)
                except (ValueError, TypeError, OverflowError):
                    msg = cls()
            body = msg.SerializeToString()
            msg_json = None
            if rng.random() < 0.5:
                try:
                    msg_json = json_format.MessageToJson(msg)
                except (ValueError, TypeError, json_format.Error):
                    msg_json = None
        transport = "grpc" if self.cases % 2 == 0 else "http"
        code = self.send(method, body, msg_json, transport)
        self.cases += 1
        self.codes[code] += 1
        bad = (
            code in SERVER_ERRORS_GRPC
            or (code.startswith("HTTP 5") and code not in ("HTTP 503", "HTTP 504"))
            or "without an error message" in code
            or "no answer" in code
        )
        if bad and len(self.server_errors) < 10:
            self.server_errors.append(
                {
                    "method": method,
                    "transport": transport,
                    "code": code,
                    "body": body,
                    "json": msg_json,
                }
            )
        elif bad:
            self.server_errors.append({"code": code})


def _case(fz: Fuzzer, method: str):
    def case(values: dict) -> None:
        fz.one(method, values)

    return case


def alive(http_url: str) -> bool:
    try:
        return httpx.get(http_url + "/healthz", timeout=10, trust_env=False).status_code == 200
    except httpx.HTTPError:
        return False


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(
        description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter
    )
    p.add_argument("--service", choices=sorted(SERVICES), required=True)
    p.add_argument("--cases", type=int, default=1000)
    p.add_argument("--seed", type=int, default=0)
    p.add_argument(
        "--schemathesis-cases",
        type=int,
        default=None,
        help="schemathesis cases against the OpenAPI document after the protobuf cases "
        "(default: a tenth of --cases, at least 20; 0 skips)",
    )
    p.add_argument("--json", action="store_true")
    p.add_argument("--save-failures", metavar="DIR", help="write the bodies that got 5xx")
    args = p.parse_args(argv)
    if not 1 <= args.cases <= 1_000_000:
        p.error("--cases must be in [1, 1000000]")
    flags = ("--representations", "15", "--threads", "1") if args.service == "detection" else ()
    t0 = time.perf_counter()
    crashes = 0
    with service_process(args.service, *flags) as svc:
        fz = Fuzzer(args.service, svc.grpc_address, svc.http_url, args.seed)
        # Passes over the RPCs until --cases are sent: a request without fields (GetState)
        # runs out of distinct inputs early, so later passes give its share to the others,
        # each pass from its own hypothesis seed (deterministic, not a repeat).
        open_methods = sorted(fz.methods)
        for pass_no in range(8):
            if fz.cases >= args.cases or not open_methods or crashes:
                break
            share = -(-(args.cases - fz.cases) // len(open_methods))
            for method in list(open_methods):
                before = fz.cases
                strategy = message_strategy(fz.methods[method][0].DESCRIPTOR)
                run = settings(
                    max_examples=min(share, args.cases - fz.cases),
                    database=None,
                    deadline=None,
                    suppress_health_check=list(HealthCheck),
                )(given(strategy)(_case(fz, method)))
                seed(args.seed * 1000 + pass_no)(run)()
                if fz.cases - before < share:
                    open_methods.remove(method)  # its input space is spent
                if not alive(svc.http_url):
                    crashes += 1
                    break
        schema_cases = (
            max(20, args.cases // 10)
            if args.schemathesis_cases is None
            else args.schemathesis_cases
        )
        schema_result = None
        if schema_cases > 0 and not crashes:
            from benchmarks.schema_fuzz import run_schemathesis

            schema_result = run_schemathesis(svc.http_url, schema_cases)
        if not alive(svc.http_url):
            crashes = max(crashes, 1)
    schema_errors = schema_result["server_errors"] if schema_result else 0
    result = {
        "service": args.service,
        "cases": fz.cases + (schema_result["cases"] if schema_result else 0),
        "server_errors": len(fz.server_errors) + schema_errors,
        "crashes": crashes,
        "protobuf_cases": fz.cases,
        "protobuf_server_errors": len(fz.server_errors),
        "schemathesis": schema_result,
        "codes": dict(fz.codes),
        "examples": [
            {k: e[k] for k in ("method", "transport", "code")} | {"body_hex": e["body"][:64].hex()}
            for e in fz.server_errors
            if "method" in e
        ][:5],
        "seconds": time.perf_counter() - t0,
    }
    if args.save_failures:
        from pathlib import Path

        out = Path(args.save_failures)
        out.mkdir(parents=True, exist_ok=True)
        for i, e in enumerate(x for x in fz.server_errors if "method" in x):
            (out / f"{i}_{e['method']}.bin").write_bytes(e["body"])
            if e["json"] is not None:
                (out / f"{i}_{e['method']}.json").write_text(e["json"])
    print(json.dumps(result) if args.json else json.dumps(result, indent=1))
    return 0 if not result["server_errors"] and not crashes else 1


if __name__ == "__main__":
    sys.exit(main())
