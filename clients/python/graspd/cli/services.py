"""Finding the services a command talks to, or starting local ones."""

from __future__ import annotations

import importlib.util
from contextlib import ExitStack
from pathlib import Path

from graspd.cli.plugins import install_hint

SERVICES = ("detection", "planner", "robot")
CONNECT_S = 3.0


def unreachable(addresses: dict[str, str], timeout_s: float = CONNECT_S) -> list[str]:
    """The names of the services that do not accept a connection within timeout_s (all
    waited for at once)."""
    import time

    import grpc
    import httpx

    down, waiting = [], {}
    for name, address in addresses.items():
        if address.startswith(("http://", "https://")):
            try:
                httpx.get(address.rstrip("/") + "/healthz", timeout=timeout_s, trust_env=False)
            except httpx.HTTPError:
                down.append(name)
            continue
        channel = grpc.insecure_channel(address)
        waiting[name] = (channel, grpc.channel_ready_future(channel))
    deadline = time.monotonic() + timeout_s
    for name, (channel, ready) in waiting.items():
        try:
            ready.result(timeout=max(0.0, deadline - time.monotonic()))
        except grpc.FutureTimeoutError:
            down.append(name)
        finally:
            channel.close()
    return [n for n in addresses if n in down]


def services_missing_message(addresses: dict[str, str], down: list[str]) -> str:
    tried = ", ".join(f"{name} at {addresses[name]}" for name in down)
    return (
        f"graspd: error: no service answers: {tried} (waited {CONNECT_S:.0f} s). "
        "Start them (python -m services.detection, python -m services.planner, "
        "python -m services.robot; docs/deployment.md), give their addresses with "
        "--detection/--planner/--robot, or pass --start-services to start local ones"
    )


def require_local_services() -> None:
    if importlib.util.find_spec("services") is None:
        raise SystemExit(
            f"graspd: error: starting local services needs them installed; {install_hint('demo')}"
        )


def start_local_services(stack: ExitStack, logs: Path) -> dict[str, str]:
    """Start the three services on free loopback ports (ended when ``stack`` closes); their
    gRPC addresses by name."""
    from graspd.processes import service_process

    require_local_services()
    logs.mkdir(parents=True, exist_ok=True)
    return {
        name: stack.enter_context(service_process(name, log_path=logs / f"{name}.log"))[0]
        for name in SERVICES
    }
