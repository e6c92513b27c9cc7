"""The two real depth scans shipped beside the repository give candidates."""

import json
import subprocess
import sys

import numpy as np
import pytest

from services.detection.candidates import sample_grasp_candidates
from services.detection.cloud import ViewCloud
from services.detection.cloud_files import read_points
from services.detection.params import CandidateParams, ImageParams
from services.detection.raycast import look_at_viewpoints
from tests.paths import ROOT, SCANS

pytestmark = pytest.mark.processes  # starts child processes


@pytest.fixture(scope="module")
def table_mug():
    path = SCANS / "table_mug.pcd"
    assert path.is_file(), f"the real scans are expected at {SCANS}"
    return ViewCloud.create(read_points(path))  # camera frame: the sensor sits at the origin


def test_table_mug_gives_at_least_300_candidates_from_500_samples(table_mug):
    cs = sample_grasp_candidates(table_mug, params=CandidateParams(num_samples=500))
    assert cs.num_samples == 500
    assert len(cs.grasps) >= 300
    g = cs.grasps
    assert np.isfinite(g.positions).all() and (g.widths > 0).all()
    assert (g.widths < cs.hand.max_width).all()
    # Approaches come from the camera's side of the surface: toward +z on average.
    assert (g.approaches[:, 2] > 0).mean() > 0.5
    images = cs.images(ImageParams("15"))
    assert images.shape == (len(g), 15, 60, 60) and images.any(axis=(0, 2, 3)).all()


def test_krylon_gives_candidates():
    path = SCANS / "krylon.pcd"
    points = read_points(path)
    # Registered from several views with no camera recorded: put four cameras around it.
    viewpoints = look_at_viewpoints(points.mean(axis=0), 0.5, [0, 90, 180, 270], 20.0)
    cs = sample_grasp_candidates(
        ViewCloud.create(points, viewpoints=viewpoints), params=CandidateParams(num_samples=30)
    )
    assert len(cs.grasps) >= 30
    # The can is about 5.5 cm across: most grasps close across it.
    assert np.median(cs.grasps.widths) == pytest.approx(0.055, abs=0.01)


def _benchmark(*flags: str) -> dict:
    out = subprocess.run(
        [
            sys.executable,
            "-m",
            "benchmarks.detection",
            "--cloud",
            str(SCANS / "krylon.pcd"),
            "--num-samples",
            "20",
            "--repeat",
            "1",
            *flags,
            "--json",
        ],
        cwd=ROOT,
        capture_output=True,
        text=True,
        check=True,
        timeout=120,
    )
    return json.loads(out.stdout)


def test_benchmark_prints_one_json_object():
    doc = _benchmark("--channels", "kappler")
    for key in ("points_in", "points_after_voxel", "num_samples", "num_candidates"):
        assert isinstance(doc[key], int) and doc[key] > 0
    s = doc["seconds"]
    for stage in ("preprocess", "normals", "candidates", "images", "total"):
        assert s[stage] > 0
    assert s["classify"] is None


def test_benchmark_names_the_backend_the_precision_and_the_cpu():
    doc = _benchmark("--backend", "torch", "--precision", "float32")
    assert (doc["backend"], doc["precision"], doc["device"]) == ("torch", "float32", "cpu")
    assert doc["cpu"]["model"] and isinstance(doc["cpu"]["isa"], list)
    assert doc["versions"]["torch"] and doc["versions"]["python"]
    assert doc["seconds"]["classify"] > 0
