"""The command line's rules: --json alone is JSON on standard output and nothing else there;
no service listening is said at once, with the addresses tried; a run folder resumes only with
its own settings; a command whose extra is missing says which."""

from __future__ import annotations

import argparse
import json
import shutil
import subprocess
import sys
import time

import pytest

from graspd.cli import main
from graspd.cli.plugins import _add_missing
from graspd.clutter import ClutterConfig
from graspd.clutter.records import Manifest, config_record
from graspd.processes import free_port
from tests.paths import RESULTS, ROOT

RUN = RESULTS / "clutter" / "active"


def graspd(*argv: str, timeout: float = 120) -> subprocess.CompletedProcess:
    return subprocess.run(
        [sys.executable, "-m", "graspd.cli", *argv],
        capture_output=True,
        text=True,
        timeout=timeout,
        cwd=ROOT,
    )


def test_json_alone_is_one_document_on_stdout_and_json_file_leaves_stdout_empty(tmp_path):
    out = graspd("bench", "summarize", str(RUN), "--json")
    assert out.returncode == 0, out.stderr
    assert json.loads(out.stdout)["active"]["rounds"] > 0
    target = tmp_path / "summary.json"
    out = graspd("bench", "summarize", str(RUN), "--json", str(target))
    assert out.returncode == 0 and out.stdout == ""
    assert json.loads(target.read_text())["active"]["rounds"] > 0
    assert f"wrote {target}" in out.stderr


def test_bench_clutter_with_no_service_says_where_it_looked_at_once(tmp_path):
    ports = [str(free_port()) for _ in range(3)]
    t0 = time.monotonic()
    out = graspd(
        "bench", "clutter", "--scenario", "passive", "--out", str(tmp_path / "run"),
        "--detection", f"127.0.0.1:{ports[0]}", "--planner", f"127.0.0.1:{ports[1]}",
        "--robot", f"127.0.0.1:{ports[2]}", "--json",
    )  # fmt: skip
    assert time.monotonic() - t0 < 60
    assert out.returncode != 0 and out.stdout == ""
    assert "Traceback" not in out.stderr
    for port in ports:
        assert f"127.0.0.1:{port}" in out.stderr
    assert "--start-services" in out.stderr


def _recorded(folder, **settings) -> None:
    folder.mkdir(parents=True)
    Manifest(folder, config_record(ClutterConfig(scenario="passive", out=folder, **settings)))


@pytest.mark.parametrize(
    ("flags", "setting"),
    [
        (["--seed", "2"], "seed"),
        (["--num-samples", "300"], "num_samples"),
        (["--mirror-average"], "mirror_average"),
    ],
)
def test_resuming_into_a_run_made_with_other_settings_is_refused(tmp_path, capsys, flags, setting):
    run = tmp_path / "run"
    _recorded(run, seed=1, rounds=15)
    argv = ["bench", "clutter", "--scenario", "passive", "--out", str(run), "--seed", "1"]
    code = main([*argv, *flags])
    err = capsys.readouterr().err
    assert code == 2
    assert f"{setting}:" in err and "choose a new --out" in err
    # The settings a run may change (its rounds, where the services are) pass the check and
    # get as far as looking for the services.
    with pytest.raises(SystemExit) as info:
        main([*argv, "--rounds", "30", "--detection", f"127.0.0.1:{free_port()}"])
    assert "no service answers" in str(info.value)


def test_a_folder_from_before_manifests_is_never_resumed(tmp_path, capsys):
    legacy = tmp_path / "legacy"
    shutil.copytree(RUN, legacy)
    (legacy / "manifest.json").unlink(missing_ok=True)
    code = main(["bench", "clutter", "--scenario", "active", "--out", str(legacy)])
    assert code == 2 and "legacy" in capsys.readouterr().err
    # summarize still reads it, and says that it is legacy
    assert main(["bench", "summarize", str(legacy), "--json"]) == 0
    captured = capsys.readouterr()
    assert json.loads(captured.out)["active"]["rounds"] > 0
    assert "legacy" in captured.err


def test_a_command_whose_extra_is_missing_names_the_install():
    parser = argparse.ArgumentParser(prog="graspd")
    sub = parser.add_subparsers()
    _add_missing(sub, "train", "train")
    args = parser.parse_args(["train", "--data", "d", "--out", "w.pt"])
    with pytest.raises(SystemExit) as info:
        args.fn(args)
    assert "pip install ./clients/python '.[train]'" in str(info.value)
