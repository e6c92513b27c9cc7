"""What the image-shaped inputs cost: decoding a depth image (raw and PNG) into the request's
cloud, and the tabletop segmentation, against the request's whole detection.

    python -m benchmarks.inputs [--width 640 --height 480] [--repeat 5] --json [FILE]

The depth image is the raycast table scene of the tests (tests/scenes.py: a table with two
boxes, a floor and a pillar beyond it) at the given size, as 16-bit millimetres. Timed: the
transport-side decode (services/detection/wire.decode_request: checks, PNG decode,
back-projection, fusion) of one and of two cameras, the tabletop segmentation
(tabletop.find_tabletop) on the preprocessed cloud, and on table_mug.pcd (a real Kinect scan)
the whole detection with 300 samples with and without ``tabletop``, and how many of the 10
best grasps lie on the mug with neither option, ``sample_above_plane_m`` or ``tabletop``.
Medians over --repeat runs, with the machine's CPU and versions: timings compare only on one
machine.
"""

from __future__ import annotations

import argparse
import io
import json
import sys

import numpy as np

from benchmarks.timing import median_seconds
from graspd.cli.output import add_json_argument, emit_json
from graspd.client import DepthCamera, build_detect_request
from graspd.schema.cloud_files import read_points
from graspd.schema.machine import benchmark_fields
from services.detection.params import CandidateParams
from services.detection.preprocess import prepare_cloud
from services.detection.tabletop import find_tabletop
from services.detection.wire import decode_request


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(prog="python -m benchmarks.inputs", description=__doc__)
    p.add_argument("--width", type=int, default=640)
    p.add_argument("--height", type=int, default=480)
    p.add_argument("--repeat", type=int, default=5)
    add_json_argument(p, "the figures")
    args = p.parse_args(argv)

    from PIL import Image

    from services.detection.detector import Detector
    from tests.scenes import render_depth, table_cameras, table_scene

    w, h = args.width, args.height
    k = (w * 300.0 / 320, w * 300.0 / 320, (w - 1) / 2, (h - 1) / 2)
    meshes = table_scene()
    depths = [
        np.round(render_depth(meshes, pose, k, (h, w))[0] * 1000).astype(np.uint16)
        for pose in table_cameras()
    ]
    poses = table_cameras()
    buf = io.BytesIO()
    Image.fromarray(depths[0]).save(buf, format="PNG")
    png = buf.getvalue()
    one_raw = build_detect_request(None, depth_images=[DepthCamera(depths[0], k, None, poses[0])])
    one_png = build_detect_request(None, depth_images=[DepthCamera(png, k, None, poses[0])])
    two = build_detect_request(
        None, depth_images=[DepthCamera(d, k, None, t) for d, t in zip(depths, poses, strict=True)]
    )
    limit = 10 * w * h
    cloud = decode_request(two, limit).cloud
    prepared = prepare_cloud(cloud, CandidateParams())
    scene = find_tabletop(prepared.points, prepared.viewpoints, normals=prepared.normals)

    mug = read_points("examples/scans/table_mug.pcd")
    detector = Detector()
    detector.load()

    def detect(tabletop: bool):
        req = build_detect_request(mug, num_samples=300, tabletop=tabletop or None)
        return detector.detect(decode_request(req, 10**7))

    plain, table = detect(False), detect(True)
    mug_prepared = prepare_cloud(
        decode_request(build_detect_request(mug), 10**7).cloud, CandidateParams()
    )
    mug_cluster = find_tabletop(
        mug_prepared.points, mug_prepared.viewpoints, normals=mug_prepared.normals
    ).clusters[0]

    def top10_on_mug(**options) -> list[int]:
        """Of the 10 best grasps, how many grew from a sample on the mug (its cluster's bounds,
        5 mm wider), for seeds 0-2 at 500 samples."""
        lo, hi = mug_cluster.lower - 0.005, mug_cluster.upper + 0.005
        out = []
        for seed in range(3):
            req = build_detect_request(mug, num_samples=500, seed=seed, **options)
            s = detector.detect(decode_request(req, 10**7)).grasps.sample_points[:10]
            out.append(int(np.all((s >= lo) & (s <= hi), axis=1).sum()))
        return out

    result = {
        "image": f"{w} x {h}",
        "png_bytes": len(png),
        "decode_one_raw_s": median_seconds(lambda: decode_request(one_raw, limit), args.repeat)[0],
        "decode_one_png_s": median_seconds(lambda: decode_request(one_png, limit), args.repeat)[0],
        "decode_two_raw_s": median_seconds(lambda: decode_request(two, limit), args.repeat)[0],
        "table_scene_points_used": len(prepared.points),
        "table_scene_clusters": len(scene.clusters),
        "tabletop_table_scene_s": median_seconds(
            lambda: find_tabletop(prepared.points, prepared.viewpoints, normals=prepared.normals),
            args.repeat,
        )[0],
        "tabletop_table_mug_s": median_seconds(
            lambda: find_tabletop(
                mug_prepared.points, mug_prepared.viewpoints, normals=mug_prepared.normals
            ),
            args.repeat,
        )[0],
        "table_mug_detect_s": {
            "whole cloud": median_seconds(lambda: detect(False), args.repeat)[0],
            "tabletop": median_seconds(lambda: detect(True), args.repeat)[0],
        },
        "table_mug_region_points": {
            "whole cloud": plain.region_points,
            "tabletop": table.region_points,
        },
        "table_mug_clusters": [len(c.indices) for c in table.scene.clusters],
        "table_mug_top10_on_the_mug_seeds_0_2": {
            "whole cloud": top10_on_mug(),
            "sample_above_plane_m 0.01": top10_on_mug(sample_above_plane_m=0.01),
            "tabletop": top10_on_mug(tabletop=True),
        },
        **benchmark_fields(),
    }
    if args.json:
        emit_json(args.json, result)
    else:
        json.dump(result, sys.stdout, indent=1)
        print()
    return 0


if __name__ == "__main__":
    sys.exit(main())
