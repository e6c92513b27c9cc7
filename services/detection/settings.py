"""Settings of the detection server (flags and GRASPD_DETECTION_* environment variables)."""

from __future__ import annotations

from pydantic_settings import SettingsConfigDict

from services.common.server import ServerSettings, ServiceServer
from services.detection.api import detection_service
from services.detection.detector import Detector, DetectorConfig


class DetectionSettings(ServerSettings):
    model_config = SettingsConfigDict(env_prefix="GRASPD_DETECTION_", extra="ignore")

    grpc_port: int = 50051
    http_port: int = 8051
    # The detector's own defaults (detector.DetectorConfig), as flags.
    threads: int = DetectorConfig.threads  # CPU threads per detection; 0: all available
    # detections running at once; the rest wait (see detector.py)
    max_concurrent: int = DetectorConfig.max_concurrent
    # Extra slots for small requests (at most light_max_samples samples and light_max_points
    # points) while the regular ones are busy, so a heavy request cannot starve them.
    light_slots: int = DetectorConfig.light_slots
    light_max_samples: int = DetectorConfig.light_max_samples
    light_max_points: int = DetectorConfig.light_max_points
    max_points: int = 2_000_000
    precision: str = DetectorConfig.precision  # auto | float32 | bfloat16
    # auto | torch | openvino (services/detection/backends.py)
    backend: str = DetectorConfig.backend
    device: str = DetectorConfig.device  # auto | cpu | cuda
    representations: str = ",".join(DetectorConfig.representations)
    weights_15: str | None = None  # default: the shipped model
    weights_3: str | None = None
    weights_15_sha256: str | None = None  # checked before a custom weights file is loaded
    weights_3_sha256: str | None = None


def build_server(settings: DetectionSettings) -> ServiceServer:
    reps = tuple(r.strip() for r in settings.representations.split(",") if r.strip())
    weights = {
        rep: path for rep, path in (("15", settings.weights_15), ("3", settings.weights_3)) if path
    }
    detector = Detector(
        DetectorConfig(
            threads=settings.threads,
            max_concurrent=settings.max_concurrent,
            representations=reps,
            weights=weights,
            precision=settings.precision,
            backend=settings.backend,
            device=settings.device,
            max_request_memory_mb=settings.max_request_memory_mb,
            light_slots=settings.light_slots,
            light_max_samples=settings.light_max_samples,
            light_max_points=settings.light_max_points,
            max_response_bytes=settings.max_message_bytes,
            weights_sha256={
                rep: h
                for rep, h in (("15", settings.weights_15_sha256), ("3", settings.weights_3_sha256))
                if h
            },
        )
    )
    return ServiceServer(detection_service(detector, settings.max_points), settings)
