"""Generic unary clients over gRPC and HTTP with one error type (GraspdError), used by every
service client in the SDK."""

from __future__ import annotations

from typing import ClassVar

from google.protobuf.message import Message

from graspd.schema.status import bad_request_field

PROTOBUF = "application/x-protobuf"
MAX_MESSAGE_BYTES = 100 * 1024 * 1024


class GraspdError(Exception):
    """A call the server refused or could not finish: code is the gRPC status name
    (INVALID_ARGUMENT, RESOURCE_EXHAUSTED, DEADLINE_EXCEEDED, UNAVAILABLE, ...), field the
    request field a BadRequest violation names."""

    def __init__(
        self, code: str, message: str, field: str | None = None, http_status: int | None = None
    ) -> None:
        super().__init__(f"{code}: {message}")
        self.code = code
        self.message = message
        self.field = field
        self.http_status = http_status


class GrpcTransport:
    def __init__(self, address: str, service_full_name: str, metadata=None) -> None:
        import grpc

        options = [
            ("grpc.max_receive_message_length", MAX_MESSAGE_BYTES),
            ("grpc.max_send_message_length", MAX_MESSAGE_BYTES),
        ]
        if "," in address:
            # Several replicas ("ipv4:127.0.0.1:P1,127.0.0.1:P2"): client-side round-robin.
            options.append(("grpc.lb_policy_name", "round_robin"))
            if not address.startswith("ipv4:"):
                address = "ipv4:" + address
        elif address.startswith("dns:"):
            # A name with several addresses (a headless Kubernetes Service, docker/k8s/):
            # round-robin over all of them, not every call to the first.
            options.append(("grpc.lb_policy_name", "round_robin"))
        self.channel = grpc.insecure_channel(address, options=options)
        self.service = service_full_name
        self.metadata = metadata
        self._calls: dict[str, object] = {}

    def call(
        self,
        method: str,
        request: Message,
        response_cls: type[Message],
        timeout_s,
        service: str | None = None,
    ):
        import grpc

        path = f"/{service or self.service}/{method}"
        fn = self._calls.get(path)
        if fn is None:
            fn = self.channel.unary_unary(
                path,
                request_serializer=lambda m: m.SerializeToString(),
                response_deserializer=response_cls.FromString,
            )
            self._calls[path] = fn
        try:
            return fn(request, timeout=timeout_s, metadata=self.metadata)
        except grpc.RpcError as exc:
            trailers = exc.trailing_metadata() if hasattr(exc, "trailing_metadata") else None
            field = bad_request_field(trailers)
            raise GraspdError(exc.code().name, exc.details() or "", field) from None

    def close(self) -> None:
        self.channel.close()


class HttpTransport:
    def __init__(self, url: str, headers: dict[str, str] | None = None) -> None:
        import httpx

        self.client = httpx.Client(base_url=url.rstrip("/"), timeout=None, trust_env=False)
        self.headers = headers or {}

    def call(
        self,
        path: str,
        request: Message,
        response_cls: type[Message],
        timeout_s,
        http_method: str = "POST",
    ):
        headers = {"content-type": PROTOBUF, "accept": PROTOBUF, **self.headers}
        if timeout_s is not None:
            headers["x-server-timeout"] = f"{timeout_s:.3f}"
        import httpx

        try:
            r = self.client.request(
                http_method,
                path,
                content=request.SerializeToString() if http_method == "POST" else None,
                headers=headers,
                timeout=None if timeout_s is None else timeout_s + 5.0,
            )
        except httpx.TimeoutException as exc:
            raise GraspdError("DEADLINE_EXCEEDED", f"no answer in time: {exc}") from None
        except httpx.TransportError as exc:  # refused, reset: the service is down
            raise GraspdError("UNAVAILABLE", f"{type(exc).__name__}: {exc}") from None
        if r.status_code != 200:
            try:
                err = r.json()["error"]
                if not isinstance(err, dict) or "message" not in err:
                    raise KeyError("message")
            except (ValueError, KeyError, TypeError):
                raise GraspdError("UNKNOWN", r.text[:500], http_status=r.status_code) from None
            field = None
            for d in err.get("details", []):
                for v in d.get("fieldViolations", []):
                    field = v.get("field")
            raise GraspdError(err.get("status", "UNKNOWN"), err["message"], field, r.status_code)
        out = response_cls()
        out.ParseFromString(r.content)
        return out

    def close(self) -> None:
        self.client.close()


class ServiceClient:
    """Base of the SDK's clients: ``address`` is host:port (gRPC) or an http:// URL."""

    service_full_name = ""
    http_paths: ClassVar[dict[str, str]] = {}

    def __init__(self, address: str, timeout_s: float | None = 60.0, token: str | None = None):
        self.address = address
        self.timeout_s = timeout_s
        self.transport = "http" if address.startswith(("http://", "https://")) else "grpc"
        if self.transport == "http":
            headers = {"authorization": f"Bearer {token}"} if token else None
            self._t = HttpTransport(address, headers)
        else:
            md = (("authorization", f"Bearer {token}"),) if token else None
            self._t = GrpcTransport(address, self.service_full_name, md)

    def _call(self, method: str, request: Message, response_cls, timeout_s=None):
        t = self.timeout_s if timeout_s is None else timeout_s
        if self.transport == "http":
            return self._t.call(self.http_paths[method], request, response_cls, t)
        return self._t.call(method, request, response_cls, t)

    def server_info(self, timeout_s: float | None = None):
        """What the service is: version, commit, effective settings (secrets left out) and
        model (graspd.v1.InfoService, which every graspd service serves)."""
        from graspd.v1 import info_pb2

        t = self.timeout_s if timeout_s is None else timeout_s
        response_cls = info_pb2.GetServerInfoResponse
        if self.transport == "http":
            return self._t.call("/v1/info", info_pb2.GetServerInfoRequest(), response_cls, t, "GET")
        service = info_pb2.DESCRIPTOR.services_by_name["InfoService"].full_name
        return self._t.call(
            "GetServerInfo", info_pb2.GetServerInfoRequest(), response_cls, t, service
        )

    def close(self) -> None:
        self._t.close()

    def __enter__(self):
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()
