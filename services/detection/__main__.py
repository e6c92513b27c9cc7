"""python -m services.detection [--host H] [--grpc-port P] [--http-port Q] [--threads N] ...

Every flag can also come from the environment: GRASPD_DETECTION_HOST, _GRPC_PORT,
_HTTP_PORT, _THREADS, _MAX_CONCURRENT, _MAX_POINTS, _MAX_MESSAGE_BYTES, _PRECISION,
_BACKEND, _DEVICE, _REPRESENTATIONS, _WEIGHTS_15, _WEIGHTS_3, _WEIGHTS_15_SHA256,
_WEIGHTS_3_SHA256, _TOKEN, _RATE_LIMIT_RPS (flags win; `--help` lists them all).
"""

from __future__ import annotations

import sys

from services.common.cli import run_service
from services.detection.settings import DetectionSettings, build_server


def main(argv: list[str] | None = None) -> int:
    return run_service("detection", DetectionSettings, build_server, argv)


if __name__ == "__main__":
    sys.exit(main())
