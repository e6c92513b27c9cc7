"""The paper's results table from recorded rounds, and its chart."""

from __future__ import annotations

from collections import Counter
from pathlib import Path

from graspd.clutter.protocol import CAUSES
from graspd.clutter.stats import rate_intervals, round_key, round_totals
from graspd.schema.files import write_atomic


def summarize(records: list[dict]) -> dict:
    """The paper's results table per scenario, from the recorded rounds and attempts (of one
    run, or of several with different seeds pooled), with 95% intervals from resampling the
    rounds (stats.py)."""
    out: dict[str, dict] = {}
    totals = round_totals(records)
    for scenario in sorted({r["scenario"] for r in records}):
        rounds = [r for r in records if r["type"] == "round" and r["scenario"] == scenario]
        # Keyed by round seed, so that pooled runs (graspd bench summarize) do not mix one
        # run's unfinished round into another's finished round of the same index.
        done = {round_key(r) for r in rounds}
        attempts = [
            r
            for r in records
            if r["type"] == "attempt" and r["scenario"] == scenario and round_key(r) in done
        ]
        mine = [t for t in totals if t.scenario == scenario]  # the counts, once (stats.py)
        executed = sum(t.attempts for t in mine)
        successes = sum(t.successes for t in mine)
        objects = sum(t.objects for t in mine)
        failures = Counter(a["failure_cause"] for a in attempts if a["failure_cause"])
        secs: dict[str, list[float]] = {}
        for a in attempts:
            for k, v in a["seconds"].items():
                secs.setdefault(k, []).append(v)
        out[scenario] = {
            "rounds": len(rounds),
            "objects": objects,
            "objects_removed": successes,
            "attempts": executed,
            "successes": successes,
            "failures": executed - successes,
            "grasp_success_rate": successes / executed if executed else None,
            "clearance_rate": successes / objects if objects else None,
            **rate_intervals(mine),
            "runner_seeds": sorted({round_key(r) // 1000 for r in rounds}),
            "failure_causes": {c: failures.get(c, 0) for c in CAUSES},
            "end_reasons": dict(Counter(r["end_reason"] for r in rounds)),
            # Rounds recorded before righting existed carry no list.
            "objects_righted": sum(len(r.get("righted", ())) for r in rounds),
            "mean_seconds": {k: sum(v) / len(v) for k, v in secs.items()},
        }
    return out


def summary_png(summary: dict, path: Path) -> Path:
    import io

    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    scenarios = list(summary)
    fig, (a, b) = plt.subplots(1, 2, figsize=(10, 4))
    x = range(len(scenarios))
    sr = [100 * (summary[s]["grasp_success_rate"] or 0) for s in scenarios]
    cl = [100 * (summary[s]["clearance_rate"] or 0) for s in scenarios]
    a.bar([i - 0.2 for i in x], sr, 0.4, label="grasp success rate")
    a.bar([i + 0.2 for i in x], cl, 0.4, label="objects cleared")
    paper = {"passive": (84, 77), "active": (93, 90)}
    for i, s in enumerate(scenarios):
        if s in paper:
            a.plot([i - 0.4, i], [paper[s][0]] * 2, "k--", lw=1)
            a.plot([i, i + 0.4], [paper[s][1]] * 2, "k:", lw=1)
    a.set_xticks(list(x), scenarios)
    a.set_ylim(0, 100)
    a.set_ylabel("%")
    a.set_title("clutter removal (dashed: paper's Baxter)")
    a.legend(loc="lower right", fontsize=8)
    bottom = [0] * len(scenarios)
    for cause in CAUSES:
        vals = [summary[s]["failure_causes"][cause] for s in scenarios]
        b.bar(list(x), vals, 0.5, bottom=bottom, label=cause)
        bottom = [p + v for p, v in zip(bottom, vals, strict=True)]
    b.set_xticks(list(x), scenarios)
    b.set_title("failures by cause")
    b.legend(fontsize=8)
    fig.tight_layout()
    buf = io.BytesIO()
    fig.savefig(buf, format="png", dpi=100)
    plt.close(fig)
    return write_atomic(path, buf.getvalue())
