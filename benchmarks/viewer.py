"""What the viewer costs: the scene's JSON (size, time to encode) and, in headless Chromium
(software WebGL, no GPU), the time from opening the exported page to its first drawn scene
and the time of one redraw (what turning the view costs per frame).

    python -m benchmarks.viewer [--repeat 5] [--num-samples 300] --json [FILE]

On krylon.pcd (4,467 points) and table_mug.pcd (104,444 points), with the grasps of an
in-process detection, the top 50 of them drawn (the page's default) and all of them. Medians
over --repeat runs, with the machine's CPU and versions: timings compare only on one machine.
"""

from __future__ import annotations

import argparse
import json
import statistics
import tempfile
from pathlib import Path

from benchmarks.timing import median_seconds
from graspd.cli.output import add_json_argument, emit_json
from graspd.client import build_detect_request
from graspd.grasps import GraspSet
from graspd.schema.cloud_files import read_cloud
from graspd.schema.machine import benchmark_fields
from graspd.viewer.page import page_html
from graspd.viewer.scene import Scene

SCANS = {"krylon.pcd": None, "table_mug.pcd": [0.0, 0.0, 0.0]}  # name: viewpoint


def _browser_figures(html: Path, repeat: int) -> dict:
    from selenium import webdriver
    from selenium.webdriver.chrome.options import Options
    from selenium.webdriver.chrome.service import Service

    from tests.viewer.conftest import CHROMEDRIVER, CHROMIUM, CHROMIUM_FLAGS, wait_ready

    loads, draws_top, draws_all, version = [], [], [], ""
    for _ in range(repeat):
        options = Options()
        options.binary_location = CHROMIUM
        for flag in CHROMIUM_FLAGS:
            options.add_argument(flag)
        driver = webdriver.Chrome(options=options, service=Service(CHROMEDRIVER))
        try:
            version = driver.capabilities.get("browserVersion", "")
            driver.get(html.as_uri())
            wait_ready(driver, 60)
            loads.append(driver.execute_script("return window.graspdViewer.readyMs"))
            draws_top.append(driver.execute_script("return window.graspdViewer.timeDraw(9)"))
            driver.execute_script(
                "const t = document.getElementById('top'); t.value = t.max;"
                "t.dispatchEvent(new Event('input'));"
            )
            draws_all.append(driver.execute_script("return window.graspdViewer.timeDraw(9)"))
        finally:
            driver.quit()
    return {
        "open_to_first_draw_ms": round(statistics.median(loads), 1),
        "redraw_top50_ms": round(statistics.median(draws_top), 2),
        "redraw_all_grasps_ms": round(statistics.median(draws_all), 2),
        "window": "1200 x 800, software WebGL (SwiftShader)",
        "chromium": version,
    }


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(prog="python -m benchmarks.viewer", description=__doc__)
    p.add_argument("--repeat", type=int, default=5)
    p.add_argument("--num-samples", type=int, default=300)
    add_json_argument(p, "the figures")
    args = p.parse_args(argv)

    from services.detection.detector import Detector
    from services.detection.wire import decode_request, encode_result

    detector = Detector()
    detector.load()
    scans = {}
    with tempfile.TemporaryDirectory() as tmp:
        for name, viewpoint in SCANS.items():
            cloud = read_cloud(Path("examples/scans") / name)
            vps = None if viewpoint is None else [viewpoint]
            req = build_detect_request(
                cloud.request_points(), vps, num_samples=args.num_samples, seed=0
            )
            result = detector.detect(decode_request(req, 10**7))
            grasps = GraspSet.from_response(encode_result(result))
            scene = Scene(cloud.points, grasps, colors=cloud.colors, viewpoints=vps or [])
            body = json.dumps(scene.to_json(), separators=(",", ":"))
            html = Path(tmp) / f"{name}.html"
            html.write_text(page_html(name, [(name, scene)]))
            scans[name] = {
                "points": len(scene.points),
                "grasps": len(grasps),
                "scene_json_bytes": len(body),
                "scene_json_s": median_seconds(
                    lambda s=scene: json.dumps(s.to_json(), separators=(",", ":")), args.repeat
                )[0],
                "exported_html_bytes": html.stat().st_size,
                "browser": _browser_figures(html, args.repeat),
            }
    result = {"num_samples": args.num_samples, "scans": scans, **benchmark_fields()}
    if args.json:
        emit_json(args.json, result)
    else:
        print(json.dumps(result, indent=1))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
