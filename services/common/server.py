"""Server bootstrap shared by the three services: one core, two transports.

A service is described once (ServiceDef: its methods with request/response classes, HTTP
paths and a handler taking the request message and a Deadline). From that description this
module serves:

- gRPC on a thread pool, with grpc.health.v1 health checking, reflection, message limits
  (default 100 MiB; gRPC's own default is 4 MiB), the caller's deadline passed to the handler,
  and errors as google.rpc.Status (BadRequest field violation + ErrorInfo reason);
- HTTP with FastAPI/uvicorn: POST (or GET) on the method's path taking protobuf's JSON mapping
  or application/x-protobuf, answering in the format the Accept header asks for (JSON by
  default); the X-Server-Timeout header (seconds) is the HTTP deadline; /healthz (alive),
  /readyz (start-up done), /metrics (Prometheus), /docs and /openapi.json with the message
  schemas generated from the .proto descriptors. A method may take other HTTP bodies too
  (Method.body_formats: e.g. detection's point-cloud files), each decoded into its request
  message under the same size limits, admission and error mapping.

Requests are parsed inside the handler wrapper (gRPC gets raw bytes), so a malformed body is
INVALID_ARGUMENT / 400, never an INTERNAL error from a deserializer.
"""

from __future__ import annotations

import functools
import gc
import hmac
import json
import logging
import math
import os
import signal
import sys
import threading
import time
from collections.abc import Callable, Mapping
from concurrent import futures
from dataclasses import dataclass, field
from importlib import metadata
from pathlib import Path

import grpc
import uvicorn
from fastapi import FastAPI, Request, Response
from fastapi.concurrency import run_in_threadpool
from google.protobuf import json_format
from google.protobuf.message import DecodeError, Message
from grpc_health.v1 import health, health_pb2, health_pb2_grpc
from grpc_reflection.v1alpha import reflection
from grpc_status import rpc_status
from prometheus_client import CONTENT_TYPE_LATEST, generate_latest
from pydantic import Field
from pydantic_settings import BaseSettings, SettingsConfigDict

from graspd.schema.errors import (
    InvalidArgumentError,
    RateLimitedError,
    ResourceExhaustedError,
    UnauthenticatedError,
    UnavailableError,
)
from graspd.schema.machine import git_commit
from graspd.v1 import info_pb2
from services.common.deadline import Deadline
from services.common.metrics import ServiceMetrics
from services.common.openapi import message_schemas
from services.common.status import report_for

log = logging.getLogger("graspd.server")
PROTOBUF = "application/x-protobuf"
MiB = 1024 * 1024
# ServerSettings.max_request_memory_mb's default (a service may only narrow its range)
MAX_REQUEST_MEMORY_MB = 2048.0
LOOPBACK = ("127.0.0.1", "localhost", "::1")


class ServerSettings(BaseSettings):
    """Flags and environment variables every service takes (GRASPD_<SERVICE>_<NAME>)."""

    model_config = SettingsConfigDict(extra="ignore")

    host: str = "127.0.0.1"
    grpc_port: int = 0
    http_port: int = 0
    grpc_workers: int = 8
    max_message_bytes: int = 100 * MiB
    shutdown_grace_s: float = 10.0
    # After SIGTERM, health reports NOT_SERVING (and new calls get UNAVAILABLE) for this long
    # before the ports close, so load balancers and clients see it; calls in flight go on.
    shutdown_delay_s: float = 1.0
    log_level: str = "info"
    # A bearer token every RPC must carry (gRPC metadata or HTTP header
    # "authorization: Bearer <token>"); health, readiness, metrics and docs stay open.
    token: str | None = None
    # Requests per second over all callers (token bucket, burst = 2 s worth); 0: unlimited.
    rate_limit_rps: float = 0.0
    # The longest any call may run: a call with no deadline, or a later one, gets this one
    # (DEADLINE_EXCEEDED when it passes), so no call runs unbounded.
    max_request_s: float = Field(default=300.0, gt=0.0)
    # Working memory one call may use above the idle process (models loaded); a core that
    # cannot stay under it answers RESOURCE_EXHAUSTED naming the field that made it too big.
    max_request_memory_mb: float = Field(default=MAX_REQUEST_MEMORY_MB, gt=0.0)
    # Request bodies running or waiting for a slot at once; a call that would pass it is
    # UNAVAILABLE (retry) before its body is parsed, so waiting calls cannot hold unbounded
    # memory (their decoded copies take a few times their body).
    max_in_flight_mb: float = Field(default=256.0, gt=0.0)


# (body, the content-type header with its parameters, query parameters) -> request message
BodyDecoder = Callable[[bytes, str, Mapping[str, list[str]]], Message]


@dataclass(frozen=True)
class BodyFormat:
    """HTTP request bodies a method takes besides protobuf's JSON mapping and binary protobuf
    (a file as it is, with options as query parameters). ``decode`` turns one into the
    method's request message; it runs where a JSON body would be parsed, after the size limit
    and admission, and raises InvalidArgumentError naming the parameter at fault."""

    content_types: tuple[str, ...]
    decode: BodyDecoder
    # OpenAPI: requestBody content entries (by content type) and query parameter objects.
    openapi_content: Mapping[str, dict] = field(default_factory=dict)
    openapi_parameters: tuple[dict, ...] = ()
    description: str = ""


@dataclass(frozen=True)
class Method:
    name: str
    request_cls: type[Message]
    response_cls: type[Message]
    handler: Callable[[Message, Deadline], Message]
    http_path: str
    http_method: str = "POST"
    summary: str = ""
    needs_ready: bool = True
    body_formats: tuple[BodyFormat, ...] = ()

    def body_format(self, content_type: str) -> BodyFormat | None:
        """The BodyFormat taking this media type (no parameters, lower case), if any."""
        for f in self.body_formats:
            if content_type in f.content_types:
                return f
        return None


@dataclass
class ServiceDef:
    full_name: str  # graspd.v1.DetectionService
    short_name: str  # detection
    methods: list[Method]
    # Runs in a background thread at start; the service is ready when it returns.
    startup: Callable[[], None] = lambda: None
    description: str = ""
    extra_http: Callable[[FastAPI], None] | None = None
    # Refuse to listen beyond loopback without a token (the robot: its calls move an arm).
    token_required_beyond_loopback: bool = False
    ready: threading.Event = field(default_factory=threading.Event)
    startup_error: BaseException | None = None
    # The model it runs, for GetServerInfo (detection: one line per loaded network).
    describe_model: Callable[[], str] | None = None


def _parse(cls: type[Message], body: bytes, json_body: bool) -> Message:
    msg = cls()
    try:
        if json_body:
            json_format.Parse(body.decode("utf-8") if body else "{}", msg)
        else:
            msg.ParseFromString(body)
    except (json_format.ParseError, DecodeError, UnicodeDecodeError, RecursionError) as exc:
        kind = "JSON" if json_body else "protobuf"
        raise InvalidArgumentError(
            "body", f"is not a valid {kind} {cls.DESCRIPTOR.full_name}: {exc}"
        ) from exc
    return msg


class ServiceServer:
    """Both transports of one service; start() binds, stop() drains."""

    def __init__(self, service: ServiceDef, settings: ServerSettings) -> None:
        self.service = service
        self.settings = settings
        self.metrics = ServiceMetrics(service.short_name)
        self.health = health.HealthServicer(experimental_non_blocking=True)
        self._grpc: grpc.Server | None = None
        self._uvicorn: uvicorn.Server | None = None
        self._http_thread: threading.Thread | None = None
        self._stopping = threading.Event()
        self.grpc_port = 0
        self.http_port = 0
        self.on_stop: Callable[[], None] | None = None  # releases the core (after draining)
        self._in_flight = 0
        self._in_flight_lock = threading.Lock()
        self._in_flight_bytes = 0
        self._heavy_call_ended = False  # the last call over HEAVY_CALL_S: release its memory
        rps = settings.rate_limit_rps
        self._bucket = TokenBucket(rps, 2.0 * rps) if rps > 0 else None
        self._info_method = Method(
            "GetServerInfo",
            info_pb2.GetServerInfoRequest,
            info_pb2.GetServerInfoResponse,
            lambda request, deadline: self.server_info(),
            "/v1/info",
            http_method="GET",
            summary="Which service this is: version, commit, settings, model",
            needs_ready=False,
        )
        self.app = self._build_app()

    # -- lifecycle --------------------------------------------------------------------------

    def start(self, wait_ready: bool = False, timeout_s: float = 120.0) -> ServiceServer:
        s = self.settings
        if self.service.token_required_beyond_loopback and not s.token and s.host not in LOOPBACK:
            raise PermissionError(
                f"the {self.service.short_name} service listens on {s.host}, beyond loopback: "
                f"set a bearer token (--token or GRASPD_{self.service.short_name.upper()}_TOKEN)"
            )
        self._set_health(False)
        opts = [
            ("grpc.max_receive_message_length", s.max_message_bytes),
            ("grpc.max_send_message_length", s.max_message_bytes),
            ("grpc.so_reuseport", 0),
        ]
        self._grpc = grpc.server(
            futures.ThreadPoolExecutor(
                max_workers=s.grpc_workers, thread_name_prefix=f"{self.service.short_name}-grpc"
            ),
            options=opts,
        )
        self._grpc.add_generic_rpc_handlers((self._grpc_handlers(), self._info_handler()))
        health_pb2_grpc.add_HealthServicer_to_server(self.health, self._grpc)
        reflection.enable_server_reflection(
            (
                self.service.full_name,
                INFO_SERVICE,
                health_pb2.DESCRIPTOR.services_by_name["Health"].full_name,
                reflection.SERVICE_NAME,
            ),
            self._grpc,
        )
        self.grpc_port = self._grpc.add_insecure_port(f"{s.host}:{s.grpc_port}")
        if self.grpc_port == 0:
            raise OSError(f"cannot bind gRPC on {s.host}:{s.grpc_port}")
        self._grpc.start()
        config = uvicorn.Config(
            self.app,
            host=s.host,
            port=s.http_port,
            log_level="warning",
            lifespan="off",
            access_log=False,
            timeout_graceful_shutdown=math.ceil(s.shutdown_grace_s),
        )
        self._uvicorn = uvicorn.Server(config)
        self._http_thread = threading.Thread(
            target=self._uvicorn.run, name=f"{self.service.short_name}-http", daemon=True
        )
        self._http_thread.start()
        t0 = time.monotonic()
        while not self._uvicorn.started:
            failure = None
            if not self._http_thread.is_alive():
                failure = OSError(f"cannot bind HTTP on {s.host}:{s.http_port}")
            elif time.monotonic() - t0 > 30:
                failure = TimeoutError("HTTP server did not start in 30 s")
            if failure is not None:
                self._grpc.stop(0)  # do not leave half a server listening
                raise failure
            time.sleep(0.01)
        self.http_port = self._uvicorn.servers[0].sockets[0].getsockname()[1]
        threading.Thread(target=self._run_startup, name="startup", daemon=True).start()
        log.info(
            "%s listening: grpc %s:%d http %s:%d",
            self.service.short_name,
            s.host,
            self.grpc_port,
            s.host,
            self.http_port,
        )
        if wait_ready:
            self.wait_ready(timeout_s)
        return self

    def wait_ready(self, timeout_s: float = 120.0) -> None:
        t0 = time.monotonic()
        while not self.service.ready.wait(0.05):
            if self.service.startup_error is not None:
                raise RuntimeError(
                    f"{self.service.short_name} start-up failed: {self.service.startup_error}"
                ) from self.service.startup_error
            if time.monotonic() - t0 > timeout_s:
                raise TimeoutError(f"{self.service.short_name} not ready after {timeout_s} s")

    def _run_startup(self) -> None:
        try:
            self.service.startup()
        except BaseException as exc:  # reported by /readyz, wait_ready and the process exit
            log.error("%s start-up failed: %s", self.service.short_name, exc)
            self.service.startup_error = exc
            return
        self.service.ready.set()
        self.metrics.ready.labels(self.service.short_name).set(1)
        if not self._stopping.is_set():
            self._set_health(True)

    def _set_health(self, serving: bool) -> None:
        st = (
            health_pb2.HealthCheckResponse.SERVING
            if serving
            else health_pb2.HealthCheckResponse.NOT_SERVING
        )
        self.health.set("", st)
        self.health.set(self.service.full_name, st)

    def stop(self, grace_s: float | None = None) -> None:
        """Health NOT_SERVING first, then stop taking calls and let in-flight ones finish."""
        grace = self.settings.shutdown_grace_s if grace_s is None else grace_s
        self._stopping.set()
        self._set_health(False)
        if grace_s is None and self.settings.shutdown_delay_s > 0:
            time.sleep(self.settings.shutdown_delay_s)
        if self._uvicorn is not None:
            self._uvicorn.should_exit = True
        if self._grpc is not None:
            self._grpc.stop(grace).wait()
        if self._http_thread is not None:
            self._http_thread.join(grace + 5)
        http_done = self._http_thread is None or not self._http_thread.is_alive()
        if self.on_stop is not None and http_done:
            # Only once no HTTP call can still be using the core (the thread is a daemon: a
            # call stuck past the grace dies with the process instead).
            self.on_stop()
            self.on_stop = None

    def __enter__(self) -> ServiceServer:
        return self

    def __exit__(self, *exc: object) -> None:
        self.stop(1.0)

    @property
    def grpc_address(self) -> str:
        return f"{self.settings.host}:{self.grpc_port}"

    @property
    def http_url(self) -> str:
        return f"http://{self.settings.host}:{self.http_port}"

    # -- shared call path ------------------------------------------------------------------

    def _call(
        self,
        method: Method,
        body: bytes,
        json_body: bool,
        deadline: Deadline,
        authorization: str | None = None,
        decode: Callable[[bytes], Message] | None = None,
    ) -> Message:
        """Check access and admission, parse ``body`` (JSON or binary protobuf, or through
        ``decode`` for a method's other body formats), run the handler."""
        token = self.settings.token
        if token and not hmac.compare_digest(
            (authorization or "").encode(), f"Bearer {token}".encode()
        ):
            raise UnauthenticatedError(
                "this service needs 'authorization: Bearer <token>'"
                + (": the token does not match" if authorization else "")
            )
        if self._bucket is not None and not self._bucket.take():
            raise RateLimitedError(
                f"more than {self.settings.rate_limit_rps:g} requests per second; retry later"
            )
        if method.needs_ready and not self.service.ready.is_set():
            why = self.service.startup_error
            raise UnavailableError(
                f"{self.service.short_name} is not ready"
                + (f": start-up failed: {why}" if why else ": still starting")
            )
        if self._stopping.is_set():
            raise UnavailableError(f"{self.service.short_name} is shutting down")
        if self._heavy_call_ended:
            # What the last heavy call still held while its answer or error was on its way out
            # (a failed call's traceback keeps its frames' arrays) is freed before this one
            # allocates. Light calls skip it: a full collection costs about 0.1 s.
            self._heavy_call_ended = False
            release_free_memory()
        size = len(body)
        cap = self.settings.max_in_flight_mb * MiB
        with self._in_flight_lock:
            if self._in_flight_bytes and self._in_flight_bytes + size > cap:
                # Shed load before the body is parsed: every call waiting for a slot holds
                # its decoded request, which the per-call budget does not count. A call is
                # always admitted when none is in flight (max_message_bytes bounds it).
                raise UnavailableError(
                    f"{self.service.short_name} holds {self._in_flight_bytes / MiB:.0f} MiB of "
                    f"requests in flight; this one's {size / MiB:.1f} MiB would pass its "
                    f"limit (--max-in-flight-mb {self.settings.max_in_flight_mb:g}): retry later"
                )
            self._in_flight += 1
            self._in_flight_bytes += size
        t0 = time.monotonic()
        try:
            request = decode(body) if decode else _parse(method.request_cls, body, json_body)
            deadline = deadline.capped(self.settings.max_request_s)
            return method.handler(request, deadline)
        finally:
            with self._in_flight_lock:
                self._in_flight -= 1
                self._in_flight_bytes -= size
            if time.monotonic() - t0 > HEAVY_CALL_S:
                self._heavy_call_ended = True
                release_free_memory()

    @property
    def calls_in_flight(self) -> int:
        """Handlers running now (either transport)."""
        with self._in_flight_lock:
            return self._in_flight

    # -- gRPC ------------------------------------------------------------------------------

    def _grpc_handlers(self) -> grpc.GenericRpcHandler:
        handlers = {
            m.name: grpc.unary_unary_rpc_method_handler(
                self._grpc_fn(m),
                request_deserializer=None,  # raw bytes: parsed in _call
                response_serializer=lambda msg: msg.SerializeToString(),
            )
            for m in self.service.methods
        }
        return grpc.method_handlers_generic_handler(self.service.full_name, handlers)

    def _info_handler(self) -> grpc.GenericRpcHandler:
        m = self._info_method
        handler = grpc.unary_unary_rpc_method_handler(
            self._grpc_fn(m),
            request_deserializer=None,
            response_serializer=lambda msg: msg.SerializeToString(),
        )
        return grpc.method_handlers_generic_handler(INFO_SERVICE, {m.name: handler})

    def server_info(self) -> info_pb2.GetServerInfoResponse:
        """This service's version, commit, effective settings (secrets left out) and model."""
        settings = self.settings.model_dump(mode="json")
        for key in settings:
            if "token" in key and settings[key]:
                settings[key] = "(set)"
        out = info_pb2.GetServerInfoResponse(
            service=self.service.short_name,
            version=_services_version(),
            commit=_commit(),
        )
        out.settings.update(settings)
        if self.service.describe_model is not None and self.service.ready.is_set():
            out.model = self.service.describe_model()
        return out

    def _grpc_fn(self, method: Method) -> Callable:
        gauge = self.metrics.in_flight.labels(self.service.short_name)

        def fn(request: bytes, context: grpc.ServicerContext) -> Message:
            t0 = time.perf_counter()
            gauge.inc()
            code = "OK"
            try:
                auth = dict(context.invocation_metadata()).get("authorization")
                deadline = Deadline.after(context.time_remaining())
                return self._call(method, request, False, deadline, auth)
            except Exception as exc:
                report = report_for(exc)
                code = report.grpc_code.name
                context.abort_with_status(rpc_status.to_status(report.to_status()))
            finally:
                gauge.dec()
                self.metrics.observe(method.name, "grpc", code, time.perf_counter() - t0)

        return fn

    # -- HTTP ------------------------------------------------------------------------------

    def _build_app(self) -> FastAPI:
        svc = self.service
        app = FastAPI(
            title=f"graspd {svc.short_name} service",
            version="v1",
            description=svc.description
            + "\n\nEvery method takes protobuf's JSON mapping (application/json) or binary "
            "protobuf (application/x-protobuf) and answers in the format the Accept header "
            "asks for. X-Server-Timeout (seconds) sets the deadline. Errors use Google's JSON "
            "error body with the same code, message and field violation as gRPC.",
        )
        for m in (*svc.methods, self._info_method):
            self._add_route(app, m)

        @app.get("/healthz", summary="Liveness: the process answers")
        def healthz() -> dict:
            return {"status": "ok"}

        @app.get("/readyz", summary="Readiness: start-up (e.g. model loading) finished")
        def readyz() -> Response:
            if svc.ready.is_set() and not self._stopping.is_set():
                return Response('{"status":"ready"}', media_type="application/json")
            why = "shutting down" if self._stopping.is_set() else "starting"
            if svc.startup_error is not None:
                why = f"start-up failed: {svc.startup_error}"
            return Response(
                json.dumps({"status": "not ready", "reason": why}),
                status_code=503,
                media_type="application/json",
            )

        @app.get("/metrics", summary="Prometheus metrics")
        def metrics() -> Response:
            return Response(generate_latest(self.metrics.registry), media_type=CONTENT_TYPE_LATEST)

        if svc.extra_http is not None:
            svc.extra_http(app)
        methods = (*svc.methods, self._info_method)
        schemas = message_schemas(
            [m.request_cls.DESCRIPTOR for m in methods]
            + [m.response_cls.DESCRIPTOR for m in methods]
        )
        base_openapi = app.openapi

        def openapi() -> dict:
            if app.openapi_schema is None:
                doc = base_openapi()
                doc.setdefault("components", {}).setdefault("schemas", {}).update(schemas)
                app.openapi_schema = doc
            return app.openapi_schema

        app.openapi = openapi  # type: ignore[method-assign]
        return app

    def _add_route(self, app: FastAPI, method: Method) -> None:
        limit = self.settings.max_message_bytes
        gauge = self.metrics.in_flight.labels(self.service.short_name)
        req_name = method.request_cls.DESCRIPTOR.full_name
        resp_name = method.response_cls.DESCRIPTOR.full_name

        async def endpoint(request: Request) -> Response:
            t0 = time.perf_counter()
            header = request.headers.get("content-type", "application/json")
            ctype = header.split(";")[0].strip().lower()
            accept = request.headers.get("accept", "")
            wants_proto = PROTOBUF in accept or (ctype == PROTOBUF and "json" not in accept)
            code = 200
            gauge.inc()
            try:
                deadline = _http_deadline(request)
                declared = request.headers.get("content-length")
                if declared is not None and declared.isdigit() and int(declared) > limit:
                    raise ResourceExhaustedError(
                        "body", f"{declared} bytes exceed this server's limit of {limit}"
                    )
                body = b""
                async for chunk in request.stream():
                    body += chunk
                    if len(body) > limit:
                        raise ResourceExhaustedError(
                            "body", f"more than {limit} bytes exceed this server's limit"
                        )
                other = method.body_format(ctype) if request.method == "POST" else None
                if (
                    other is None
                    and ctype not in ("application/json", PROTOBUF, "")
                    and request.method == "POST"
                ):
                    takes = ", ".join(
                        ["application/json", PROTOBUF]
                        + [t for f in method.body_formats for t in f.content_types]
                    )
                    raise InvalidArgumentError(
                        "content-type", f"must be one of {takes}, got {ctype!r}"
                    )
                decode = None
                if other is not None:
                    query: dict[str, list[str]] = {}
                    for key, value in request.query_params.multi_items():
                        query.setdefault(key, []).append(value)
                    decode = functools.partial(_decode_other, other, header=header, query=query)
                json_body = ctype != PROTOBUF
                auth = request.headers.get("authorization")
                reply = await run_in_threadpool(
                    self._call, method, body, json_body, deadline, auth, decode
                )
                if wants_proto:
                    return Response(reply.SerializeToString(), media_type=PROTOBUF)
                return Response(
                    json_format.MessageToJson(reply, indent=None), media_type="application/json"
                )
            except Exception as exc:
                report = report_for(exc)
                code = report.http_status
                return Response(
                    json.dumps(report.to_json()),
                    status_code=report.http_status,
                    media_type="application/json",
                )
            finally:
                gauge.dec()
                self.metrics.observe(method.name, "http", str(code), time.perf_counter() - t0)

        body_doc = {
            "required": method.http_method == "POST",
            "content": {
                "application/json": {"schema": {"$ref": f"#/components/schemas/{req_name}"}},
                PROTOBUF: {"schema": {"type": "string", "format": "binary"}},
            },
        }
        parameters: list[dict] = []
        for f in method.body_formats:
            body_doc["content"].update(f.openapi_content)
            parameters += [p for p in f.openapi_parameters if p not in parameters]
            if f.description:
                body_doc["description"] = (
                    body_doc.get("description", "") + "\n\n" + f.description
                ).strip()
        app.add_api_route(
            method.http_path,
            endpoint,
            methods=[method.http_method],
            summary=method.summary or method.name,
            name=f"{self.service.full_name}.{method.name}",
            openapi_extra={
                **({"requestBody": body_doc} if method.http_method == "POST" else {}),
                **({"parameters": parameters} if parameters else {}),
                "responses": {
                    "200": {
                        "description": resp_name,
                        "content": {
                            "application/json": {
                                "schema": {"$ref": f"#/components/schemas/{resp_name}"}
                            },
                            PROTOBUF: {"schema": {"type": "string", "format": "binary"}},
                        },
                    },
                    "400": {"description": "INVALID_ARGUMENT: the message names the field"},
                    "413": {"description": "RESOURCE_EXHAUSTED: the input is too large"},
                    "503": {"description": "UNAVAILABLE: starting or shutting down"},
                    "504": {"description": "DEADLINE_EXCEEDED"},
                },
            },
        )


def _decode_other(
    fmt: BodyFormat, body: bytes, header: str, query: Mapping[str, list[str]]
) -> Message:
    return fmt.decode(body, header, query)


class TokenBucket:
    """Thread-safe token bucket: ``rate`` tokens a second, at most ``burst`` saved."""

    def __init__(self, rate: float, burst: float) -> None:
        self.rate, self.burst = rate, max(1.0, burst)
        self.tokens = self.burst
        self.t = time.monotonic()
        self.lock = threading.Lock()

    def take(self) -> bool:
        with self.lock:
            now = time.monotonic()
            self.tokens = min(self.burst, self.tokens + (now - self.t) * self.rate)
            self.t = now
            if self.tokens >= 1.0:
                self.tokens -= 1.0
                return True
            return False


def _malloc_trim():
    try:
        import ctypes

        return ctypes.CDLL("libc.so.6").malloc_trim
    except (OSError, AttributeError):  # not glibc
        return None


_MALLOC_TRIM = _malloc_trim() if sys.platform.startswith("linux") else None


HEAVY_CALL_S = 0.5  # calls longer than this have their memory released after them


def release_free_memory() -> None:
    """Collect cycles and give the heap's free pages back to the system after a heavy call.
    glibc keeps what a call freed in its arenas, so without this the resident size after a few
    large requests stayed at the sum of their peaks (measured: 2.1 GiB above idle after ten
    requests that each stayed under a 2 GiB budget), and a budget per request would not bound
    the process."""
    gc.collect()  # a failed call's traceback holds its frames' arrays in a reference cycle
    if _MALLOC_TRIM is not None:
        _MALLOC_TRIM(0)


def _http_deadline(request: Request) -> Deadline:
    raw = request.headers.get("x-server-timeout")
    if raw is None:
        return Deadline()
    try:
        seconds = float(raw)
    except ValueError:
        raise InvalidArgumentError("X-Server-Timeout", f"must be seconds, got {raw!r}") from None
    if not seconds > 0 or seconds != seconds:
        raise InvalidArgumentError("X-Server-Timeout", f"must be positive, got {raw!r}")
    return Deadline.after(seconds)


def serve_forever(server: ServiceServer) -> int:
    """Run until SIGTERM/SIGINT, then drain; exit status 1 if start-up failed."""
    done = threading.Event()

    def on_signal(signum: int, _frame: object) -> None:
        log.info("signal %d: draining", signum)
        done.set()

    signal.signal(signal.SIGTERM, on_signal)
    signal.signal(signal.SIGINT, on_signal)
    while not done.wait(0.2):
        if server.service.startup_error is not None:
            server.stop(0)
            return 1
    server.stop()
    stuck = server.calls_in_flight
    if stuck:
        # A call still running after the grace period holds a gRPC worker thread, which the
        # interpreter joins at exit: the process would never end (seen after a SIGTERM during
        # fuzzing). The drain is over, so leave without waiting for it.
        log.warning("%d call(s) still running after the grace period: exiting anyway", stuck)
        logging.shutdown()
        sys.stdout.flush()
        sys.stderr.flush()
        os._exit(0)
    return 0


INFO_SERVICE = info_pb2.DESCRIPTOR.services_by_name["InfoService"].full_name


@functools.cache
def _services_version() -> str:
    try:
        return metadata.version("graspd-services")
    except metadata.PackageNotFoundError:
        return ""


@functools.cache
def _commit() -> str:
    return git_commit(Path(__file__).resolve().parent) or ""
