"""Training LeNet on a dataset folder: SGD as in Caffe's LeNet solver, checkpoints, resume.

Solver (Caffe examples/mnist/lenet_solver.prototxt, learning rate from the paper): batch 64,
base_lr 0.00025, momentum 0.9, weight_decay 0.0005, lr_policy "inv" with gamma 0.0001 and
power 0.75 (lr = base_lr * (1 + gamma * iter) ^ -power).

A checkpoint (model, optimizer, iteration, sampler state, learning curve) is written atomically
next to the output every ``checkpoint_every`` iterations; a run started again with the same
output resumes from it. The learning curve records test accuracy every ``eval_every``.

The network trains in channels-last layout, and with ``precision`` "bfloat16" (the default
"auto" picks it where the CPU computes it natively) its convolutions and inner products run
under bfloat16 autocast while the weights, the optimizer and the loss stay float32. On this
project's 2-core machines a step takes 45 ms instead of 155 (benchmarks/training_step.py;
docs/performance.md, "Training").
"""

from __future__ import annotations

import hashlib
import json
import os
import time
from dataclasses import asdict, dataclass, field
from pathlib import Path

import numpy as np
import torch
from torch import nn

from graspd.schema.errors import InvalidArgumentError
from graspd.schema.files import write_atomic
from graspd.schema.machine import machine_record
from services.common.progress import progress as progress_bar
from services.detection.backends import TorchRunner, resolve_device
from services.detection.classifier import GraspClassifier, resolve_precision
from services.detection.lenet import LeNet
from services.detection.parallel import available_cpus
from services.detection.training.dataset import LoadedData
from services.detection.training.metrics import summary
from services.detection.training.mirror import random_mirrors


@dataclass(frozen=True)
class SolverParams:
    iterations: int = 10000
    batch_size: int = 64
    base_lr: float = 0.00025
    momentum: float = 0.9
    weight_decay: float = 0.0005
    gamma: float = 0.0001
    power: float = 0.75
    seed: int = 0
    checkpoint_every: int = 500
    eval_every: int = 500
    eval_examples: int = 4000
    # Reflect each training example along the binormal and the hand axis at random
    # (training/mirror.py); off reproduces the paper's plain training.
    mirror: bool = False
    # "auto" | "float32" | "bfloat16": the dtype of the forward and backward products.
    precision: str = "auto"
    # "cpu" | "cuda" | "auto" (cuda where torch sees a GPU). Batches move in one transfer.
    device: str = "cpu"
    # Hard negatives: the negatives a given net scores highest (this share of the negatives)
    # appear this many more times in every epoch's order (0: the plain order).
    hard_negative_copies: int = 0
    hard_negative_share: float = 0.1


@dataclass
class TrainState:
    iteration: int = 0
    curve: list[dict] = field(default_factory=list)
    seconds: float = 0.0


def _save_atomic(obj: dict, path: Path) -> None:
    tmp = path.with_name(f".{path.name}.{os.getpid()}.tmp")
    torch.save(obj, tmp)
    os.replace(tmp, path)


def forward_loss(
    net: LeNet, x: torch.Tensor, labels: torch.Tensor, loss_fn: nn.Module, bf16: bool
) -> torch.Tensor:
    """The batch's loss, its products under bfloat16 autocast when ``bf16``; float32 loss."""
    with torch.autocast(x.device.type, dtype=torch.bfloat16, enabled=bf16):
        logits = net(x)
    return loss_fn(logits.float(), labels)


def scores_of(net: LeNet, images: np.ndarray, device: str = "cpu") -> np.ndarray:
    """Grasp probabilities from the network being trained (back in training mode after)."""
    scores = GraspClassifier(net, "", runner=TorchRunner(net, "float32", device)).score(images)
    net.train()
    return scores


def train(
    data: LoadedData,
    out: str | Path,
    representation: str,
    solver: SolverParams | None = None,
    test: LoadedData | None = None,
    init_weights: str | Path | None = None,
    progress: bool = True,
    record: dict | None = None,
    hard_scores: np.ndarray | None = None,
) -> dict:
    """Train (or resume) and write the weights file ``out``. Returns its metadata, which the
    sidecar ``out.json`` holds too with ``record`` (e.g. the data folder), the machine and the
    weights' sha256: the run's manifest. A checkpoint resumes only under the settings it was
    started with (``RESUMABLE_SOLVER`` may change). ``hard_scores``: another net's scores of
    ``data``, which pick the hard negatives when ``solver.hard_negative_copies`` is set."""
    solver = solver or SolverParams()
    device = resolve_device(solver.device)
    # bfloat16 autocast only where it is native: oneDNN's on a CPU; on a GPU float32 is fast
    # enough for a LeNet and keeps one arithmetic for every GPU.
    precision = (
        resolve_precision(solver.precision)
        if device == "cpu" or solver.precision != "auto"
        else "float32"
    )
    torch.set_num_threads(available_cpus())
    out = Path(out)
    out.parent.mkdir(parents=True, exist_ok=True)
    ckpt_path = out.with_name(out.name + ".ckpt")
    torch.manual_seed(solver.seed)
    net = LeNet(data.images.shape[1], data.images.shape[2])
    if init_weights:
        doc = torch.load(init_weights, map_location="cpu", weights_only=False)
        net.load_state_dict({k: v.float() for k, v in doc["state_dict"].items()})
    # Same arithmetic as the default layout, 1.5x faster in oneDNN's convolutions on this CPU.
    net = net.to(device, memory_format=torch.channels_last)
    opt = torch.optim.SGD(
        net.parameters(),
        lr=solver.base_lr,
        momentum=solver.momentum,
        weight_decay=solver.weight_decay,
    )
    state = TrainState()
    rng = np.random.default_rng(solver.seed)
    pool = hard_negative_pool(data.labels, hard_scores, solver)
    order, pos = rng.permutation(pool), 0
    # Its own stream, so that switching mirroring on leaves the batch order as it was.
    mirror_rng = np.random.default_rng([solver.seed, 1])
    if ckpt_path.exists():
        ck = torch.load(ckpt_path, map_location="cpu", weights_only=False)
        check_resumable(ck, solver, len(data.labels), ckpt_path)
        net.load_state_dict(ck["model"])
        opt.load_state_dict(ck["optimizer"])
        state = TrainState(**ck["state"])
        rng.bit_generator.state = ck["rng"]
        order, pos = ck["order"], ck["pos"]
        if "mirror_rng" in ck:  # absent from checkpoints written before mirroring existed
            mirror_rng.bit_generator.state = ck["mirror_rng"]
    eval_idx = None
    if test is not None:
        pick = np.random.default_rng(solver.seed + 1)
        eval_idx = np.sort(
            pick.choice(
                len(test.labels), min(solver.eval_examples, len(test.labels)), replace=False
            )
        )
    loss_fn = nn.CrossEntropyLoss()
    labels = torch.from_numpy(data.labels).to(device)
    bar = progress_bar(solver.iterations, "train", "it", enabled=progress, initial=state.iteration)
    t_start = time.perf_counter() - state.seconds
    running = []
    net.train()
    while state.iteration < solver.iterations:
        if pos + solver.batch_size > len(order):
            order, pos = rng.permutation(pool), 0
        idx = np.sort(order[pos : pos + solver.batch_size])
        pos += solver.batch_size
        x = torch.from_numpy(data.images[idx])
        if solver.mirror:
            x = random_mirrors(x, representation, mirror_rng)
        x = x.to(device, non_blocking=True).contiguous(memory_format=torch.channels_last)
        lr = solver.base_lr * (1 + solver.gamma * state.iteration) ** -solver.power
        for g in opt.param_groups:
            g["lr"] = lr
        loss = forward_loss(net, x, labels[idx], loss_fn, precision == "bfloat16")
        if not torch.isfinite(loss):
            raise FloatingPointError(
                f"training diverged at iteration {state.iteration}: loss {float(loss)}; the last "
                f"good checkpoint is {ckpt_path}"
            )
        opt.zero_grad(set_to_none=True)
        loss.backward()
        opt.step()
        state.iteration += 1
        running.append(float(loss.detach()))
        bar.update(1)
        if state.iteration % solver.eval_every == 0 or state.iteration == solver.iterations:
            point = {"iteration": state.iteration, "train_loss": float(np.mean(running))}
            running = []
            if eval_idx is not None:
                s = scores_of(net, test.images[eval_idx], device)
                m = summary(s, test.labels[eval_idx])
                point.update(test_accuracy=m["accuracy"], test_rahp_99=m["rahp_99"])
            state.curve.append(point)
            bar.set_postfix({k: round(v, 3) for k, v in point.items() if k != "iteration"})
        if state.iteration % solver.checkpoint_every == 0 or state.iteration == solver.iterations:
            state.seconds = time.perf_counter() - t_start
            _save_atomic(
                {
                    "model": net.state_dict(),
                    "optimizer": opt.state_dict(),
                    "state": asdict(state),
                    "rng": rng.bit_generator.state,
                    "mirror_rng": mirror_rng.bit_generator.state,
                    "order": order,
                    "pos": pos,
                    "solver": asdict(solver),
                    "train_examples": len(data.labels),
                },
                ckpt_path,
            )
    bar.close()
    state.seconds = time.perf_counter() - t_start
    meta = {
        "representation": representation,
        "channels": int(data.images.shape[1]),
        "iterations": state.iteration,
        "solver": asdict(solver),
        "train_examples": len(data.labels),
        "curve": state.curve,
        "train_seconds": round(state.seconds, 1),
        "init_weights": str(init_weights) if init_weights else None,
        "precision": precision,
        "device": device,
    }
    # 7 MB instead of 14; contiguous, so that the file does not depend on the training layout.
    half = {k: v.detach().cpu().contiguous().half() for k, v in net.state_dict().items()}
    _save_atomic(
        {
            "state_dict": half,
            "channels": meta["channels"],
            "size": net.size,
            "representation": representation,
            "meta": meta,
        },
        out,
    )
    sidecar = {
        **meta,
        **(record or {}),
        "weights_sha256": hashlib.sha256(out.read_bytes()).hexdigest(),
        "machine": machine_record(),
    }
    write_atomic(out.with_name(out.name + ".json"), json.dumps(sidecar, indent=1))
    return meta


def hard_negative_pool(
    labels: np.ndarray, hard_scores: np.ndarray | None, solver: SolverParams
) -> int | np.ndarray:
    """What an epoch's order permutes: every example once (as an int: numpy's permutation of
    n), plus the hard negatives ``hard_negative_copies`` more times."""
    n = len(labels)
    if not solver.hard_negative_copies:
        return n
    if hard_scores is None or len(hard_scores) != n:
        raise InvalidArgumentError(
            "hard_negatives_from", "hard negatives need a net's scores of every training example"
        )
    if not 0.0 < solver.hard_negative_share <= 1.0:
        raise InvalidArgumentError(
            "hard_negative_share", f"must be in (0, 1], got {solver.hard_negative_share}"
        )
    negatives = np.flatnonzero(labels == 0)
    top = max(1, round(solver.hard_negative_share * len(negatives)))
    hard = negatives[np.argsort(-hard_scores[negatives], kind="stable")[:top]]
    return np.concatenate([np.arange(n), np.repeat(np.sort(hard), solver.hard_negative_copies)])


# Solver settings a resumed run may change: how long it runs, how often it reports, where.
RESUMABLE_SOLVER = frozenset(
    {"iterations", "checkpoint_every", "eval_every", "eval_examples", "device"}
)


def check_resumable(ck: dict, solver: SolverParams, examples: int, ckpt_path: Path) -> None:
    """Refuse a checkpoint made under other settings or on other data (a checkpoint from
    before checkpoints recorded them is taken as it is)."""
    before = ck.get("solver")
    if before is None:
        return
    now = asdict(solver)
    for key in now:
        if key not in RESUMABLE_SOLVER and before.get(key) != now[key]:
            raise InvalidArgumentError(
                key,
                f"{ckpt_path} was trained with {key}={before.get(key)!r}, this run has "
                f"{now[key]!r}; resume with the same settings or choose another --out",
            )
    if ck.get("train_examples", examples) != examples:
        raise InvalidArgumentError(
            "data",
            f"{ckpt_path} was trained on {ck['train_examples']} examples, this data has "
            f"{examples}; resume on the same data or choose another --out",
        )
