"""Time one SGD step of the 15-channel LeNet in each layout and precision the trainer can use.

    python -m benchmarks.training_step [--batch 64] [--steps 40] [--json out.json]

Random uint8 images (the step's cost does not depend on their values), the trainer's solver
(SGD, momentum 0.9, weight decay 0.0005). Prints milliseconds per step and examples per second
for the default layout in float32 (how the trainer ran before 15 December), channels-last in
float32, and channels-last under bfloat16 autocast (the trainer's "auto" where the CPU has
native bfloat16). Timings are the machine's, not a test: run it on an idle machine.
"""

from __future__ import annotations

import argparse
import json
import os
import time

import torch
from torch import nn

from graspd.schema.machine import benchmark_fields
from services.detection.classifier import bf16_native
from services.detection.lenet import LeNet
from services.detection.parallel import available_cpus
from services.detection.training.train import forward_loss

MODES = (
    ("float32, default layout", False, False),
    ("float32, channels-last", True, False),
    ("bfloat16 autocast, channels-last", True, True),
)


def time_step(batch: int, steps: int, channels_last: bool, bf16: bool) -> float:
    """Seconds per training step, the mean over ``steps`` after five warm-up steps."""
    torch.manual_seed(0)
    net = LeNet(15, 60)
    layout = torch.channels_last if channels_last else torch.contiguous_format
    net = net.to(memory_format=layout)
    opt = torch.optim.SGD(net.parameters(), lr=0.002, momentum=0.9, weight_decay=0.0005)
    x = torch.randint(0, 256, (batch, 15, 60, 60), dtype=torch.uint8)
    x = x.contiguous(memory_format=layout)
    y = torch.randint(0, 2, (batch,))
    loss_fn = nn.CrossEntropyLoss()
    for i in range(steps + 5):
        if i == 5:
            start = time.perf_counter()
        loss = forward_loss(net, x, y, loss_fn, bf16)
        opt.zero_grad(set_to_none=True)
        loss.backward()
        opt.step()
    return (time.perf_counter() - start) / steps


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--batch", type=int, default=64)
    ap.add_argument("--steps", type=int, default=40)
    ap.add_argument("--json", help="also write the figures here")
    args = ap.parse_args(argv)
    torch.set_num_threads(available_cpus())
    rows = []
    for name, channels_last, bf16 in MODES:
        if bf16 and not bf16_native():
            print(f"{name}: skipped, no native bfloat16 on this CPU")
            continue
        seconds = time_step(args.batch, args.steps, channels_last, bf16)
        rows.append(
            {
                "mode": name,
                "ms_per_step": round(seconds * 1e3, 1),
                "examples_per_s": round(args.batch / seconds),
            }
        )
        print(
            f"{name}: {seconds * 1e3:.1f} ms per step of {args.batch}, "
            f"{args.batch / seconds:.0f} examples/s",
            flush=True,
        )
    doc = {
        **benchmark_fields(),
        "cpus": os.cpu_count(),
        "threads": torch.get_num_threads(),
        "batch": args.batch,
        "rows": rows,
    }
    if args.json:
        tmp = args.json + ".tmp"
        with open(tmp, "w") as f:
            json.dump(doc, f, indent=1)
        os.replace(tmp, args.json)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
