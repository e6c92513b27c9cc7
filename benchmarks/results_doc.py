"""Render docs/results.md (and copy its plots) from a benchmarks.classifier results.json.

python -m benchmarks.results_doc --runs runs/ [--out docs/]
"""

from __future__ import annotations

import argparse
import json
import shutil
import sys
from pathlib import Path

from services.common.files import write_atomic

PAPER = {"15": (None, 0.89), "12": (None, 0.82), "3": (None, None), "kappler": (None, 0.19)}
NAMES = {
    "15": "15 channels",
    "12": "12 channels (no I_u)",
    "3": "3 channels (I_n, prior work)",
    "kappler": "Kappler/Herzog (I_o, I_u, I_f along the approach)",
}


def _pct(x: float | None) -> str:
    return "-" if x is None else f"{100 * x:.1f}%"


def render(results: dict, runs: Path, header: str) -> str:
    out = [header, ""]
    reps = results.get("representations", {})
    if reps:
        out += [
            "## 1. Representations",
            "",
            "| representation | iterations | train examples | held-out views: accuracy | "
            "RAHP@99 | held-out objects: accuracy | RAHP@99 | paper RAHP@99 |",
            "| --- | --- | --- | --- | --- | --- | --- | --- |",
        ]
        for rep, r in reps.items():
            v, o = r["held_out_views"], r["held_out_objects"]
            out.append(
                f"| {NAMES[rep]} | {r['iterations']} | {r['train_examples']} | "
                f"{_pct(v['accuracy'])} | {_pct(v['rahp_99'])} | {_pct(o['accuracy'])} | "
                f"{_pct(o['rahp_99'])} | {_pct(PAPER[rep][1])} |"
            )
        out += [
            "",
            f"Held-out views: {next(iter(reps.values()))['held_out_views']['examples']} "
            f"examples; held-out objects (the 27 test objects): "
            f"{next(iter(reps.values()))['held_out_objects']['examples']} examples.",
            "",
            "![representations](results/representations.png)",
            "",
        ]
    pre = results.get("pretraining")
    if pre:
        scratch = [p for p in (pre.get("scratch_curve") or []) if "test_accuracy" in p]
        fine = [p for p in pre["finetuned"]["curve"] if "test_accuracy" in p]
        out += [
            "## 2. Pretraining on CAD views",
            "",
            f"15 channels pretrained for {pre['pretrain_iterations']} iterations on "
            f"{pre['cad_examples']} examples from ideal views of the CAD set, then trained on "
            "the noisy YCB views; against the same network from random weights.",
            "",
            f"CAD-only network on held-out noisy views: accuracy "
            f"{_pct(pre['cad_only']['accuracy'])}, RAHP@99 {_pct(pre['cad_only']['rahp_99'])}.",
            "",
            "| iteration | from scratch: accuracy | pretrained: accuracy |",
            "| --- | --- | --- |",
        ]
        by_it = {p["iteration"]: p["test_accuracy"] for p in scratch}
        for p in fine:
            out.append(
                f"| {p['iteration']} | {_pct(by_it.get(p['iteration']))} | "
                f"{_pct(p['test_accuracy'])} |"
            )
        v = pre["finetuned"]["held_out_views"]
        out += [
            "",
            f"Finetuned network on all held-out views: accuracy {_pct(v['accuracy'])}, "
            f"RAHP@99 {_pct(v['rahp_99'])}.",
            "",
            "![pretraining](results/pretraining.png)",
            "",
        ]
    prior = results.get("prior_knowledge")
    if prior and prior.get("targets"):
        out += [
            "## 3. Prior knowledge about the object (cylinders)",
            "",
            "| target | instance: accuracy | RAHP@99 | category: accuracy | RAHP@99 | "
            "none: accuracy | RAHP@99 |",
            "| --- | --- | --- | --- | --- | --- | --- |",
        ]
        for obj, r in prior["targets"].items():
            cells = " | ".join(
                f"{_pct(r[k]['accuracy'])} | {_pct(r[k]['rahp_99'])}"
                for k in ("instance", "category", "none")
                if k in r
            )
            out.append(f"| {obj} | {cells} |")
        if prior.get("mean"):
            m = prior["mean"]
            out.append(
                "| mean | "
                + " | ".join(
                    f"{_pct(m[k]['accuracy'])} | {_pct(m[k]['rahp_99'])}"
                    for k in ("instance", "category", "none")
                )
                + " |"
            )
        first = next(iter(prior["targets"].values()))
        out += [
            "",
            "Per target: "
            + "; ".join(
                f"{k}: {first[k]['iterations']} iterations on {first[k]['train_examples']} examples"
                for k in ("instance", "category", "none")
                if k in first
            )
            + f" (for {next(iter(prior['targets']))}); tested on its "
            f"{first['instance']['examples']} held-out-view examples. Instance finetunes the "
            "15-channel network of section 1, category starts from the CAD-pretrained one, "
            "none from random weights.",
        ]
        out += [
            "",
            "Paper (16 BigBird cylinders): instance 97% / 83%, category 93.5% / 35%, "
            "none 92% / 27% (accuracy / RAHP@99).",
            "",
        ]
    lr = results.get("learning_rate")
    if lr:
        base = reps.get("3", {})
        v, o = lr["held_out_views"], lr["held_out_objects"]
        out += [
            "## 4. Diagnostic: the learning rate (not in the paper)",
            "",
            f"The 3-channel network trained the same way but at Caffe's LeNet default "
            f"learning rate {lr['base_lr']} instead of the paper's 0.00025, "
            f"{lr['iterations']} iterations:",
            "",
            "| learning rate | held-out views: accuracy | RAHP@99 | held-out objects: "
            "accuracy | RAHP@99 |",
            "| --- | --- | --- | --- | --- |",
        ]
        if base:
            bv, bo = base["held_out_views"], base["held_out_objects"]
            out.append(
                f"| 0.00025 | {_pct(bv['accuracy'])} | {_pct(bv['rahp_99'])} | "
                f"{_pct(bo['accuracy'])} | {_pct(bo['rahp_99'])} |"
            )
        out += [
            f"| {lr['base_lr']} | {_pct(v['accuracy'])} | {_pct(v['rahp_99'])} | "
            f"{_pct(o['accuracy'])} | {_pct(o['rahp_99'])} |",
            "",
        ]
    return "\n".join(out)


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser()
    p.add_argument("--runs", required=True)
    p.add_argument("--out", default="docs")
    p.add_argument("--header", default="docs/results_header.md")
    args = p.parse_args(argv)
    runs, out = Path(args.runs), Path(args.out)
    results = json.loads((runs / "results.json").read_text())
    (out / "results").mkdir(parents=True, exist_ok=True)
    for png in runs.glob("*.png"):
        shutil.copyfile(png, out / "results" / png.name)
    write_atomic(out / "results" / "results.json", json.dumps(results, indent=1))
    header = Path(args.header).read_text() if Path(args.header).is_file() else "# Results"
    write_atomic(out / "results.md", render(results, runs, header))
    return 0


if __name__ == "__main__":
    sys.exit(main())
