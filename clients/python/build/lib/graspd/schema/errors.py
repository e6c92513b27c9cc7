"""Errors the cores raise; the transport adapters map them to google.rpc.Status codes.

A core never raises a bare numpy or open3d error for bad input: it raises one of these, naming
the argument (a field path such as ``points`` or ``hand.outer_diameter``) and the problem, so the
gRPC layer can fill a BadRequest field violation and HTTP a 400 body with the same text.
"""

from __future__ import annotations


class InvalidArgumentError(ValueError):
    """An argument a caller sent is malformed; maps to INVALID_ARGUMENT / HTTP 400."""

    reason = "INVALID_ARGUMENT"

    def __init__(self, field: str, problem: str) -> None:
        self.field = field
        self.problem = problem
        super().__init__(f"{field}: {problem}")


class ResourceExhaustedError(InvalidArgumentError):
    """The input is well formed but larger than the server allows; RESOURCE_EXHAUSTED / 413."""

    reason = "RESOURCE_EXHAUSTED"


class RateLimitedError(RuntimeError):
    """More requests than the configured rate; RESOURCE_EXHAUSTED / 429."""

    reason = "RATE_LIMITED"


class DeadlineExceededError(RuntimeError):
    """The caller's deadline passed before the work finished; DEADLINE_EXCEEDED / 504."""

    reason = "DEADLINE_EXCEEDED"


class UnavailableError(RuntimeError):
    """The service cannot answer yet (model loading, shutting down); UNAVAILABLE / 503."""

    reason = "UNAVAILABLE"


class FailedPreconditionError(RuntimeError):
    """The system is not in a state the call needs (e.g. another client drives the robot);
    FAILED_PRECONDITION / 409."""

    reason = "FAILED_PRECONDITION"


class UnauthenticatedError(RuntimeError):
    """The call carries no valid credentials; UNAUTHENTICATED / 401."""

    reason = "UNAUTHENTICATED"
