"""python -m services.planner [--host H] [--grpc-port P] [--http-port Q]

Flags can also come from GRASPD_PLANNER_* environment variables (flags win)."""

from __future__ import annotations

import sys

from services.common.cli import run_service
from services.planner.api import PlannerSettings, build_server


def main(argv: list[str] | None = None) -> int:
    return run_service("planner", PlannerSettings, build_server, argv)


if __name__ == "__main__":
    sys.exit(main())
