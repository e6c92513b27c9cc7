"""`python -m services.<name>` for every service: flags over environment over defaults."""

from __future__ import annotations

import argparse
import logging
import sys
from collections.abc import Callable

from pydantic import ValidationError

from services.common.server import ServerSettings, ServiceServer, serve_forever


def run_service(
    name: str,
    settings_cls: type[ServerSettings],
    build: Callable,
    argv: list[str] | None = None,
) -> int:
    """Parse flags named after the settings' fields (--grpc-port for grpc_port), start, serve."""
    try:
        defaults = settings_cls()  # reads the environment
    except ValidationError as exc:
        return _invalid(name, exc)
    p = argparse.ArgumentParser(
        prog=f"python -m services.{name}",
        description=f"graspd {name} service (gRPC + HTTP). Environment variables "
        f"{settings_cls.model_config.get('env_prefix', '')}<FIELD> set the same; flags win.",
    )
    for field, info in settings_cls.model_fields.items():
        default = getattr(defaults, field)
        kind = info.annotation if info.annotation in (int, float, str) else str
        p.add_argument(
            "--" + field.replace("_", "-"),
            type=kind,
            default=None,
            help=f"default {default!r}",
        )
    args = p.parse_args(argv)
    overrides = {k: v for k, v in vars(args).items() if v is not None}
    try:
        settings = settings_cls(**overrides)
    except ValidationError as exc:
        return _invalid(name, exc)
    logging.basicConfig(
        level=getattr(logging, settings.log_level.upper(), logging.INFO),
        format=f"%(asctime)s {name} %(levelname)s %(name)s: %(message)s",
    )
    limit_malloc_arenas()
    server: ServiceServer = build(settings)
    try:
        server.start()
    except (PermissionError, OSError) as exc:
        print(f"graspd {name}: {exc}", file=sys.stderr)
        return 2
    print(
        f"graspd {name}: grpc {server.grpc_address} http {server.http_url}",
        flush=True,
    )
    return serve_forever(server)


def limit_malloc_arenas(arenas: int = 2) -> None:
    """Cap glibc's malloc arenas before the server's threads start. By default every thread
    that allocates may get an arena of its own (up to 8 per core), and what a request freed in
    one stays there for that thread alone, so a service's resident size crept up by the sum of
    its requests' peaks; with two arenas freed memory is reused and trimmed (server.py)."""
    if sys.platform.startswith("linux"):
        try:
            import ctypes

            m_arena_max = -8
            ctypes.CDLL("libc.so.6").mallopt(m_arena_max, arenas)
        except (OSError, AttributeError):  # not glibc
            pass


def _invalid(name: str, exc: ValidationError) -> int:
    """One line per bad setting, naming its flag; the exit status for bad usage."""
    for err in exc.errors():
        field = ".".join(str(part) for part in err["loc"])
        print(f"graspd {name}: --{field.replace('_', '-')}: {err['msg']}", file=sys.stderr)
    return 2
