"""A clutter run's folder: its records (results.jsonl), and the manifest that says how they
were made (manifest.json: the configuration, the commit, the machine, the detection model).

A run resumes into its folder only with the settings it was started with: a different seed,
scenario, sample count or detection model would mix two experiments in one set of records, so
it is refused, naming the first setting that differs. The settings in ``RESUMABLE`` may change:
where the services listen, how long to wait for them, and how many rounds to play. A folder
from before manifests is legacy: ``graspd bench summarize`` reads it; nothing resumes into it.
"""

from __future__ import annotations

import json
import re
import time
from dataclasses import asdict
from pathlib import Path

from graspd.schema.errors import InvalidArgumentError
from graspd.schema.files import write_atomic
from graspd.schema.machine import machine_record

MANIFEST = "manifest.json"
RESULTS = "results.jsonl"
RESUMABLE = frozenset(
    {
        "rounds",
        "out",
        "detection",
        "planner",
        "robot",
        "robot_token",
        "timeout_s",
        "retry_for_s",
        "round_retries",
    }
)
_SHA = re.compile(r"sha256:([0-9a-f]+)")


class RunMismatchError(InvalidArgumentError):
    """The folder holds a run made with other settings than this one."""


def read_results(path: Path) -> list[dict]:
    if not path.is_file():
        return []
    return [json.loads(line) for line in path.read_text().splitlines() if line.strip()]


def read_manifest(out: Path) -> dict | None:
    path = Path(out) / MANIFEST
    return json.loads(path.read_text()) if path.is_file() else None


def is_legacy(out: Path) -> bool:
    """Records without a manifest: made before runs recorded how they were made."""
    out = Path(out)
    return (out / RESULTS).is_file() and not (out / MANIFEST).is_file()


def config_record(config) -> dict:
    doc = json.loads(json.dumps(asdict(config), default=str))
    if doc.get("robot_token"):
        doc["robot_token"] = "(set, not recorded)"  # a secret has no place in a record
    return doc


def check_resumable(out: Path, record: dict) -> None:
    """Refuse to go on with a run in ``out`` that was made with other settings."""
    out = Path(out)
    if is_legacy(out):
        raise RunMismatchError(
            "out",
            f"{out} holds records from before manifests (legacy): `graspd bench summarize` "
            "reads them, but no run resumes into them; choose a new --out",
        )
    manifest = read_manifest(out)
    if manifest is None or not manifest.get("invocations"):
        return
    first = manifest["invocations"][0]["config"]
    for key in [*record, *(k for k in first if k not in record)]:
        if key in RESUMABLE:
            continue
        if first.get(key) != record.get(key):
            raise RunMismatchError(
                key,
                f"{out} holds a run made with {key}={first.get(key)!r}, this one has "
                f"{record.get(key)!r}; resume with the run's settings or choose a new --out",
            )


def check_model(out: Path, model: str) -> None:
    """Refuse to go on when the detection service's weights differ from the run's."""
    manifest = read_manifest(out) or {}
    recorded = [i.get("detection_model") for i in manifest.get("invocations", [])]
    recorded = [m for m in recorded if m]
    if not recorded:
        return
    then, now = _SHA.search(recorded[0]), _SHA.search(model)
    if then and now and then.group(1) != now.group(1):
        raise RunMismatchError(
            "detection",
            f"{out} holds a run scored by weights sha256:{then.group(1)}, the detection service "
            f"now runs sha256:{now.group(1)} ({model}); choose a new --out",
        )


class Manifest:
    """This invocation's entry in OUT/manifest.json, appended when it starts and completed
    once the first detection names the model. A run resumed elsewhere appends its own entry:
    its figures came from more than one machine."""

    def __init__(self, out: Path, record: dict) -> None:
        self.path = Path(out) / MANIFEST
        self.entry = {
            "started": time.strftime("%Y-%m-%dT%H:%M:%SZ", time.gmtime()),
            "config": record,
            **machine_record(),
            "detection_model": None,
        }
        doc = read_manifest(out) or {"kind": "clutter", "invocations": []}
        doc.setdefault("kind", "clutter")
        doc["invocations"].append(self.entry)
        self._write(doc)

    def model_known(self) -> bool:
        return self.entry["detection_model"] is not None

    def set_model(self, model: str) -> None:
        self.entry["detection_model"] = model
        doc = json.loads(self.path.read_text())
        doc["invocations"][-1] = self.entry
        self._write(doc)

    def _write(self, doc: dict) -> None:
        write_atomic(self.path, json.dumps(doc, indent=1))
