"""Step 2 of Algorithm 1: score grasp images with a trained LeNet.

Weights files are torch.save'd dicts: {"state_dict", "channels", "representation", "size",
"meta"}. The default models ship in services/detection/models/ (see MODEL_CARD.md there).
"""

from __future__ import annotations

import hashlib
import re
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
import torch

from services.common.deadline import NO_DEADLINE, Deadline
from services.common.errors import InvalidArgumentError
from services.detection.lenet import LeNet

MODELS_DIR = Path(__file__).resolve().parent / "models"
DEFAULT_WEIGHTS = {"15": MODELS_DIR / "lenet_15.pt", "3": MODELS_DIR / "lenet_3.pt"}


def sha256(path: str | Path) -> str:
    return hashlib.sha256(Path(path).read_bytes()).hexdigest()


class WeightsIntegrityError(ValueError):
    """A weights file whose sha256 is not the one it must have (tampered or truncated)."""


def model_card_sha256() -> dict[str, str]:
    """file name -> sha256 from the shipped MODEL_CARD.md's table."""
    card = MODELS_DIR / "MODEL_CARD.md"
    out = {}
    for m in re.finditer(r"^\| (\S+\.pt) \|.*`([0-9a-f]{64})` \|$", card.read_text(), re.M):
        out[m.group(1)] = m.group(2)
    return out


def verify_weights(path: Path, expected_sha256: str | None = None) -> str:
    """The file's sha256, after checking it against ``expected_sha256`` or, for a shipped
    model, against the model card. Raises WeightsIntegrityError on a mismatch."""
    digest = sha256(path)
    expected = expected_sha256
    if expected is None and path.resolve().parent == MODELS_DIR.resolve():
        expected = model_card_sha256().get(path.name)
        if expected is None:
            raise WeightsIntegrityError(f"{path} is not listed in the model card")
    if expected is not None and digest != expected.lower():
        raise WeightsIntegrityError(
            f"weights file {path} has sha256 {digest}, expected {expected.lower()}: refusing "
            "to load it (tampered, truncated or not the file it claims to be)"
        )
    return digest


PRECISIONS = {"float32": torch.float32, "bfloat16": torch.bfloat16}


def bf16_native() -> bool:
    """Whether oneDNN runs bfloat16 convolutions natively on this CPU."""
    try:
        return bool(torch.ops.mkldnn._is_mkldnn_bf16_supported())
    except (AttributeError, RuntimeError):
        return False


def resolve_precision(precision: str) -> str:
    """A name from PRECISIONS; "auto" is bfloat16 where the CPU computes it natively."""
    if precision == "auto":
        return "bfloat16" if bf16_native() else "float32"
    if precision not in PRECISIONS:
        raise InvalidArgumentError(
            "precision", f"must be auto or one of {list(PRECISIONS)}, got {precision!r}"
        )
    return precision


@dataclass
class GraspClassifier:
    net: LeNet
    representation: str
    meta: dict = field(default_factory=dict)
    batch_size: int = 128  # 128 fits the caches: 25% faster than 256 here, 512 is 3x slower
    precision: str = "float32"  # the dtype the network runs in: float32 | bfloat16

    @classmethod
    def load(
        cls,
        path: str | Path | None = None,
        representation: str = "15",
        precision: str = "auto",
        expected_sha256: str | None = None,
    ) -> GraspClassifier:
        """Weights from ``path`` (or the shipped default for ``representation``).

        ``precision`` "auto" runs in bfloat16 where the CPU computes it natively (AVX512-BF16 or
        AMX: 1.8x faster here, scores within 0.004 of float32 and the same recall at 99%
        precision, docs/results.md) and in float32 elsewhere."""
        p = Path(path) if path else DEFAULT_WEIGHTS.get(representation)
        if p is None or not p.is_file():
            raise InvalidArgumentError(
                "weights",
                f"no weights file at {p}"
                if p
                else f"no default weights for representation {representation!r}",
            )
        digest = verify_weights(p, expected_sha256)
        # weights_only: a weights file is data; unpickling arbitrary objects would run code.
        doc = torch.load(p, map_location="cpu", weights_only=True)
        net = LeNet(doc["channels"], doc.get("size", 60))
        net.load_state_dict({k: v.float() for k, v in doc["state_dict"].items()})
        # channels-last lets oneDNN pick its fast convolution kernels: 2.1x on this CPU,
        # bit-identical scores (docs/results.md, "Inference precision").
        net.eval().to(memory_format=torch.channels_last)
        precision = resolve_precision(precision)
        net.to(PRECISIONS[precision])
        meta = {**doc.get("meta", {}), "sha256": digest}
        return cls(net, doc["representation"], meta, precision=precision)

    @torch.inference_mode()
    def score(
        self, images: np.ndarray, deadline: Deadline = NO_DEADLINE, mirror_average: bool = False
    ) -> np.ndarray:
        """Probability of a grasp for each (N, C, size, size) uint8 image.

        ``mirror_average``: the mean of the probabilities of the image and of its reflections
        along the binormal, the hand axis and both (training/mirror.py: the same grasp in a
        mirrored world, so the same label), at 4x the cost. Shipped 15-channel net, held-out
        views: accuracy 85.7% -> 86.6%, recall at 99% precision 18.5% -> 28.1%
        (docs/results.md)."""
        if images.ndim != 4 or images.shape[1] != self.net.channels:
            raise InvalidArgumentError(
                "images",
                f"expected (N, {self.net.channels}, {self.net.size}, {self.net.size}),"
                f" got {images.shape}",
            )
        self.net.eval()
        if mirror_average:
            from services.detection.training.mirror import mirror_images
        out = np.empty(len(images), dtype=np.float64)
        for lo in range(0, len(images), self.batch_size):
            deadline.check("classification")
            batch = torch.from_numpy(np.ascontiguousarray(images[lo : lo + self.batch_size]))
            views = [batch]
            if mirror_average:
                binormal = mirror_images(batch, self.representation, 1)
                views += [
                    binormal,
                    mirror_images(batch, self.representation, 2),
                    mirror_images(binormal, self.representation, 2),
                ]
            p = np.zeros(len(batch))
            for view in views:
                x = view.to(PRECISIONS[self.precision]).div_(255.0)
                logits = self.net(x.contiguous(memory_format=torch.channels_last)).float()
                p += torch.softmax(logits, dim=1)[:, 1].numpy()
            out[lo : lo + len(batch)] = p / len(views)
        return out
