"""Intervals, pooling and paired comparisons of recorded clutter runs (graspd.clutter.stats
and ``graspd bench summarize / compare``), on synthetic records and on the records in
results/clutter."""

from __future__ import annotations

import json
from pathlib import Path

import pytest

from graspd.cli import main
from graspd.clutter import read_results, summarize
from graspd.clutter.stats import paired_difference, ratio_interval, round_totals
from tests.paths import RESULTS

DOCS = RESULTS / "clutter"


def fake_run(seed: int, outcomes: list[list[str]], scenario: str = "passive") -> list[dict]:
    """Records of a run: one round per entry, its executed outcomes ("success" / a cause /
    "no_feasible_plan"), ten objects each."""
    records = []
    for index, round_outcomes in enumerate(outcomes):
        rs = seed * 1000 + index
        for k, o in enumerate(round_outcomes):
            records.append(
                {
                    "type": "attempt",
                    "scenario": scenario,
                    "round": index,
                    "round_seed": rs,
                    "attempt": k,
                    "outcome": o if o in ("success", "no_feasible_plan") else "failure",
                    "failure_cause": None if o == "success" else o,
                    "seconds": {"detection": 1.0},
                }
            )
        records.append(
            {
                "type": "round",
                "scenario": scenario,
                "round": index,
                "round_seed": rs,
                "objects": 10,
                "end_reason": "tray_empty",
            }
        )
    return records


def write_run(folder: Path, records: list[dict]) -> Path:
    folder.mkdir(parents=True)
    (folder / "results.jsonl").write_text("".join(json.dumps(r) + "\n" for r in records))
    return folder


def test_interval_holds_the_rate_is_replayable_and_narrows_with_more_rounds():
    s, a = [8, 6, 9, 7, 5, 10], [10, 10, 10, 10, 10, 10]
    ci = ratio_interval(s, a)
    assert ci[0] < sum(s) / sum(a) < ci[1]
    assert ratio_interval(s, a) == ci  # seeded
    wide = ci[1] - ci[0]
    many = ratio_interval(s * 8, a * 8)
    assert many[1] - many[0] < 0.6 * wide
    assert ratio_interval([5], [10]) is None
    assert ratio_interval([10, 10, 10], [10, 10, 10]) == [1.0, 1.0]


def test_rounds_differ_more_than_attempts_say_so_the_interval_is_wider_than_binomial():
    # Half the rounds all successes, half all failures: 50% overall, but by round it is a coin
    # flip per round, so the interval is far wider than a binomial one over 120 attempts
    # (about +-9 points).
    s, a = [10, 0] * 6, [10, 10] * 6
    lo, hi = ratio_interval(s, a)
    assert hi - lo > 0.4


def test_pooling_keys_rounds_by_seed_so_an_unfinished_round_is_not_mixed_in():
    done = fake_run(1, [["success"] * 10, ["success", "dropped_after_lift"]])
    # seed 2: round 0 finished, round 1 in progress (its attempts, no round line yet)
    partial = [
        r
        for r in fake_run(2, [["success", "perception"], ["perception"] * 5])
        if not (r["type"] == "round" and r["round"] == 1)
    ]
    s = summarize(done + partial)["passive"]
    assert s["rounds"] == 3
    assert s["attempts"] == 10 + 2 + 2
    assert s["successes"] == 10 + 1 + 1
    assert s["runner_seeds"] == [1, 2]
    lo, hi = s["grasp_success_rate_ci95"]
    assert lo <= s["grasp_success_rate"] <= hi


def test_paired_difference_of_a_run_with_itself_is_zero_and_a_clear_gain_excludes_zero():
    base = fake_run(1, [["success"] * 5 + ["dropped_after_lift"] * 5 for _ in range(10)])
    better = fake_run(1, [["success"] * 9 + ["dropped_after_lift"] for _ in range(10)])
    same = paired_difference(round_totals(base), round_totals(base))["passive"]
    assert same["rounds"] == 10
    assert same["grasp_success_rate"]["difference"] == 0.0
    assert same["grasp_success_rate"]["difference_ci95"] == [0.0, 0.0]
    gain = paired_difference(round_totals(better), round_totals(base))["passive"]
    e = gain["grasp_success_rate"]
    assert e["difference"] == pytest.approx(0.4)
    assert e["difference_ci95"][0] > 0.3
    # no_feasible_plan events are not attempts; rounds only one run has are left out
    other = fake_run(1, [["success", "no_feasible_plan"]] + [["success"]] * 12)
    d = paired_difference(round_totals(other), round_totals(base))["passive"]
    assert d["rounds"] == 10
    assert d["grasp_success_rate"]["a"] == 1.0


def test_cli_pools_the_two_passive_seeds_of_docs_and_refuses_a_round_twice(tmp_path, capsys):
    runs = [DOCS / "passive_section11_net", DOCS / "passive_seed2_section11_net"]
    png = tmp_path / "pooled.png"
    assert main(["bench", "summarize", *map(str, runs), "--json", "--png", str(png)]) == 0
    pooled = json.loads(capsys.readouterr().out)["passive"]
    parts = [summarize(read_results(r / "results.jsonl"))["passive"] for r in runs]
    for key in ("rounds", "objects", "attempts", "successes"):
        assert pooled[key] == sum(p[key] for p in parts)
    assert pooled["runner_seeds"] == [1, 2]
    lo, hi = pooled["grasp_success_rate_ci95"]
    assert lo < pooled["grasp_success_rate"] < hi
    assert png.read_bytes()[:4] == b"\x89PNG"

    assert main(["bench", "summarize", str(runs[0]), str(DOCS / "passive")]) == 2
    err = capsys.readouterr().err
    assert "round seed 1000 (passive)" in err and "twice" in err


def test_cli_compare_pairs_rounds_and_names_bad_folders(tmp_path, capsys):
    a = write_run(tmp_path / "a", fake_run(1, [["success"] * 9 + ["perception"]] * 4))
    b = write_run(tmp_path / "b", fake_run(1, [["success"] * 5 + ["perception"] * 5] * 4))
    assert main(["bench", "compare", str(a), str(b), "--json"]) == 0
    d = json.loads(capsys.readouterr().out)["passive"]
    assert d["rounds"] == 4
    assert d["grasp_success_rate"]["difference"] == pytest.approx(0.4)

    # DIR,DIR pools seeds on either side; rounds pair by seed, not by folder
    a2 = write_run(tmp_path / "a2", fake_run(2, [["success"] * 10] * 2))
    b2 = write_run(tmp_path / "b2", fake_run(2, [["perception"] * 10] * 2))
    assert main(["bench", "compare", f"{a},{a2}", f"{b2},{b}", "--json"]) == 0
    d = json.loads(capsys.readouterr().out)["passive"]
    assert d["rounds"] == 6
    assert d["grasp_success_rate"]["a"] == pytest.approx((36 + 20) / 60)
    assert d["grasp_success_rate"]["b"] == pytest.approx(20 / 60)

    elsewhere = write_run(tmp_path / "c", fake_run(7, [["success"]] * 2))
    assert main(["bench", "compare", str(a), str(elsewhere)]) == 2
    assert "share no round" in capsys.readouterr().err
    assert main(["bench", "compare", str(a), str(tmp_path / "missing")]) == 2
    assert "missing/results.jsonl does not exist" in capsys.readouterr().err
    bad = tmp_path / "bad"
    bad.mkdir()
    (bad / "results.jsonl").write_text("{not json\n")
    assert main(["bench", "summarize", str(bad)]) == 2
    assert "is not JSON lines" in capsys.readouterr().err
    (bad / "results.jsonl").write_text('{"type": "round", "scenario": "passive"}\n[1, 2]\n')
    assert main(["bench", "summarize", str(bad)]) == 2
    assert "line 2 is not a clutter record" in capsys.readouterr().err


def test_same_failure_rule_counts_in_the_round_or_in_a_row():
    from graspd.clutter import SameFailureRule

    drop = ("051_large_clamp", "dropped_after_lift")
    other = ("011_banana", "dropped_after_lift")
    seq = [
        ("failure", drop),
        ("success", ("065-b_cups", None)),
        ("failure", drop),
        ("no_feasible_plan", (None, "no_feasible_plan")),
        ("failure", (None, "perception")),  # no object: cannot repeat on one
        ("failure", drop),
    ]
    total = SameFailureRule(3)
    assert [total.ends_round(*a) for a in seq] == [False] * 5 + [True]
    row = SameFailureRule(3, in_a_row=True)
    assert not any(row.ends_round(*a) for a in seq)
    row = SameFailureRule(3, in_a_row=True)
    steps = [("failure", drop), ("no_feasible_plan", (None, "no_feasible_plan")), ("failure", drop)]
    assert [row.ends_round(*a) for a in steps] == [False, False, False]
    assert row.ends_round("failure", drop)  # a plan-less attempt does not break the row
    row = SameFailureRule(3, in_a_row=True)
    for a in [("failure", drop), ("failure", drop), ("failure", other)]:
        assert not row.ends_round(*a)
