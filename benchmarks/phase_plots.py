"""Plot a run trained in phases: the learning curve across the phases and the last net's
precision-recall curves on several held-out sets.

    python -m benchmarks.phase_plots --phases runs/phase1.pt runs/phase2.pt ... \\
        --evals A=eval_a.json B=eval_b.json --out results/classifier/section14.png

--phases: the weights files in training order (their metadata beside them, WEIGHTS.json, or
inside them); --evals: LABEL=FILE, each the output of `graspd evaluate --json`.
"""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path


def _meta(weights: Path) -> dict:
    side = weights.with_name(weights.name + ".json")
    if side.exists():
        return json.loads(side.read_text())
    import torch

    return torch.load(weights, map_location="cpu", weights_only=True)["meta"]


def curve_points(phases: list[Path]) -> list[dict]:
    """Each phase's evaluations at the iteration they fall on counted over all phases."""
    points, offset = [], 0
    for n, path in enumerate(phases, 1):
        meta = _meta(path)
        for p in meta["curve"]:
            if "test_accuracy" in p:
                points.append({**p, "phase": n, "total_iteration": offset + p["iteration"]})
        offset += meta["iterations"]
    return points


def plot(phases: list[Path], evals: dict[str, dict], out: Path) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(1, 2, figsize=(11, 4))
    for label, doc in evals.items():
        pr = doc["pr_points"]
        ax[0].plot(
            [p["recall"] for p in pr],
            [p["precision"] for p in pr],
            label=f"{label}: acc {doc['accuracy']:.3f}, RAHP {doc['rahp_99']:.3f}",
        )
    ax[0].axhline(0.99, color="grey", lw=0.8, ls="--")
    ax[0].set(xlabel="recall", ylabel="precision", title="last phase, held-out sets")
    ax[0].set_ylim(0.5, 1.0)
    pts = curve_points(phases)
    x = [p["total_iteration"] for p in pts]
    ax[1].plot(x, [p["test_accuracy"] for p in pts], "o-", label="accuracy")
    ax[1].plot(x, [p["test_rahp_99"] for p in pts], "s-", label="RAHP at 99% precision")
    ax[1].set(
        xlabel="iteration (all phases)",
        ylabel="4,000 test examples of the phase's data",
        title="learning curve across the phases",
    )
    for a in ax:
        a.grid(alpha=0.3)
        a.legend(fontsize=8)
    fig.tight_layout()
    out.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(out, dpi=110)
    plt.close(fig)


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(
        prog="python -m benchmarks.phase_plots",
        description=__doc__,
        formatter_class=argparse.RawDescriptionHelpFormatter,
    )
    p.add_argument("--phases", nargs="+", type=Path, required=True)
    p.add_argument("--evals", nargs="+", required=True, help="LABEL=FILE")
    p.add_argument("--out", type=Path, required=True)
    args = p.parse_args(argv)
    evals = {}
    for item in args.evals:
        label, sep, path = item.partition("=")
        if not sep:
            p.error(f"--evals: expected LABEL=FILE, got {item!r}")
        evals[label] = json.loads(Path(path).read_text())
    plot(args.phases, evals, args.out)
    print(args.out)
    return 0


if __name__ == "__main__":
    sys.exit(main())
