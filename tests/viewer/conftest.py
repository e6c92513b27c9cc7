"""Fixtures of the viewer's tests: a headless Chromium driven by selenium, and ``graspd view``
as a process serving on a free loopback port. Each one is ended at teardown, also when the
test failed.

Chromium and its driver come from Debian (apt install chromium chromium-driver; .ci/run
installs them). Where they are missing the browser tests are skipped, unless
GRASPD_REQUIRE_BROWSER=1 (set by .ci/run), where that is a failure.
"""

from __future__ import annotations

import os
import re
import shutil
import subprocess
import sys
import threading
import time
from collections.abc import Iterator
from contextlib import ExitStack

import pytest

CHROMIUM = shutil.which("chromium") or "/usr/bin/chromium"
CHROMEDRIVER = shutil.which("chromedriver") or "/usr/bin/chromedriver"
URL_LINE = re.compile(r"graspd viewer: (http://\S+)")
# Headless on a machine with no GPU and no network: software WebGL, no calls home.
CHROMIUM_FLAGS = (
    "--headless",
    "--no-sandbox",
    "--disable-gpu",
    "--enable-unsafe-swiftshader",
    "--disable-background-networking",
    "--disable-component-update",
    "--disable-sync",
    "--no-first-run",
    "--window-size=1200,800",
)


def _browser_missing() -> str | None:
    for path in (CHROMIUM, CHROMEDRIVER):
        if not os.path.exists(path):
            return f"{path} is not installed (apt install chromium chromium-driver)"
    try:
        import selenium  # noqa: F401
    except ImportError:
        return "selenium is not installed (pip install -e '.[dev]')"
    return None


@pytest.fixture
def browser(tmp_path) -> Iterator:
    """A headless Chromium (selenium WebDriver), quit at teardown."""
    missing = _browser_missing()
    if missing:
        if os.environ.get("GRASPD_REQUIRE_BROWSER") == "1":
            pytest.fail(f"the browser tests must run here: {missing}")
        pytest.skip(missing)
    from selenium import webdriver
    from selenium.webdriver.chrome.options import Options
    from selenium.webdriver.chrome.service import Service

    options = Options()
    options.binary_location = CHROMIUM
    for flag in (*CHROMIUM_FLAGS, f"--user-data-dir={tmp_path / 'chromium'}"):
        options.add_argument(flag)
    driver = webdriver.Chrome(options=options, service=Service(CHROMEDRIVER))
    try:
        yield driver
    finally:
        driver.quit()


def wait_ready(driver, timeout_s: float = 20.0) -> None:
    """Until the page has drawn its first scene (window.graspdViewer.ready)."""
    deadline = time.monotonic() + timeout_s
    while time.monotonic() < deadline:
        if driver.execute_script("return !!(window.graspdViewer && window.graspdViewer.ready)"):
            return
        error = driver.execute_script(
            "const e = document.getElementById('error'); "
            "return e && !e.hidden ? e.textContent : null"
        )
        if error:
            raise AssertionError(f"the page says: {error}")
        time.sleep(0.1)
    raise AssertionError("the viewer page did not draw a scene in time")


@pytest.fixture
def graspd_view() -> Iterator:
    """``graspd_view(*args)`` runs ``graspd view ... --port 0`` and returns (process, URL) once
    it listens; every process is terminated at teardown."""
    with ExitStack() as stack:

        def start(*args: str, timeout_s: float = 120.0):
            proc = subprocess.Popen(
                [sys.executable, "-m", "graspd.cli", "view", *args, "--port", "0"],
                stdout=subprocess.PIPE,
                stderr=subprocess.PIPE,
                text=True,
            )
            stack.callback(_stop, proc)
            lines: list[str] = []
            reader = threading.Thread(target=_read_lines, args=(proc, lines), daemon=True)
            reader.start()
            deadline = time.monotonic() + timeout_s
            while time.monotonic() < deadline:
                for line in lines:
                    m = URL_LINE.search(line)
                    if m:
                        return proc, m.group(1)
                if proc.poll() is not None:
                    reader.join(2.0)
                    raise AssertionError(f"graspd view exited: {proc.stderr.read()[-2000:]}")
                time.sleep(0.1)
            raise AssertionError("graspd view printed no address in time")

        yield start


def _read_lines(proc: subprocess.Popen, lines: list[str]) -> None:
    for line in proc.stdout:
        lines.append(line)


def _stop(proc: subprocess.Popen) -> None:
    if proc.poll() is None:
        proc.terminate()
        try:
            proc.wait(10)
        except subprocess.TimeoutExpired:
            proc.kill()
            proc.wait()
