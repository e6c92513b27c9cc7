"""Schemathesis against a running service's OpenAPI document (part of benchmarks.fuzz).

Every operation of /openapi.json gets cases generated from its JSON schema by schemathesis,
alternately conforming (positive) and violating it (negative), sent over HTTP/JSON to the
live server. A server error is a 5xx other than 503/504 (overload and deadline are answers),
a 4xx without the documented error body, or no answer within the call's timeout.
"""

from __future__ import annotations

import json
from collections import Counter

import requests
import schemathesis
from hypothesis import HealthCheck, given, settings
from hypothesis.errors import Unsatisfiable
from schemathesis import GenerationMode

TIMEOUT_S = 35.0  # the server's deadline is 30 s (x-server-timeout)


def _bad(status: int, body: bytes) -> bool:
    if status >= 500:
        return status not in (503, 504)
    if status >= 400:
        try:
            return not json.loads(body)["error"]["message"]
        except (ValueError, KeyError, TypeError):
            return True
    return False


def _run_operation(op, mode, examples_count: int, session, http_url: str, record) -> None:
    """``examples_count`` cases of one operation in one generation mode; each answer goes to
    ``record(code, bad, label)``."""

    @settings(
        max_examples=examples_count,
        database=None,
        derandomize=True,
        deadline=None,
        suppress_health_check=list(HealthCheck),
    )
    @given(case=op.as_strategy(generation_mode=mode))
    def one(case) -> None:
        try:
            r = case.call(
                base_url=http_url,
                session=session,
                timeout=TIMEOUT_S,
                headers={"x-server-timeout": "30"},
            )
            code, bad = f"HTTP {r.status_code}", _bad(r.status_code, r.content)
        except requests.RequestException as exc:
            code, bad = f"no answer ({type(exc).__name__})", True
        record(code, bad, f"{op.label} ({mode.value})")

    one()


def run_schemathesis(http_url: str, cases: int) -> dict:
    """Send about ``cases`` schemathesis cases, spread over the document's operations
    (hypothesis derandomized: the same document gives the same cases)."""
    schema = schemathesis.openapi.from_url(f"{http_url}/openapi.json")
    operations = [r.ok() for r in schema.get_all_operations()]
    codes: Counter = Counter()
    failures: list[dict] = []
    skipped: list[str] = []
    # The cases go to the operations that take a body; a parameterless GET has one input.
    with_body = [op for op in operations if op.method.upper() == "POST"] or operations
    per_op = max(1, -(-cases // (2 * len(with_body))))

    def record(code: str, bad: bool, label: str) -> None:
        codes[code] += 1
        if bad:
            failures.append({"operation": label, "code": code})

    with requests.Session() as session:
        session.trust_env = False  # loopback only: never a proxy from the environment
        for op in operations:
            for mode in (GenerationMode.POSITIVE, GenerationMode.NEGATIVE):
                n = per_op if op in with_body else 1
                try:
                    _run_operation(op, mode, n, session, http_url, record)
                except Unsatisfiable:
                    skipped.append(f"{op.label} ({mode.value})")  # e.g. nothing to violate
    return {
        "operations": [op.label for op in operations],
        "cases": sum(codes.values()),
        "not_generated": skipped,
        "server_errors": len(failures),
        "codes": dict(codes),
        "examples": failures[:5],
    }
