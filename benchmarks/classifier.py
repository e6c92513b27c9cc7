"""Classifier experiments of section IV, reproduced on YCB and procedural meshes.

    python -m benchmarks.classifier --train-data DATA/train --test-objects DATA/test_objects \\
        --cad DATA/cad --out runs/ [--iterations 4000] [--only representations,pretraining]

Every step writes its weights and metrics under --out and is skipped when already done (an
interrupted training resumes from its checkpoint), so the command can be run again until it
completes. Results go to OUT/results.json; plots to OUT/*.png.

1. representations: 15, 12, 3 and Kappler channels trained on the same examples, tested on
   held-out views and on held-out objects.
2. pretraining: 15 channels pretrained on ideal CAD views then finetuned on noisy views, against
   the same network trained from scratch (learning curves on held-out views).
3. prior knowledge (cylinders): per target object, the 15-channel network finetuned on the
   object's own training views (instance), the CAD-pretrained network trained on the other
   cylinders (category), or a network trained from random weights on all other objects
   (none); tested on the target's held-out views.
"""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

import numpy as np

from graspd.schema.files import write_atomic
from graspd.schema.machine import benchmark_fields
from services.detection.classifier import GraspClassifier
from services.detection.training.dataset import LoadedData, load_split
from services.detection.training.metrics import summary
from services.detection.training.train import SolverParams, train


def _subset(d: LoadedData, mask: np.ndarray) -> LoadedData:
    return LoadedData(
        d.images[mask], d.labels[mask], d.objects[mask], d.categories[mask], d.views[mask]
    )


def _metrics(weights: Path, data: LoadedData) -> dict:
    clf = GraspClassifier.load(weights)
    s = summary(clf.score(data.images), data.labels)
    return {k: s[k] for k in ("examples", "accuracy", "rahp_99", "pr_points")}


def _train_once(
    out: Path,
    data: LoadedData,
    rep: str,
    solver: SolverParams,
    test: LoadedData | None,
    init: Path | None = None,
) -> dict:
    meta_path = out.with_name(out.name + ".json")
    if out.exists() and meta_path.exists():
        return json.loads(meta_path.read_text())
    return train(data, out, rep, solver, test, init)


def representations(args, results: dict) -> None:
    held_views: dict[str, LoadedData] = {}
    for rep in ("15", "12", "3", "kappler"):
        tr = load_split(args.train_data, "train", rep)
        te = load_split(args.train_data, "test", rep)
        objs = load_split(args.test_objects, None, rep)
        held_views[rep] = te
        w = Path(args.out) / f"lenet_{rep}.pt"
        meta = _train_once(w, tr, rep, SolverParams(iterations=args.iterations, seed=args.seed), te)
        results.setdefault("representations", {})[rep] = {
            "weights": str(w),
            "iterations": meta["iterations"],
            "train_examples": meta["train_examples"],
            "train_seconds": meta["train_seconds"],
            "curve": meta["curve"],
            "held_out_views": _metrics(w, te),
            "held_out_objects": _metrics(w, objs),
        }
        del tr
        _save(args, results)


def pretraining(args, results: dict) -> None:
    rep = "15"
    cad = load_split(args.cad, None, rep)
    tr = load_split(args.train_data, "train", rep)
    te = load_split(args.train_data, "test", rep)
    out = Path(args.out)
    pre = out / "lenet_15_cad.pt"
    _train_once(
        pre, cad, rep, SolverParams(iterations=args.pretrain_iterations, seed=args.seed), te
    )
    fine = out / "lenet_15_cad_finetuned.pt"
    meta = _train_once(
        fine, tr, rep, SolverParams(iterations=args.iterations, seed=args.seed), te, init=pre
    )
    results["pretraining"] = {
        "cad_examples": len(cad.labels),
        "cad_only": _metrics(pre, te),
        "finetuned": {"curve": meta["curve"], "held_out_views": _metrics(fine, te)},
        "scratch_curve": results.get("representations", {}).get("15", {}).get("curve"),
        "pretrain_iterations": args.pretrain_iterations,
    }
    _save(args, results)


def prior_knowledge(args, results: dict) -> None:
    rep = "15"
    tr = load_split(args.train_data, "train", rep)
    te = load_split(args.train_data, "test", rep)
    targets = args.targets.split(",")
    out = Path(args.out)
    per: dict[str, dict] = {}
    for obj in targets:
        test = _subset(te, te.objects == obj)
        if len(test.labels) == 0:
            continue
        runs = {
            "instance": (tr.objects == obj, out / "lenet_15.pt", args.instance_iterations),
            "category": (
                (tr.categories == "cylinder") & (tr.objects != obj),
                out / "lenet_15_cad.pt",
                args.prior_iterations,
            ),
            "none": (tr.objects != obj, None, args.prior_iterations),
        }
        per[obj] = {}
        for name, (mask, init, iters) in runs.items():
            w = out / f"prior_{name}_{obj}.pt"
            _train_once(
                w,
                _subset(tr, mask),
                rep,
                SolverParams(iterations=iters, seed=args.seed, eval_every=iters),
                None,
                init if init and init.exists() else None,
            )
            per[obj][name] = {
                **_metrics(w, test),
                "train_examples": int(mask.sum()),
                "iterations": iters,
            }
        results["prior_knowledge"] = {"targets": per}
        _save(args, results)
    mean = (
        {
            name: {
                k: float(np.mean([per[o][name][k] for o in per])) for k in ("accuracy", "rahp_99")
            }
            for name in ("instance", "category", "none")
        }
        if per
        else {}
    )
    results["prior_knowledge"] = {"targets": per, "mean": mean}
    _save(args, results)


def learning_rate(args, results: dict) -> None:
    """Diagnostic, not in the paper: the 3-channel network at Caffe's LeNet default learning
    rate (0.01) against the paper's 0.00025, same data and iterations."""
    rep = "3"
    tr = load_split(args.train_data, "train", rep)
    te = load_split(args.train_data, "test", rep)
    objs = load_split(args.test_objects, None, rep)
    w = Path(args.out) / "lr0.01" / "lenet_3.pt"
    solver = SolverParams(iterations=args.iterations, seed=args.seed, base_lr=0.01)
    meta = _train_once(w, tr, rep, solver, te)
    results["learning_rate"] = {
        "base_lr": 0.01,
        "iterations": meta["iterations"],
        "curve": meta["curve"],
        "held_out_views": _metrics(w, te),
        "held_out_objects": _metrics(w, objs),
    }
    _save(args, results)


def _save(args, results: dict) -> None:
    write_atomic(Path(args.out) / "results.json", json.dumps(results, indent=1))


def plots(out: Path, results: dict) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    reps = results.get("representations", {})
    if reps:
        fig, ax = plt.subplots(1, 2, figsize=(10, 4))
        for rep, r in reps.items():
            pr = r["held_out_views"]["pr_points"]
            ax[0].plot(
                [p["recall"] for p in pr],
                [p["precision"] for p in pr],
                label=f"{rep} ch (RAHP {r['held_out_views']['rahp_99']:.2f})",
            )
            c = [p for p in r["curve"] if "test_accuracy" in p]
            ax[1].plot([p["iteration"] for p in c], [p["test_accuracy"] for p in c], label=rep)
        ax[0].set(xlabel="recall", ylabel="precision", title="held-out views", ylim=(0.5, 1.0))
        ax[1].set(xlabel="iteration", ylabel="accuracy (held-out views)", title="learning curves")
        for a in ax:
            a.grid(alpha=0.3)
            a.legend()
        fig.tight_layout()
        fig.savefig(out / "representations.png", dpi=110)
        plt.close(fig)
    pre = results.get("pretraining")
    if pre and pre.get("scratch_curve"):
        fig, ax = plt.subplots(figsize=(5, 4))
        for label, curve in (
            ("from scratch", pre["scratch_curve"]),
            ("CAD-pretrained", pre["finetuned"]["curve"]),
        ):
            c = [p for p in curve if "test_accuracy" in p]
            ax.plot([p["iteration"] for p in c], [p["test_accuracy"] for p in c], label=label)
        ax.set(xlabel="iteration", ylabel="accuracy (held-out views)", title="pretraining")
        ax.grid(alpha=0.3)
        ax.legend()
        fig.tight_layout()
        fig.savefig(out / "pretraining.png", dpi=110)
        plt.close(fig)


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(
        prog="python -m benchmarks.classifier",
        description=__doc__,
        formatter_class=argparse.RawDescriptionHelpFormatter,
    )
    p.add_argument("--train-data", required=True)
    p.add_argument("--test-objects", required=True)
    p.add_argument("--cad", required=True)
    p.add_argument("--out", required=True)
    p.add_argument("--iterations", type=int, default=4000)
    p.add_argument("--pretrain-iterations", type=int, default=2000)
    p.add_argument("--instance-iterations", type=int, default=500)
    p.add_argument(
        "--prior-iterations",
        type=int,
        default=2000,
        help="iterations of the category and none networks",
    )
    p.add_argument("--targets", default="065-e_cups,065-g_cups,022_windex_bottle")
    p.add_argument("--seed", type=int, default=0)
    p.add_argument("--only", default="representations,pretraining,prior_knowledge")
    args = p.parse_args(argv)
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    path = out / "results.json"
    results = json.loads(path.read_text()) if path.exists() else {}
    # The record's manifest: its configuration and machine. Steps resume into OUT only under
    # the configuration OUT was started with (--only and --out may differ).
    config = {k: v for k, v in vars(args).items() if k not in ("only", "out")}
    before = results.get("manifest", {}).get("config")
    if before is not None:
        for key in config:
            if before.get(key) != config[key]:
                raise SystemExit(
                    f"{path} was made with --{key.replace('_', '-')} {before.get(key)!r}, this "
                    f"run has {config[key]!r}: use the same settings or another --out"
                )
    results["manifest"] = {"config": config, **benchmark_fields()}
    steps = {
        "representations": representations,
        "pretraining": pretraining,
        "prior_knowledge": prior_knowledge,
        "learning_rate": learning_rate,
    }
    for name in args.only.split(","):
        steps[name](args, results)
        plots(out, results)
    print(json.dumps(results, default=str)[:2000])
    return 0


if __name__ == "__main__":
    sys.exit(main())
