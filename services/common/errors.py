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
