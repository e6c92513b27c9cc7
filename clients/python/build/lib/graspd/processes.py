"""Services as child processes on free loopback ports (the demo, the benchmarks and the
end-to-end tests start them the same way), plus the machine line and percentiles the
benchmarks print."""

from __future__ import annotations

import os
import socket
import subprocess
import sys
import tempfile
import time
from contextlib import contextmanager
from pathlib import Path
from typing import NamedTuple

import numpy as np


def machine() -> str:
    """The benchmarks' machine line (graspd.schema.machine.machine_line)."""
    from graspd.schema.machine import machine_line

    return machine_line()


def percentiles(seconds: list[float]) -> dict[str, float | None]:
    if not seconds:
        return {"p50_s": None, "p95_s": None, "p99_s": None, "mean_s": None}
    a = np.asarray(seconds)
    return {
        "p50_s": float(np.percentile(a, 50)),
        "p95_s": float(np.percentile(a, 95)),
        "p99_s": float(np.percentile(a, 99)),
        "mean_s": float(a.mean()),
    }


_LOWEST_PORT = 10000
_handed_out: set[int] = set()


def _ephemeral_range() -> tuple[int, int]:
    try:
        low, high = Path("/proc/sys/net/ipv4/ip_local_port_range").read_text().split()
        return int(low), int(high)
    except (OSError, ValueError):
        return 32768, 60999  # Linux's default


def free_port() -> int:
    """A loopback port that nothing listens on, chosen below the kernel's ephemeral range.

    Why below it: a port the kernel hands out for bind(0) comes from the same range as the
    local ports of outgoing connections, so between choosing it and the child binding it, any
    connection (a readiness poll, a gRPC channel) may take it, and the child fails with
    "address already in use". Ports below the range are only ever taken by explicit binds.
    The scan starts at an offset from the pid so that concurrent test processes spread out,
    and never hands out the same port twice in one process."""
    low, _ = _ephemeral_range()
    if low - _LOWEST_PORT < 1000:  # an unusual kernel set-up: fall back to the kernel's pick
        with socket.socket() as s:
            s.bind(("127.0.0.1", 0))
            return s.getsockname()[1]
    span = low - _LOWEST_PORT
    start = (os.getpid() * 97) % span
    for i in range(span):
        port = _LOWEST_PORT + (start + i) % span
        if port in _handed_out:
            continue
        with socket.socket() as s:
            try:
                s.bind(("127.0.0.1", port))
            except OSError:
                continue
        _handed_out.add(port)
        return port
    raise RuntimeError(f"no free loopback port in {_LOWEST_PORT}-{low - 1}")


class ServiceProcess(NamedTuple):
    grpc_address: str
    http_url: str
    pid: int


def _status_bytes(pid: int, key: str) -> int | None:
    try:
        for line in Path(f"/proc/{pid}/status").read_text().splitlines():
            if line.startswith(key + ":"):
                return int(line.split()[1]) * 1024
    except OSError:
        return None
    return None


def peak_rss_bytes(pid: int) -> int | None:
    """The process's peak resident memory (VmHWM), or None where /proc cannot tell."""
    return _status_bytes(pid, "VmHWM")


def rss_bytes(pid: int) -> int | None:
    """The process's current resident memory (VmRSS), or None where /proc cannot tell."""
    return _status_bytes(pid, "VmRSS")


@contextmanager
def service_process(
    name: str,
    *flags: str,
    ready_timeout_s: float = 180.0,
    env: dict[str, str] | None = None,
    log_path: str | Path | None = None,
    grpc_port: int | None = None,
    http_port: int | None = None,
):
    """Start `python -m services.<name>` on loopback; once /readyz answers, yield a
    ServiceProcess (grpc_address, http_url, pid); SIGTERM (drain) on exit. Its output goes to
    ``log_path`` (or a temporary file), never to a pipe nobody reads."""
    import httpx

    grpc_port = grpc_port or free_port()
    http_port = http_port or free_port()
    cmd = [
        sys.executable,
        "-m",
        f"services.{name}",
        "--host",
        "127.0.0.1",
        "--grpc-port",
        str(grpc_port),
        "--http-port",
        str(http_port),
        *flags,
    ]
    log = open(log_path, "a+b") if log_path else tempfile.TemporaryFile()
    proc = subprocess.Popen(
        cmd, env={**os.environ, **(env or {})}, stdout=log, stderr=subprocess.STDOUT
    )
    url = f"http://127.0.0.1:{http_port}"

    def tail() -> str:
        log.flush()
        log.seek(0)
        return log.read()[-3000:].decode(errors="replace")

    try:
        t0 = time.monotonic()
        while True:
            if proc.poll() is not None:
                raise RuntimeError(f"{name} service exited ({proc.returncode}): {tail()}")
            try:
                if httpx.get(url + "/readyz", timeout=1.0, trust_env=False).status_code == 200:
                    break
            except httpx.HTTPError:
                pass
            if time.monotonic() - t0 > ready_timeout_s:
                raise TimeoutError(f"{name} not ready after {ready_timeout_s} s: {tail()}")
            time.sleep(0.1)
        yield ServiceProcess(f"127.0.0.1:{grpc_port}", url, proc.pid)
    finally:
        proc.terminate()
        try:
            proc.wait(30)
        except subprocess.TimeoutExpired:
            proc.kill()
            proc.wait()
        log.close()
