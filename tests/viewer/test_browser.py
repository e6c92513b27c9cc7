"""The viewer page in a real headless Chromium: the cloud and its grasps drawn in their
colours, a click on a grasp showing its score (and, with a planner, its plan or why it was
pruned), a recorded run stepped through, and an exported file opened with no server."""

from __future__ import annotations

import io
import json
import os
import shutil
import time
import urllib.request
from pathlib import Path

import numpy as np

from tests.paths import ROOT, SCANS
from tests.viewer.conftest import wait_ready

KRYLON = str(SCANS / "krylon.pcd")
# Where `GRASPD_VIEWER_SCREENSHOT=docs/images/viewer.png pytest tests/viewer` writes the
# screenshot docs/viewer.md shows.
SCREENSHOT_ENV = "GRASPD_VIEWER_SCREENSHOT"
BACKGROUND = np.array([21, 24, 29])
# Krylon placed in front of Baxter, within reach, for the planner (T_base_scan).
KRYLON_IN_FRONT_OF_BAXTER = "1 0 0 0.7\n0 1 0 -0.3\n0 0 1 0.05\n0 0 0 1\n"


def _scene_json(url: str, index: int = 0) -> dict:
    base = url.split("?")[0].rstrip("/")
    with urllib.request.urlopen(f"{base}/api/scenes/{index}", timeout=30) as r:
        return json.loads(r.read())


def _pixels(driver) -> np.ndarray:
    from PIL import Image

    return np.asarray(Image.open(io.BytesIO(driver.get_screenshot_as_png())).convert("RGB"))


PANEL_PX = 321  # the controls' sidebar, left of the 3D view


def _canvas_part(rgb: np.ndarray) -> np.ndarray:
    """The screenshot's 3D view, right of the sidebar."""
    return rgb[:, PANEL_PX:].reshape(-1, 3).astype(int)


def colour_counts(rgb: np.ndarray) -> dict[str, int]:
    """Pixels by what drew them: the grasps are red-to-green by score, the cloud blue-grey by
    height, the background near-black."""
    px = _canvas_part(rgb)
    r, g, b = px[:, 0], px[:, 1], px[:, 2]
    return {
        "drawn": int((np.abs(px - BACKGROUND).max(axis=1) > 30).sum()),
        "warm": int(((r > b + 40) & (r >= g) & (r > 100)).sum()),  # red, orange, yellow
        "green": int(((g > r + 30) & (g > b + 30)).sum()),
        "cloud": int(((b > r + 30) & (b >= g) & (b > 60)).sum()),
    }


def click_at(driver, x: float, y: float) -> None:
    from selenium.webdriver.common.actions.action_builder import ActionBuilder

    actions = ActionBuilder(driver)
    actions.pointer_action.move_to_location(round(x), round(y))
    actions.pointer_action.click()
    actions.perform()


def show_only_the_best(driver) -> None:
    """The 'show top' slider down to 1 with the keyboard, as a user would."""
    from selenium.webdriver.common.by import By
    from selenium.webdriver.common.keys import Keys

    slider = driver.find_element(By.ID, "top")
    slider.send_keys(Keys.HOME)
    slider.send_keys(Keys.ARROW_RIGHT)
    assert driver.execute_script("return window.graspdViewer.shown.length") == 1


def test_page_draws_the_cloud_and_the_grasps_in_their_colours(
    browser, graspd_view, detection_server
):
    _, url = graspd_view(KRYLON, "--server", detection_server.grpc_address)
    browser.get(url)
    wait_ready(browser)
    scene = _scene_json(url)
    assert scene["point_count"] == 4467 and len(scene["grasps"]["score"]) > 50
    status = browser.find_element("id", "status").text
    assert "4,467 points" in status and "50 of" in status, status
    rgb = _pixels(browser)
    counts = colour_counts(rgb)
    assert counts["drawn"] > 0.05 * len(_canvas_part(rgb)), counts  # not blank
    assert counts["cloud"] > 2000, counts
    # the best grasps shown span the colour scale: low scores red, high ones green
    assert counts["warm"] > 300 and counts["green"] > 300, counts
    # the camera frames the cloud and its grasps: what is drawn lies well inside the canvas
    view = rgb[:, PANEL_PX:].astype(int)
    ys, xs = np.nonzero(np.abs(view - BACKGROUND).max(axis=2) > 30)
    h, w = view.shape[:2]
    assert xs.min() > 5 and xs.max() < w - 5 and ys.min() > 5 and ys.max() < h - 5
    assert xs.max() - xs.min() > 0.3 * w or ys.max() - ys.min() > 0.3 * h  # not a far speck
    # fewer grasps, fewer grasp pixels; none shown, none drawn in grasp colours
    from selenium.webdriver.common.keys import Keys

    browser.find_element("id", "top").send_keys(Keys.HOME)
    none = colour_counts(_pixels(browser))
    assert none["warm"] + none["green"] < 0.02 * (counts["warm"] + counts["green"]), none
    assert none["cloud"] >= counts["cloud"]  # the grasps no longer hide parts of the cloud
    target = os.environ.get(SCREENSHOT_ENV)
    if target:  # docs/viewer.md's picture: the best 12, the best one clicked
        slider = browser.find_element("id", "top")
        slider.send_keys(*[Keys.ARROW_RIGHT] * 12)
        best = int(np.argmax(scene["grasps"]["score"]))
        click_at(browser, *browser.execute_script(f"return graspdViewer.screenPosition({best})"))
        assert browser.execute_script("return window.graspdViewer.selected") == best
        Path(ROOT / target).write_bytes(browser.get_screenshot_as_png())


def test_clicking_a_grasp_shows_its_score_width_and_pose(browser, graspd_view, detection_server):
    _, url = graspd_view(KRYLON, "--server", detection_server.grpc_address)
    browser.get(url)
    wait_ready(browser)
    scene = _scene_json(url)
    scores = scene["grasps"]["score"]
    best = int(np.argmax(scores))
    show_only_the_best(browser)
    assert browser.execute_script("return window.graspdViewer.shown") == [best]
    x, y = browser.execute_script(f"return window.graspdViewer.screenPosition({best})")
    click_at(browser, x, y)
    info = browser.find_element("id", "grasp-info").text
    assert browser.execute_script("return window.graspdViewer.selected") == best, info
    assert f"score {scores[best]:.4f}" in info, info
    width_cm = 100 * scene["grasps"]["width"][best]
    assert f"width {width_cm:.2f} cm" in info, info
    position = scene["grasps"]["position"][3 * best : 3 * best + 3]
    assert "position (" + ", ".join(f"{v:.3f}" for v in position) + ") m" in info, info
    assert "plan:" not in info  # no planner was asked
    # a click on empty background clears the selection
    click_at(browser, 1190, 640)
    assert browser.execute_script("return window.graspdViewer.selected") == -1
    assert "Click a grasp" in browser.find_element("id", "grasp-info").text


def test_with_a_planner_a_click_shows_the_plan_or_why_it_was_pruned(
    browser, graspd_view, detection_server, planner_server, tmp_path
):
    pose = tmp_path / "T_base_scan.txt"
    pose.write_text(KRYLON_IN_FRONT_OF_BAXTER)
    _, url = graspd_view(
        KRYLON,
        "--server",
        detection_server.grpc_address,
        "--planner",
        planner_server.grpc_address,
        "--base-from-scan",
        str(pose),
    )
    browser.get(url)
    wait_ready(browser)
    scene = _scene_json(url)
    reasons = scene["grasps"]["reason"]
    assert len(reasons) == len(scene["grasps"]["score"])
    assert "planned" in reasons and len(set(reasons)) >= 2, sorted(set(reasons))
    assert browser.find_element("id", "color-by").get_attribute("value") == "score"
    best = int(np.argmax(scene["grasps"]["score"]))
    show_only_the_best(browser)
    x, y = browser.execute_script(f"return window.graspdViewer.screenPosition({best})")
    click_at(browser, x, y)
    info = browser.find_element("id", "grasp-info").text
    assert browser.execute_script("return window.graspdViewer.selected") == best, info
    if reasons[best] == "planned":
        assert "plan: planned" in info and "utility " in info, info
    else:
        assert "plan: pruned: " in info, info


def _recorded_run(folder: Path) -> None:
    """A run folder of two attempts, as `graspd bench clutter --record-scenes` writes one."""
    from graspd.grasps import GraspSet
    from graspd.schema.cloud_files import read_cloud
    from graspd.viewer.scene import Scene, scene_path

    points = read_cloud(KRYLON).points
    lines = []
    for attempt, outcome in enumerate(("failure", "success")):
        n = 3 + attempt
        grasps = GraspSet(
            positions=np.tile([0.0, -0.06, 0.0], (n, 1)) + 0.01 * np.arange(n)[:, None],
            quaternions=np.tile([0.0, 0.0, 0.7071068, 0.7071068], (n, 1)),
            widths_m=np.full(n, 0.05),
            scores=np.linspace(0.9, 0.5, n),
            sample_points=np.zeros((n, 3)),
            frame_id="base",
        )
        info = {
            "type": "attempt",
            "scenario": "passive",
            "round": 0,
            "attempt": attempt,
            "outcome": outcome,
            "object_name": "krylon",
            "failure_cause": "slipped_or_dropped" if outcome == "failure" else None,
        }
        scene = Scene(points=points, grasps=grasps, title=f"attempt {attempt}", info=info)
        scene.reasons = ["planned"] * n
        scene.utilities = np.linspace(1.0, 0.5, n)
        scene.chosen = 0
        scene.save(scene_path(folder, 0, attempt))
        lines.append(info)
    lines.append({"type": "round", "scenario": "passive", "round": 0})
    (folder / "results.jsonl").write_text("".join(json.dumps(x) + "\n" for x in lines))


def test_a_recorded_run_is_stepped_through_attempt_by_attempt(browser, graspd_view, tmp_path):
    from selenium.webdriver.common.by import By

    _recorded_run(tmp_path)
    _, url = graspd_view(str(tmp_path))
    browser.get(url)
    wait_ready(browser)
    assert browser.execute_script("return window.graspdViewer.sceneIndex") == 0
    options = browser.find_elements(By.CSS_SELECTOR, "#scene option")
    assert len(options) == 2
    info = browser.find_element(By.ID, "grasp-info").text
    # the executed grasp is selected, and the attempt's outcome said
    assert "attempt: failure (slipped_or_dropped) on krylon" in info, info
    assert "(executed)" in info and "plan: planned" in info, info
    browser.find_element(By.ID, "next").click()
    wait_ready(browser)
    for _ in range(50):
        if browser.execute_script("return window.graspdViewer.sceneIndex") == 1:
            break
    assert "attempt: success on krylon" in browser.find_element(By.ID, "grasp-info").text
    assert browser.find_element(By.ID, "color-by").get_attribute("value") == "plan"


def test_a_recorded_round_exports_as_one_page(browser, tmp_path):
    import subprocess
    import sys

    from selenium.webdriver.common.by import By

    _recorded_run(tmp_path)
    out = tmp_path / "round0.html"
    args = [sys.executable, "-m", "graspd.cli", "view", str(tmp_path), "--html", str(out)]
    refused = subprocess.run([*args, "--round", "3"], capture_output=True, text=True)
    assert refused.returncode == 2 and "--round" in refused.stderr and not out.exists()
    done = subprocess.run([*args, "--round", "0"], capture_output=True, text=True)
    assert done.returncode == 0, done.stderr
    browser.get(out.as_uri())
    wait_ready(browser)
    assert len(browser.find_elements(By.CSS_SELECTOR, "#scene option")) == 2
    browser.find_element(By.ID, "next").click()
    assert browser.execute_script("return window.graspdViewer.sceneIndex") == 1


def test_an_exported_page_opens_from_the_disk_with_no_server(browser, detection_server, tmp_path):
    import subprocess
    import sys

    out = tmp_path / "krylon.html"
    done = subprocess.run(
        [
            sys.executable,
            "-m",
            "graspd.cli",
            "view",
            KRYLON,
            "--server",
            detection_server.grpc_address,
            "--html",
            str(out),
        ],
        capture_output=True,
        text=True,
        timeout=300,
    )
    assert done.returncode == 0, done.stderr
    page = out.read_text()
    # nothing fetched at run time: no address of any kind in the file
    assert "http://" not in page and "https://" not in page and "<link" not in page
    assert 'src="' not in page
    copy = tmp_path / "elsewhere" / "shared.html"  # it needs nothing beside it
    copy.parent.mkdir()
    shutil.copy(out, copy)
    out.unlink()
    browser.get(copy.as_uri())
    wait_ready(browser)
    status = browser.find_element("id", "status").text
    assert "4,467 points" in status and "50 of" in status, status
    counts = colour_counts(_pixels(browser))
    assert counts["warm"] > 300 and counts["green"] > 300 and counts["cloud"] > 2000, counts


def _small_scene(title: str, n: int) -> object:
    from graspd.grasps import GraspSet
    from graspd.schema.cloud_files import read_cloud
    from graspd.viewer.scene import Scene

    grasps = GraspSet(
        positions=np.tile([0.0, -0.06, 0.0], (n, 1)),
        quaternions=np.tile([0.0, 0.0, 0.7071068, 0.7071068], (n, 1)),
        widths_m=np.full(n, 0.05),
        scores=np.linspace(0.9, 0.5, n),
        sample_points=np.zeros((n, 3)),
    )
    return Scene(points=read_cloud(KRYLON).points, grasps=grasps, title=title)


def test_a_live_page_follows_the_scenes_as_they_come_and_needs_the_token(browser):
    from graspd.viewer.server import ViewerServer

    with ViewerServer(port=0, token="s3cret", live=True).start() as viewer:
        viewer.add("attempt 0", _small_scene("attempt 0", 2))
        browser.get(viewer.url)
        wait_ready(browser)
        assert browser.execute_script("return window.graspdViewer.sceneIndex") == 0
        viewer.add("attempt 1", _small_scene("attempt 1", 3))  # the run goes on
        for _ in range(100):
            if browser.execute_script("return window.graspdViewer.sceneIndex") == 1:
                break
            time.sleep(0.1)
        assert browser.execute_script("return window.graspdViewer.sceneIndex") == 1
        assert "3 of 3 grasps shown" in browser.find_element("id", "status").text
        # the same address without the token gets nothing but the refusal
        browser.get(viewer.url.split("?")[0])
        body = browser.find_element("tag name", "body").text
        assert "needs its token" in body and "graspdViewer" not in browser.page_source, body
