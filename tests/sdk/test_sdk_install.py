"""The SDK installs alone: in a fresh virtual environment ``pip install ./clients/python``
brings at most 20 distributions, none of torch, open3d or pybullet, on the Pythons users have
(3.10-3.13: each one found on this machine is tried), and its commands run there."""

from __future__ import annotations

import json
import shutil
import subprocess
import sys
from pathlib import Path

import pytest

from tests.paths import RESULTS, ROOT

pytestmark = pytest.mark.processes  # creates virtual environments, runs pip
MAX_DISTRIBUTIONS = 20
PACKAGING = {"pip", "setuptools", "wheel"}


def interpreters() -> list[str]:
    """This test's Python, plus the oldest and newest supported ones when installed."""
    found = [sys.executable]
    for version in ("3.10", "3.13"):
        exe = shutil.which(f"python{version}")
        pyenv = sorted(Path("/root/.pyenv/versions").glob(f"{version}.*/bin/python{version}"))
        if pyenv:
            exe = str(pyenv[-1])
        if exe:
            found.append(exe)
    return found


@pytest.mark.parametrize("python", interpreters())
def test_the_sdk_installs_alone_and_light(tmp_path, python):
    venv = tmp_path / "venv"
    subprocess.run([python, "-m", "venv", str(venv)], check=True, timeout=120)
    py = venv / "bin" / "python"
    # From a copy: setuptools builds in the source folder, which must stay clean.
    sdk = shutil.copytree(
        ROOT / "clients" / "python",
        tmp_path / "sdk",
        ignore=shutil.ignore_patterns("build", "*.egg-info", "__pycache__"),
    )
    pip = subprocess.run(
        [str(py), "-m", "pip", "install", "-q", str(sdk)],
        capture_output=True,
        text=True,
        timeout=600,
    )
    assert pip.returncode == 0, pip.stderr[-3000:]
    listed = subprocess.run(
        [str(py), "-m", "pip", "list", "--format", "json"],
        capture_output=True,
        text=True,
        timeout=120,
        check=True,
    )
    names = {d["name"].lower() for d in json.loads(listed.stdout)} - PACKAGING
    assert len(names) <= MAX_DISTRIBUTIONS, sorted(names)
    assert not names & {"torch", "open3d", "pybullet", "graspd-services"}, sorted(names)
    probe = (
        "import graspd.client, sys; assert not {'torch', 'open3d', 'pybullet'} & set(sys.modules)"
    )
    subprocess.run([str(py), "-c", probe], check=True, timeout=120, cwd=tmp_path)
    # the viewer's page ships as package data
    page = "from graspd.viewer.page import page_html; assert 'window.graspdViewer' in page_html()"
    subprocess.run([str(py), "-c", page], check=True, timeout=120, cwd=tmp_path)
    # Its commands run there: a recorded run's summary, and an in-process command that says
    # which install it needs.
    graspd = venv / "bin" / "graspd"
    out = subprocess.run(
        [str(graspd), "bench", "summarize", str(RESULTS / "clutter" / "active"), "--json"],
        capture_output=True,
        text=True,
        timeout=120,
        cwd=tmp_path,
    )
    assert out.returncode == 0, out.stderr[-2000:]
    assert json.loads(out.stdout)["active"]["rounds"] > 0
    missing = subprocess.run(
        [str(graspd), "train", "--data", "d", "--out", "w.pt"],
        capture_output=True,
        text=True,
        timeout=120,
        cwd=tmp_path,
    )
    assert missing.returncode != 0 and "'.[train]'" in missing.stderr
