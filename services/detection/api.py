"""The detection service's transports: graspd.v1.DetectionService over gRPC and HTTP.

Both are generated from this one ServiceDef by services/common/server.py, so the two cannot
drift: the same decode (wire.py), the same core call, the same error mapping.
"""

from __future__ import annotations

from graspd.schema.errors import ResourceExhaustedError
from graspd.v1 import detection_pb2
from services.common.deadline import Deadline
from services.common.server import Method, ServiceDef
from services.detection.detector import RESPONSE_BYTES_PER_GRASP, Detector
from services.detection.http_files import file_body_format
from services.detection.wire import decode_request, encode_result

FULL_NAME = detection_pb2.DESCRIPTOR.services_by_name["DetectionService"].full_name


def detection_service(detector: Detector, max_points: int) -> ServiceDef:
    def detect(msg: detection_pb2.DetectGraspsRequest, deadline: Deadline):
        req = decode_request(msg, max_points)
        return encode_result(detector.detect(req, deadline))

    def batch(msg: detection_pb2.BatchDetectGraspsRequest, deadline: Deadline):
        # Decode everything first: a bad item fails the call before any work is done.
        reqs = [
            decode_request(r, max_points, prefix=f"requests[{i}]")
            for i, r in enumerate(msg.requests)
        ]
        responses, total = [], 0
        limit = detector.config.max_response_bytes
        for i, r in enumerate(reqs):
            try:
                responses.append(encode_result(detector.detect(r, deadline)))
            except ResourceExhaustedError as exc:  # name the item that was too big
                raise ResourceExhaustedError(f"requests[{i}].{exc.field}", exc.problem) from None
            total += len(responses[-1].grasps)
            if limit and total * RESPONSE_BYTES_PER_GRASP > limit:
                raise ResourceExhaustedError(
                    f"requests[{i}].params.max_grasps",
                    f"the batch's {total} grasps so far would not fit in one "
                    f"{limit / 2**20:.0f} MiB response: set max_grasps on its requests",
                )
        return detection_pb2.BatchDetectGraspsResponse(responses=responses)

    return ServiceDef(
        full_name=FULL_NAME,
        short_name="detection",
        description="Grasp pose detection (GPD): point cloud + viewpoints in, scored grasps out.",
        startup=detector.load,
        describe_model=lambda: "; ".join(detector.model_ids.values()),
        methods=[
            Method(
                "DetectGrasps",
                detection_pb2.DetectGraspsRequest,
                detection_pb2.DetectGraspsResponse,
                detect,
                "/v1/grasps:detect",
                summary="Detect grasps in one cloud",
                body_formats=(file_body_format(max_points),),
            ),
            Method(
                "BatchDetectGrasps",
                detection_pb2.BatchDetectGraspsRequest,
                detection_pb2.BatchDetectGraspsResponse,
                batch,
                "/v1/grasps:batchDetect",
                summary="Detect grasps in many clouds, answered in order",
            ),
        ],
    )
