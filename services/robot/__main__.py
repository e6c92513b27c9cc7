"""python -m services.robot [--host H] [--grpc-port P] [--http-port Q] [--lease-s S]

Flags can also come from GRASPD_ROBOT_* environment variables (flags win)."""

from __future__ import annotations

import sys

from services.common.cli import run_service
from services.robot.api import RobotSettings, build_server


def main(argv: list[str] | None = None) -> int:
    return run_service("robot", RobotSettings, build_server, argv)


if __name__ == "__main__":
    sys.exit(main())
