"""Calibration of the int8 network (backends.py, OpenVINO): the range of the second
convolution's input, measured on training images, written beside the weights.

The first convolution's input needs none (the images are uint8); the second one's (the first
pooling's output, signed: the LeNet has no nonlinearity after its convolutions) is clipped to
the 0.01 and 99.99 percentiles of what the calibration images give, so a few outliers do not
coarsen the 256 levels for all. The file names the weights' sha256; a network loads it only
for those weights.
"""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import torch

from graspd.schema.errors import InvalidArgumentError
from graspd.schema.files import write_atomic
from services.detection.training.dataset import load_split

PERCENTILES = (0.01, 99.99)


def calibration_path(weights: str | Path) -> Path:
    """lenet_15.pt -> lenet_15.int8.json"""
    p = Path(weights)
    return p.with_name(p.stem + ".int8.json")


def calibrate_int8(
    weights: str | Path | None,
    data_dir: str | Path,
    representation: str = "15",
    examples: int = 4096,
    seed: int = 0,
    out: str | Path | None = None,
) -> dict:
    """Measure the ranges on ``examples`` train-split images of ``data_dir`` (a seeded draw)
    and write them to ``out`` (default: calibration_path(weights)). Returns the document."""
    from services.detection.classifier import DEFAULT_WEIGHTS, GraspClassifier

    clf = GraspClassifier.load(weights, representation, "float32", backend="torch")
    path = Path(weights) if weights else DEFAULT_WEIGHTS[clf.representation]
    data = load_split(data_dir, "train", clf.representation)
    rng = np.random.default_rng(seed)
    pick = np.sort(rng.choice(len(data.labels), min(examples, len(data.labels)), replace=False))
    net = clf.net
    with torch.inference_mode():
        lows, highs = [], []
        for lo in range(0, len(pick), 256):
            x = torch.from_numpy(data.images[pick[lo : lo + 256]]).float().div_(255.0)
            a = net.pool(net.conv1(x)).numpy()
            lows.append(np.percentile(a, PERCENTILES[0]))
            highs.append(np.percentile(a, PERCENTILES[1]))
    doc = {
        "weights": path.name,
        "weights_sha256": clf.meta["sha256"],
        "conv2_input": [float(np.min(lows)), float(np.max(highs))],
        "percentiles": list(PERCENTILES),
        "examples": len(pick),
        "data": str(data_dir),
        "seed": seed,
    }
    write_atomic(Path(out) if out else calibration_path(path), json.dumps(doc, indent=1))
    return doc


def load_int8_ranges(weights: Path, sha256: str) -> dict:
    """The calibration for a weights file; a clear error when it is missing or belongs to
    other weights."""
    path = calibration_path(weights)
    if not path.is_file():
        raise InvalidArgumentError(
            "precision",
            f"int8 needs the calibration file {path.name} beside the weights "
            "(graspd calibrate --data DIR --weights W)",
        )
    doc = json.loads(path.read_text())
    if doc.get("weights_sha256") != sha256:
        raise InvalidArgumentError(
            "precision", f"{path.name} was calibrated for other weights (sha256 mismatch)"
        )
    return doc
