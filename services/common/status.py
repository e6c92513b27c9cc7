"""One mapping from the cores' exceptions to google.rpc.Status, gRPC codes and HTTP statuses.

Both transports build their error from the same ``ErrorReport`` so a caller reads the same
code, message, field violation and ErrorInfo reason over gRPC and over HTTP (Google's JSON
error body: {"error": {"code", "status", "message", "details"}}).
"""

from __future__ import annotations

import logging
from dataclasses import dataclass

import grpc
from google.protobuf import any_pb2, json_format
from google.rpc import code_pb2, error_details_pb2, status_pb2

from graspd.schema.errors import (
    DeadlineExceededError,
    FailedPreconditionError,
    InvalidArgumentError,
    RateLimitedError,
    ResourceExhaustedError,
    UnauthenticatedError,
    UnavailableError,
)

log = logging.getLogger("graspd.status")
DOMAIN = "graspd"


@dataclass(frozen=True)
class ErrorReport:
    grpc_code: grpc.StatusCode
    http_status: int
    reason: str
    message: str
    field: str | None = None
    problem: str | None = None  # the message without the field name, for the field violation

    def to_status(self) -> status_pb2.Status:
        details = []
        if self.field is not None:
            bad = error_details_pb2.BadRequest(
                field_violations=[
                    error_details_pb2.BadRequest.FieldViolation(
                        field=self.field, description=self.problem or self.message
                    )
                ]
            )
            details.append(_pack(bad))
        details.append(_pack(error_details_pb2.ErrorInfo(reason=self.reason, domain=DOMAIN)))
        return status_pb2.Status(
            code=self.grpc_code.value[0], message=self.message, details=details
        )

    def to_json(self) -> dict:
        status = self.to_status()
        return {
            "error": {
                "code": self.http_status,
                "status": code_pb2.Code.Name(status.code),
                "message": self.message,
                "details": [json_format.MessageToDict(d) for d in status.details],
            }
        }


def _pack(msg) -> any_pb2.Any:
    a = any_pb2.Any()
    a.Pack(msg)
    return a


def report_for(exc: BaseException) -> ErrorReport:
    """The report for an exception a core or adapter raised; unknown ones become INTERNAL."""
    if isinstance(exc, ResourceExhaustedError):
        return ErrorReport(
            grpc.StatusCode.RESOURCE_EXHAUSTED, 413, exc.reason, str(exc), exc.field, exc.problem
        )
    if isinstance(exc, InvalidArgumentError):
        return ErrorReport(
            grpc.StatusCode.INVALID_ARGUMENT, 400, exc.reason, str(exc), exc.field, exc.problem
        )
    if isinstance(exc, RateLimitedError):
        return ErrorReport(grpc.StatusCode.RESOURCE_EXHAUSTED, 429, exc.reason, str(exc))
    if isinstance(exc, DeadlineExceededError):
        return ErrorReport(grpc.StatusCode.DEADLINE_EXCEEDED, 504, exc.reason, str(exc))
    if isinstance(exc, UnavailableError):
        return ErrorReport(grpc.StatusCode.UNAVAILABLE, 503, exc.reason, str(exc))
    if isinstance(exc, FailedPreconditionError):
        return ErrorReport(grpc.StatusCode.FAILED_PRECONDITION, 409, exc.reason, str(exc))
    if isinstance(exc, UnauthenticatedError):
        return ErrorReport(grpc.StatusCode.UNAUTHENTICATED, 401, exc.reason, str(exc))
    log.exception("internal error", exc_info=exc)
    return ErrorReport(
        grpc.StatusCode.INTERNAL, 500, "INTERNAL", f"internal error: {type(exc).__name__}"
    )
