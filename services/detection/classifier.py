"""Step 2 of Algorithm 1: score grasp images with a trained LeNet.

Weights files are torch.save'd dicts: {"state_dict", "channels", "representation", "size",
"meta"}. The default models ship in services/detection/models/ (see MODEL_CARD.md there).
"""

from __future__ import annotations

import copy
import hashlib
import re
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
import torch

from graspd.schema.errors import InvalidArgumentError
from services.common.deadline import NO_DEADLINE, Deadline
from services.detection.backends import (
    PRECISIONS,
    NetRunner,
    bf16_native,
    make_runner,
    resolve_backend,
    resolve_device,
    resolve_precision,
)
from services.detection.lenet import LeNet

__all__ = [
    "DEFAULT_WEIGHTS",
    "PRECISIONS",
    "GraspClassifier",
    "WeightsIntegrityError",
    "bf16_native",
    "resolve_precision",
]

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


@dataclass
class GraspClassifier:
    net: LeNet  # float32 on the CPU: the weights as loaded (training and reflection use it)
    representation: str
    meta: dict = field(default_factory=dict)
    batch_size: int | None = None  # images per call; None: the runner's fastest
    runner: NetRunner | None = None  # where the network runs (backends.py); None: torch here

    def __post_init__(self) -> None:
        if self.runner is None:
            self.runner = make_runner(self.net, "torch", "float32")
        if self.batch_size is None:
            self.batch_size = self.runner.batch_size

    @property
    def precision(self) -> str:
        """The dtype the network runs in: float32 | bfloat16."""
        return self.runner.precision

    @property
    def backend(self) -> str:
        return self.runner.backend

    @property
    def device(self) -> str:
        return self.runner.device

    @property
    def description(self) -> str:
        """backend, precision and device as stats.model and the records name them."""
        return f"{self.backend} {self.precision} {self.device}"

    @classmethod
    def load(
        cls,
        path: str | Path | None = None,
        representation: str = "15",
        precision: str = "auto",
        expected_sha256: str | None = None,
        backend: str = "auto",
        device: str = "cpu",
        threads: int = 0,
        concurrency: int = 2,
    ) -> GraspClassifier:
        """Weights from ``path`` (or the shipped default for ``representation``).

        ``backend`` and ``precision`` "auto" (backends.resolve_backend): torch in bfloat16 where
        the CPU computes it natively (AMX or AVX512-BF16; scores within 0.004 of float32 and
        the same recall at 99% precision, docs/training.md), else OpenVINO (int8 where the
        weights have a calibration file beside them, float32 otherwise) where it is
        installed, else torch in float32. ``device`` "auto" is CUDA where torch sees a GPU
        (torch only). ``concurrency``: how many callers may score at once (OpenVINO keeps
        that many infer requests)."""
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
        net.eval()
        device = resolve_device(device)
        if device != "cpu" and backend == "auto":
            backend = "torch"
        from services.detection.training.calibrate import calibration_path, load_int8_ranges

        backend, precision = resolve_backend(
            backend, precision, int8_calibrated=calibration_path(p).is_file()
        )
        ranges = load_int8_ranges(p, digest) if precision == "int8" else None
        # The runner gets its own copy: torch's runner converts it to its dtype and device.
        runner = make_runner(
            copy.deepcopy(net), backend, precision, device, threads, ranges, concurrency
        )
        meta = {**doc.get("meta", {}), "sha256": digest}
        return cls(net, doc["representation"], meta, runner=runner)

    def score(
        self, images: np.ndarray, deadline: Deadline = NO_DEADLINE, mirror_average: bool = False
    ) -> np.ndarray:
        """Probability of a grasp for each (N, C, size, size) uint8 image.

        ``mirror_average``: the mean of the probabilities of the image and of its reflections
        along the binormal, the hand axis and both (training/mirror.py: the same grasp in a
        mirrored world, so the same label), at 4x the cost (docs/training.md, mirror averaging)."""
        if images.ndim != 4 or images.shape[1] != self.net.channels:
            raise InvalidArgumentError(
                "images",
                f"expected (N, {self.net.channels}, {self.net.size}, {self.net.size}),"
                f" got {images.shape}",
            )
        if mirror_average:
            from services.detection.training.mirror import mirror_images
        out = np.empty(len(images), dtype=np.float64)
        for lo in range(0, len(images), self.batch_size):
            deadline.check("classification")
            batch = np.ascontiguousarray(images[lo : lo + self.batch_size])
            views = [batch]
            if mirror_average:
                t = torch.from_numpy(batch)
                binormal = mirror_images(t, self.representation, 1)
                views += [
                    v.numpy()
                    for v in (
                        binormal,
                        mirror_images(t, self.representation, 2),
                        mirror_images(binormal, self.representation, 2),
                    )
                ]
            p = np.zeros(len(batch))
            for view in views:
                p += probabilities(self.runner.logits(view))
            out[lo : lo + len(batch)] = p / len(views)
        return out


def probabilities(logits: np.ndarray) -> np.ndarray:
    """The positive class's softmax probability from (N, 2) float32 logits, as torch computes
    it (in float32), so every backend's scores go through the same arithmetic."""
    return torch.softmax(torch.from_numpy(np.ascontiguousarray(logits)), dim=1)[:, 1].numpy()
