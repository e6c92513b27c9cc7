"""A clutter run's folder: its records (results.jsonl), and the manifest that says how they
were made (manifest.json: the configuration, the commit, the machine, the detection model).

A run resumes into its folder only with the settings it was started with: a different seed,
scenario, sample count or detection model would mix two experiments in one set of records, so
it is refused, naming the first setting that differs. The settings in ``RESUMABLE`` may change:
where the services listen, how long to wait for them, how many rounds to play, and whether the
attempts' scenes are kept. A folder from before manifests is legacy: ``graspd bench summarize``
reads it; nothing resumes into it.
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
        "record_scenes",
    }
)
_SHA = re.compile(r"sha256:([0-9a-f]+)")
# Service settings that say how a service serves, not what it computes: they may differ
# between the invocations of one run (a resumed run may use other ports, threads or limits).
SERVICE_OPERATIONAL = frozenset(
    {
        "host",
        "grpc_port",
        "http_port",
        "grpc_workers",
        "max_message_bytes",
        "shutdown_grace_s",
        "shutdown_delay_s",
        "log_level",
        "token",
        "rate_limit_rps",
        "max_request_s",
        "max_request_memory_mb",
        "max_in_flight_mb",
        "threads",
        "max_concurrent",
        "light_slots",
        "light_max_samples",
        "light_max_points",
        "max_points",
        "max_grasps",
        "lease_s",
    }
)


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


def check_services(out: Path, services: dict[str, dict]) -> None:
    """Refuse to go on when a service computes differently from the run's first invocation:
    another version or a setting outside ``SERVICE_OPERATIONAL`` (the detection model is
    checked by check_model, once the first detection names it)."""
    manifest = read_manifest(out) or {}
    first = next(
        (i.get("services") for i in manifest.get("invocations", []) if i.get("services")), None
    )
    if not first:
        return
    for name, now in services.items():
        then = first.get(name)
        if then is None:
            continue
        if then.get("version") != now.get("version"):
            raise RunMismatchError(
                f"{name}.version",
                f"{out} holds a run made with graspd-services {then.get('version')!r} as its "
                f"{name} service, which is now {now.get('version')!r}; choose a new --out",
            )
        before, after = then.get("settings", {}), now.get("settings", {})
        for key in [*after, *(k for k in before if k not in after)]:
            if key not in SERVICE_OPERATIONAL and before.get(key) != after.get(key):
                raise RunMismatchError(
                    f"{name}.{key}",
                    f"{out} holds a run made with the {name} service's {key}="
                    f"{before.get(key)!r}, which now has {after.get(key)!r}; start it with the "
                    "run's settings or choose a new --out",
                )


class Manifest:
    """This invocation's entry in OUT/manifest.json, appended when it starts, completed with
    the services' own account of themselves and, once the first detection names it, the
    model. A run resumed elsewhere appends its own entry: its figures came from more than one
    machine."""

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

    def set_services(self, services: dict[str, dict]) -> None:
        """What each service said of itself (GetServerInfo): version, commit, settings."""
        self.entry["services"] = services
        doc = json.loads(self.path.read_text())
        doc["invocations"][-1] = self.entry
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
