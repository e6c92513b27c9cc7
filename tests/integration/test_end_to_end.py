"""All three services as processes on loopback, the clutter runner against them: a short
round, its result file and summary; a runner killed mid-round and restarted loses no attempt
and repeats no finished round."""

from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
import time
from contextlib import ExitStack

import pytest

from graspd.clutter import read_results
from graspd.processes import service_process
from graspd.viewer.runs import recorded_scenes
from graspd.viewer.scene import Scene, scene_path

pytestmark = pytest.mark.processes

ROUND_ATTEMPTS = "3"


@pytest.fixture(scope="module")
def services(tmp_path_factory):
    logs = tmp_path_factory.mktemp("logs")
    with ExitStack() as stack:
        # Each test's runner is a new client: a short lease lets it take the robot over from
        # the previous test's finished runner.
        flags = {"robot": ("--lease-s", "2")}
        yield {
            name: stack.enter_context(
                service_process(name, *flags.get(name, ()), log_path=logs / f"{name}.log")
            )
            for name in ("detection", "planner", "robot")
        }


def _bench(services, out, rounds, scenario="passive"):
    return [
        sys.executable,
        "-m",
        "graspd.cli",
        "bench",
        "clutter",
        "--scenario",
        scenario,
        "--rounds",
        str(rounds),
        "--seed",
        "5",
        "--out",
        str(out),
        "--json",
        "--num-samples",
        "150",
        "--retry-sample-factor",
        "2",
        "--max-attempts",
        ROUND_ATTEMPTS,
        "--detection",
        services["detection"].grpc_address,
        "--planner",
        services["planner"].grpc_address,
        "--robot",
        services["robot"].grpc_address,
    ]


def test_one_short_round_end_to_end(services, tmp_path):
    out = subprocess.run(
        [*_bench(services, tmp_path, 1), "--record-scenes"],
        capture_output=True,
        text=True,
        timeout=600,
    )
    assert out.returncode == 0, out.stderr[-3000:]
    # --json alone: standard output is one JSON document (progress went to standard error),
    # so `graspd bench clutter ... --json | python -m json.tool` works.
    summary = json.loads(out.stdout)
    assert "round 0 attempt 0:" in out.stderr
    tool = subprocess.run(
        [sys.executable, "-m", "json.tool"], input=out.stdout, capture_output=True, text=True
    )
    assert tool.returncode == 0 and json.loads(tool.stdout) == summary
    records = read_results(tmp_path / "results.jsonl")
    attempts = [r for r in records if r["type"] == "attempt"]
    rounds = [r for r in records if r["type"] == "round"]
    assert len(rounds) == 1 and rounds[0]["objects"] == 10
    assert set(rounds[0]["righted"]) <= set(rounds[0]["object_names"])
    assert summary["objects_righted"] == len(rounds[0]["righted"])
    assert 1 <= len(attempts) <= int(ROUND_ATTEMPTS)
    # The planner's finer reasons add up to its four counts.
    for a in attempts:
        assert sum(a["prune_reasons"].values()) == sum(a["pruned"].values()), a
    # The run's manifest: its configuration, machine, versions, commit and detection model.
    manifest = json.loads((tmp_path / "manifest.json").read_text())
    (run,) = manifest["invocations"]
    assert run["config"]["seed"] == 5 and run["config"]["num_samples"] == 150
    assert run["cpu"]["model"] and isinstance(run["cpu"]["isa"], list)
    assert run["versions"]["pybullet"] and run["versions"]["torch"]
    assert run["detection_model"].startswith("15-channel LeNet ")
    # ... and each service's own account of itself (GetServerInfo), secrets left out
    described = run["services"]
    assert {s: described[s]["service"] for s in described} == {
        "detection": "detection",
        "planner": "planner",
        "robot": "robot",
    }
    assert described["detection"]["model"].startswith("15-channel LeNet ")
    assert described["robot"]["settings"]["pad_friction"] > 0
    assert described["robot"]["settings"]["lease_s"] == 2
    for a in attempts:
        assert a["outcome"] in ("success", "failure", "no_feasible_plan")
        assert set(a["seconds"]) >= {"robot_capture", "detection", "planner"}
        if a["outcome"] != "no_feasible_plan":
            assert a["utility"] is not None
            # the runner's width range, asked of the detector and the planner
            assert 0.03 <= a["grasp"]["width_m"] <= 0.07
    # --retry-sample-factor 2: after each attempt with no feasible plan the next samples
    # twice as many candidates; passive (--above-plane auto) samples the floor too
    in_a_row = 0
    for a in attempts:
        assert a["num_samples"] == 150 * 2**in_a_row
        assert a["sample_above_plane_m"] is None
        in_a_row = in_a_row + 1 if a["outcome"] == "no_feasible_plan" else 0
    executed = [a for a in attempts if a["outcome"] != "no_feasible_plan"]
    assert summary["attempts"] == len(executed)
    assert summary["objects"] == 10
    assert summary["objects_removed"] == sum(a["outcome"] == "success" for a in executed)
    assert set(summary) >= {
        "grasp_success_rate",
        "objects",
        "objects_removed",
        "attempts",
        "failures",
    }
    assert (tmp_path / "summary.png").read_bytes()[:4] == b"\x89PNG"
    # --record-scenes: each attempt's scene beside results.jsonl, what the viewer replays
    for a in attempts:
        path = scene_path(tmp_path, a["round"], a["attempt"])
        scene = Scene.from_npz(path)
        assert len(scene.grasps) == a["grasps_detected"], a
        assert scene.info["outcome"] == a["outcome"] and not any(
            k.startswith("_") for k in scene.info
        )
        assert len(scene.reasons) == len(scene.grasps)
        assert scene.reasons.count("planned") == a["plans"]
        assert len(scene.points) > 1000 and len(scene.viewpoints) >= 1
        assert scene.title.startswith(f"passive round 0 attempt {a['attempt']}: {a['outcome']}")
        if a["outcome"] == "no_feasible_plan":
            assert scene.chosen == -1
        else:
            assert 0 <= scene.chosen < len(scene.grasps)
            assert scene.reasons[scene.chosen] == "planned"
        print(f"scene {path.name}: {path.stat().st_size} bytes, {len(scene.points)} points")
    listed = recorded_scenes(tmp_path)
    assert [label for label, _ in listed] == [
        f"passive r0 a{a['attempt']} {a['outcome']}" for a in attempts
    ]
    # Resuming into this folder with another seed would mix two runs: refused, naming it,
    # before any round is played.
    other = _bench(services, tmp_path, 1)
    other[other.index("--seed") + 1] = "6"
    refused = subprocess.run(other, capture_output=True, text=True, timeout=120)
    assert refused.returncode != 0 and refused.stdout == ""
    assert "seed" in refused.stderr and "seed=5" in refused.stderr, refused.stderr
    assert read_results(tmp_path / "results.jsonl") == records


def test_killed_runner_resumes_without_losing_or_repeating(services, tmp_path):
    cmd = _bench(services, tmp_path, 2)
    proc = subprocess.Popen(cmd, stdout=subprocess.DEVNULL, stderr=open(tmp_path / "err", "w"))
    results = tmp_path / "results.jsonl"
    t0 = time.monotonic()
    # Wait until round 0 is committed, then kill the runner in the middle of round 1.
    while not any(r["type"] == "round" for r in read_results(results)):
        assert proc.poll() is None, (tmp_path / "err").read_text()[-2000:]
        assert time.monotonic() - t0 < 400
        time.sleep(0.2)
    time.sleep(2.0)
    os.kill(proc.pid, signal.SIGKILL)
    proc.wait()
    before = read_results(results)
    assert [r["round"] for r in before if r["type"] == "round"] == [0]
    out = subprocess.run(cmd, capture_output=True, text=True, timeout=600)
    assert out.returncode == 0, out.stderr[-3000:]
    after = read_results(results)
    assert after[: len(before)] == before, "recorded lines changed"
    assert [r["round"] for r in after if r["type"] == "round"] == [0, 1]
    keys = [(r["round"], r["attempt"]) for r in after if r["type"] == "attempt"]
    assert len(keys) == len(set(keys)), "an attempt was recorded twice"
    for rnd in (0, 1):
        n = [a for r, a in keys if r == rnd]
        assert n == list(range(len(n))), f"round {rnd} lost an attempt"


@pytest.mark.parametrize("victim", ["detection", "robot"])
def test_a_service_killed_mid_round_is_waited_for(tmp_path, victim):
    """SIGKILL one service during a round and start it again on the same ports: the runner
    waits and retries; a restarted robot has lost the scene, so the round is redone. Either
    way every attempt is recorded exactly once."""
    from graspd.processes import free_port

    logs = tmp_path / "logs"
    logs.mkdir()
    ports = {n: (free_port(), free_port()) for n in ("detection", "planner", "robot")}
    with ExitStack() as stack:
        procs = {
            n: stack.enter_context(
                service_process(n, log_path=logs / f"{n}.log", grpc_port=g, http_port=h)
            )
            for n, (g, h) in ports.items()
        }
        runner = subprocess.Popen(
            _bench(procs, tmp_path / "out", 1),
            stdout=subprocess.PIPE,
            stderr=subprocess.STDOUT,
            text=True,
        )
        # Kill it once the first attempt is done: the round is under way and has a scene.
        seen = ""
        while "attempt 0:" not in seen:
            line = runner.stdout.readline()
            assert line, "the runner stopped before its first attempt"
            seen += line
        os.kill(procs[victim].pid, signal.SIGKILL)
        time.sleep(2.0)
        g, h = ports[victim]
        stack.enter_context(
            service_process(victim, log_path=logs / f"{victim}2.log", grpc_port=g, http_port=h)
        )
        out, _ = runner.communicate(timeout=600)
        out = seen + out
    assert runner.returncode == 0, out[-3000:]
    assert f"{victim} service unavailable" in out
    if victim == "robot":
        assert "redoing it" in out
    records = read_results(tmp_path / "out" / "results.jsonl")
    assert [r["round"] for r in records if r["type"] == "round"] == [0]
    keys = [r["attempt"] for r in records if r["type"] == "attempt"]
    assert keys == list(range(len(keys))) and keys
