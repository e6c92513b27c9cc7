"""A recorded clutter run's scenes (``graspd bench clutter --record-scenes``): one per attempt in
OUT/scenes/, beside results.jsonl, for ``graspd view RUN_DIR``.

The finished rounds' attempts come from results.jsonl; a round still being played (or one a
killed runner left) has no lines there yet, so its attempts are the scene files found for it.
"""

from __future__ import annotations

import json
import re
import zipfile
from collections.abc import Callable
from pathlib import Path

import numpy as np

from graspd.schema.errors import InvalidArgumentError
from graspd.viewer.scene import Scene, scene_path

_SCENE_FILE = re.compile(r"round(\d+)_attempt(\d+)\.npz")


def attempt_label(rec: dict) -> str:
    """The scene list's short name of an attempt: "passive r3 a2 success"."""
    return f"{rec['scenario']} r{rec['round']} a{rec['attempt']} {rec['outcome']}"


def attempt_title(rec: dict) -> str:
    """The scene's title: "passive round 3 attempt 2: success (035_power_drill)"."""
    what = rec.get("object_name") or rec.get("failure_cause")
    if rec["outcome"] == "no_feasible_plan":
        what = None
    return f"{rec['scenario']} round {rec['round']} attempt {rec['attempt']}: {rec['outcome']}" + (
        f" ({what})" if what else ""
    )


def _loader(path: Path) -> Callable[[], Scene]:
    return lambda: Scene.from_npz(path, field="run_dir")


def _recorded_info(path: Path) -> dict | None:
    """The attempt record kept in a scene file, read without its arrays (None: unreadable)."""
    try:
        with np.load(path, allow_pickle=False) as z:
            info = json.loads(str(z["meta"])).get("info")
    except (OSError, ValueError, KeyError, json.JSONDecodeError, zipfile.BadZipFile):
        return None
    return info if isinstance(info, dict) else None


def recorded_scenes(
    run_dir: str | Path, rounds: set[int] | None = None
) -> list[tuple[str, Callable[[], Scene]]]:
    """(label, loader) of each recorded attempt (of ``rounds`` only, when given), in order
    (scenario, round, attempt); a loader reads its scene file when called (a file that does not
    load raises InvalidArgumentError naming "run_dir" then)."""
    from graspd.clutter.records import read_results

    run_dir = Path(run_dir)
    results = run_dir / "results.jsonl"
    scenes = run_dir / "scenes"
    if not results.is_file() and not scenes.is_dir():
        raise InvalidArgumentError(
            "run_dir", f"{run_dir} has neither results.jsonl nor scenes/: not a clutter run"
        )
    try:
        records = [r for r in read_results(results) if isinstance(r, dict)]
    except (json.JSONDecodeError, UnicodeDecodeError) as exc:
        raise InvalidArgumentError("run_dir", f"{results} is not JSON lines: {exc}") from exc
    attempts = [r for r in records if r.get("type") == "attempt"]
    finished = {r["round"] for r in records if r.get("type") == "round"}
    entries: dict[tuple[str, int, int], tuple[str, Path]] = {}
    for rec in attempts:
        path = scene_path(run_dir, rec["round"], rec["attempt"])
        if path.is_file():
            entries[(rec["scenario"], rec["round"], rec["attempt"])] = (attempt_label(rec), path)
    # A round not finished yet (being played, or left by a killed runner) has no lines in
    # results.jsonl: its attempts are its scene files, each labelled from the record it keeps.
    if scenes.is_dir():
        for path in scenes.iterdir():
            m = _SCENE_FILE.fullmatch(path.name)
            if m is None or int(m[1]) in finished:
                continue
            info = _recorded_info(path) or {}
            rec = {"round": int(m[1]), "attempt": int(m[2]), "outcome": "?", "scenario": "", **info}
            label = attempt_label(rec).strip() + " (round in progress)"
            entries[(rec["scenario"], int(m[1]), int(m[2]))] = (label, path)
    if not entries:
        if attempts:
            raise InvalidArgumentError(
                "run_dir",
                f"{run_dir} was recorded without --record-scenes (no scenes/): rerun with it",
            )
        raise InvalidArgumentError("run_dir", f"{run_dir} holds no recorded attempt yet")
    if rounds is not None:
        entries = {k: v for k, v in entries.items() if k[1] in rounds}
        if not entries:
            raise InvalidArgumentError(
                "--round", f"{run_dir} holds no recorded attempt of round(s) {sorted(rounds)}"
            )
    return [(label, _loader(path)) for _, (label, path) in sorted(entries.items())]
