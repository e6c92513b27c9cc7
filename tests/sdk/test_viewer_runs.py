"""A recorded clutter run's scenes (graspd.viewer.runs) and the viewer's server fed scenes as a
live run adds them (graspd.viewer.server), on synthetic scenes: no service is started."""

from __future__ import annotations

import json
import socket
import urllib.error
import urllib.request

import numpy as np
import pytest

from graspd.grasps import GraspSet
from graspd.schema.errors import InvalidArgumentError
from graspd.viewer.runs import recorded_scenes
from graspd.viewer.scene import Scene, scene_path
from graspd.viewer.server import ViewerServer


def _scene(n_points: int = 40, n_grasps: int = 3, seed: int = 0, **kwargs) -> Scene:
    rng = np.random.default_rng(seed)
    grasps = GraspSet(
        positions=rng.random((n_grasps, 3)),
        quaternions=np.tile([0.0, 0.0, 0.0, 1.0], (n_grasps, 1)),
        widths_m=np.full(n_grasps, 0.05),
        scores=np.linspace(0.9, 0.6, n_grasps),
        sample_points=rng.random((n_grasps, 3)),
        frame_id="world",
    )
    return Scene(points=rng.random((n_points, 3)), grasps=grasps, **kwargs)


def _attempt(round_index: int, attempt: int, outcome: str = "success") -> dict:
    return {
        "type": "attempt",
        "scenario": "passive",
        "round": round_index,
        "attempt": attempt,
        "outcome": outcome,
        "object_name": "035_power_drill" if outcome == "success" else None,
    }


def _round(round_index: int) -> dict:
    return {"type": "round", "scenario": "passive", "round": round_index}


def _write_run(run, records: list[dict], scenes: bool = True) -> None:
    run.mkdir(parents=True, exist_ok=True)
    (run / "results.jsonl").write_text("".join(json.dumps(r) + "\n" for r in records))
    if scenes:
        for i, r in enumerate(x for x in records if x["type"] == "attempt"):
            _scene(n_points=10 + i, info=r).save(scene_path(run, r["round"], r["attempt"]))


# --- recorded_scenes ---------------------------------------------------------------------


def test_recorded_scenes_follow_the_rounds_and_attempts_in_order(tmp_path):
    # results.jsonl in the order rounds were committed: round 1 before round 0 would be odd,
    # but the listing sorts by (scenario, round, attempt) whatever the file's order
    records = [
        _attempt(1, 0, "failure"),
        _attempt(1, 1),
        _round(1),
        _attempt(0, 0, "no_feasible_plan"),
        _attempt(0, 1),
        _round(0),
    ]
    _write_run(tmp_path, records)
    listed = recorded_scenes(tmp_path)
    assert [label for label, _ in listed] == [
        "passive r0 a0 no_feasible_plan",
        "passive r0 a1 success",
        "passive r1 a0 failure",
        "passive r1 a1 success",
    ]
    scene = listed[2][1]()
    assert isinstance(scene, Scene)
    assert scene.info["round"] == 1 and scene.info["attempt"] == 0
    assert len(scene.grasps) == 3


def test_recorded_scenes_load_only_when_asked(tmp_path):
    _write_run(tmp_path, [_attempt(0, 0), _attempt(0, 1), _round(0)])
    listed = recorded_scenes(tmp_path)
    # listing reads no scene: a broken file shows up when its scene is asked for, not before
    scene_path(tmp_path, 0, 1).write_bytes(b"not a zip")
    assert len(recorded_scenes(tmp_path)) == 2
    assert listed[0][1]().info["attempt"] == 0
    with pytest.raises(InvalidArgumentError, match="run_dir"):
        listed[1][1]()


def test_a_round_in_progress_is_listed_from_its_scene_files(tmp_path):
    # round 0 committed; round 1 being played has two scene files and no lines yet
    _write_run(tmp_path, [_attempt(0, 0), _round(0)])
    _scene(info=_attempt(1, 0, "failure")).save(scene_path(tmp_path, 1, 0))
    _scene(info=_attempt(1, 1)).save(scene_path(tmp_path, 1, 1))
    labels = [label for label, _ in recorded_scenes(tmp_path)]
    assert labels == [
        "passive r0 a0 success",
        "passive r1 a0 failure (round in progress)",
        "passive r1 a1 success (round in progress)",
    ]
    # the first attempt of a first round, before results.jsonl exists
    fresh = tmp_path / "fresh"
    _scene(info=_attempt(0, 0)).save(scene_path(fresh, 0, 0))
    ((label, load),) = recorded_scenes(fresh)
    assert label == "passive r0 a0 success (round in progress)"
    assert load().info["outcome"] == "success"


def test_a_folder_that_is_no_recorded_run_is_refused_clearly(tmp_path):
    with pytest.raises(InvalidArgumentError, match=r"run_dir: .*neither results\.jsonl nor scenes"):
        recorded_scenes(tmp_path)
    _write_run(tmp_path, [_attempt(0, 0), _round(0)], scenes=False)
    with pytest.raises(InvalidArgumentError, match=r"run_dir: .*without --record-scenes"):
        recorded_scenes(tmp_path)


# --- the server, fed scenes live -----------------------------------------------------------


def _get(url: str) -> tuple[int, bytes]:
    try:
        with urllib.request.urlopen(url, timeout=10) as r:
            return r.status, r.read()
    except urllib.error.HTTPError as exc:
        return exc.code, exc.read()


@pytest.fixture
def viewer():
    servers: list[ViewerServer] = []

    def start(**kwargs) -> ViewerServer:
        server = ViewerServer("127.0.0.1", 0, **kwargs)
        servers.append(server)
        return server.start()

    yield start
    for server in servers:
        server.close()


def _base(server: ViewerServer) -> str:
    return f"http://127.0.0.1:{server.httpd.server_address[1]}"


def test_the_server_shows_scenes_as_they_are_added(viewer):
    server = viewer(title="live")
    base = _base(server)
    status, body = _get(base + "/api/scenes")
    assert status == 200 and json.loads(body)["version"] == 0
    server.add("passive r0 a0 success", _scene(n_points=40))
    server.add("passive r0 a1 failure", lambda: _scene(n_points=25, seed=1))
    status, body = _get(base + "/api/scenes")
    listing = json.loads(body)
    assert status == 200 and listing["version"] == 2
    assert [s["label"] for s in listing["scenes"]] == [
        "passive r0 a0 success",
        "passive r0 a1 failure",
    ]
    status, body = _get(base + "/api/scenes/1")
    assert status == 200
    scene = json.loads(body)
    assert scene["point_count"] == 25 and len(scene["grasps"]["width"]) == 3
    assert _get(base + "/api/scenes/0")[0] == 200
    status, body = _get(base + "/api/scenes/2")
    assert status == 404 and "error" in json.loads(body)


def test_a_long_live_run_holds_only_the_last_scenes(viewer):
    server = viewer(live=True, max_held=2)
    loads = []
    server.add("recorded", lambda: loads.append(1) or _scene(n_points=10))  # a file: kept
    for i in range(4):
        server.add(f"attempt {i}", _scene(n_points=20 + i))
    held = [e for _, e in server._entries if isinstance(e, Scene)]
    assert len(held) == 2 and len(server) == 5
    status, body = _get(_base(server) + "/api/scenes/1")
    assert status == 410 and "--record-scenes" in json.loads(body)["error"]
    assert json.loads(_get(_base(server) + "/api/scenes/4")[1])["point_count"] == 23
    assert _get(_base(server) + "/api/scenes/0")[0] == 200 and loads == [1]
    listing = json.loads(_get(_base(server) + "/api/scenes")[1])
    assert listing["live"] and [s["label"] for s in listing["scenes"]][1] == "attempt 0"


def test_a_viewer_with_a_token_refuses_requests_without_it(viewer):
    server = viewer(token="s3cret")
    server.add("one", _scene())
    base = _base(server)
    assert _get(base + "/api/scenes")[0] == 401
    assert _get(base + "/api/scenes?token=wrong")[0] == 401
    status, body = _get(base + "/api/scenes?token=s3cret")
    assert status == 200 and json.loads(body)["version"] == 1
    assert server.url.endswith("?token=s3cret")


def test_a_busy_port_or_an_open_host_without_token_is_refused_naming_the_option():
    with socket.socket() as taken:
        taken.bind(("127.0.0.1", 0))
        taken.listen()
        port = taken.getsockname()[1]
        with pytest.raises(InvalidArgumentError, match="--port") as info:
            ViewerServer("127.0.0.1", port)
        assert info.value.field == "--port" and str(port) in info.value.problem
    with pytest.raises(InvalidArgumentError, match="--host") as info:
        ViewerServer("0.0.0.0", 0)
    assert info.value.field == "--host"


def test_bench_clutter_view_on_a_busy_port_is_a_clear_error(tmp_path, capsys):
    from graspd.cli import main

    with socket.socket() as taken:
        taken.bind(("127.0.0.1", 0))
        taken.listen()
        port = taken.getsockname()[1]
        rc = main(
            [
                "bench",
                "clutter",
                "--scenario",
                "passive",
                "--out",
                str(tmp_path / "run"),
                "--view",
                "--view-port",
                str(port),
            ]
        )
    err = capsys.readouterr().err
    assert rc == 2
    assert err.startswith("graspd: error: --view-port:") and "Traceback" not in err
    assert "pick another --view-port" in err
    assert not (tmp_path / "run").exists()  # refused before any service is looked for
