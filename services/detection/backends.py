"""Where the LeNet runs: torch (float32 or bfloat16) or OpenVINO (float32, or int8 on request).

Every backend takes the uint8 grasp images (N, C, size, size) and returns the network's two
logits per image in float32; the classifier turns them into probabilities the same way for
all. OpenVINO's graph is built here from the same weights, op by op (no converter, so no
tracing and no telemetry), with the division by 255 folded into the first convolution's
weights (a convolution is linear) and the uint8 input cast inside the graph.

OpenVINO's int8 (``precision="int8"``) quantizes the two convolutions: their weights per
output channel (symmetric, 255 levels), the first one's input exactly (the images are uint8
already) and the second one's input over the range a calibration file gives
(training/calibrate.py, ``<weights>.int8.json``, tied to the weights by sha256). Its scores
differ from float32 by up to a few hundredths.

Which one "auto" picks (``resolve_backend``): torch in bfloat16 where oneDNN computes bfloat16
natively (AMX or AVX512-BF16); else OpenVINO where it is installed, in int8 when the weights
have a calibration file and in float32 otherwise; else torch in float32. Each of those was
admitted by the same rule: its accuracy and recall at 99% precision, paired against float32
torch on the same weights and examples, differ by an interval that holds zero on held-out
views and on held-out objects (``graspd evaluate --backend B --precision P
--baseline-backend torch --baseline-precision float32``; docs/performance.md).
"""

from __future__ import annotations

import os
import queue
import threading
from dataclasses import dataclass, field
from typing import Protocol

import numpy as np
import torch

from graspd.schema.errors import InvalidArgumentError
from services.detection.lenet import LeNet

BACKENDS = ("torch", "openvino")
PRECISIONS = {"float32": torch.float32, "bfloat16": torch.bfloat16}
ENV_BACKEND = "GRASPD_DETECTION_BACKEND"


def bf16_native() -> bool:
    """Whether oneDNN runs bfloat16 convolutions natively on this CPU."""
    try:
        return bool(torch.ops.mkldnn._is_mkldnn_bf16_supported())
    except (AttributeError, RuntimeError):
        return False


def openvino_available() -> bool:
    try:
        import openvino  # noqa: F401
    except ImportError:
        return False
    return True


def resolve_precision(precision: str) -> str:
    """A name from PRECISIONS; "auto" is bfloat16 where the CPU computes it natively."""
    if precision == "auto":
        return "bfloat16" if bf16_native() else "float32"
    if precision not in PRECISIONS:
        raise InvalidArgumentError(
            "precision", f"must be auto or one of {list(PRECISIONS)}, got {precision!r}"
        )
    return precision


def resolve_backend(
    backend: str = "auto", precision: str = "auto", int8_calibrated: bool = False
) -> tuple[str, str]:
    """(backend, precision) for the names asked for; "auto" as the module says
    (``int8_calibrated``: the weights have an int8 calibration). A backend named explicitly
    that this machine cannot run is an InvalidArgumentError."""
    if backend == "auto":
        backend = os.environ.get(ENV_BACKEND, "auto") or "auto"
    if backend not in ("auto", *BACKENDS):
        raise InvalidArgumentError(
            "backend", f"must be auto or one of {list(BACKENDS)}, got {backend!r}"
        )
    if backend == "auto":
        if precision == "int8":
            backend = "openvino"
        elif precision == "bfloat16" or (precision == "auto" and bf16_native()):
            backend = "torch"
        else:
            backend = "openvino" if openvino_available() else "torch"
    if backend == "openvino":
        if not openvino_available():
            raise InvalidArgumentError("backend", "openvino is not installed on this machine")
        if precision not in ("auto", "float32", "int8"):
            raise InvalidArgumentError(
                "precision",
                f"the openvino backend runs in float32 or int8, got {precision!r}",
            )
        if precision == "auto":
            precision = "int8" if int8_calibrated else "float32"
        return "openvino", precision
    if precision == "int8":
        raise InvalidArgumentError("precision", "int8 runs on the openvino backend only")
    return "torch", resolve_precision(precision)


class NetRunner(Protocol):
    backend: str
    precision: str
    device: str
    batch_size: int  # images per call that run fastest

    def logits(self, images: np.ndarray) -> np.ndarray:
        """(N, 2) float32 logits for (N, C, size, size) uint8 images."""
        ...

    def warm_up(self) -> None:
        """Run a full batch once (kernels and buffers allocated before the first request)."""
        ...


def resolve_device(device: str = "auto") -> str:
    """ "cpu" or "cuda"; "auto" is cuda where torch sees a GPU."""
    if device == "auto":
        return "cuda" if torch.cuda.is_available() else "cpu"
    if device not in ("cpu", "cuda"):
        raise InvalidArgumentError("device", f"must be auto, cpu or cuda, got {device!r}")
    if device == "cuda" and not torch.cuda.is_available():
        raise InvalidArgumentError("device", "cuda was asked for but torch sees no GPU")
    return device


@dataclass
class TorchRunner:
    """The network in torch, channels-last (oneDNN's fast convolution kernels on CPU), in
    ``precision``, on ``device``; a batch moves to the device in one transfer."""

    net: LeNet
    precision: str = "float32"
    device: str = "cpu"
    backend: str = field(default="torch", init=False)
    # Images per call: 128 fits oneDNN's caches (25% faster than 256, 512 is 3x slower on
    # an AMX machine; 64-256 within 10% of each other on AVX2).
    batch_size: int = field(default=128, init=False)

    def __post_init__(self) -> None:
        self.net.eval().to(self.device, memory_format=torch.channels_last)
        self.net.to(PRECISIONS[self.precision])

    def warm_up(self) -> None:
        """One full batch, so oneDNN's kernels and buffers exist before the first request."""
        n = self.net
        self.logits(np.zeros((self.batch_size, n.channels, n.size, n.size), np.uint8))

    @torch.inference_mode()
    def logits(self, images: np.ndarray) -> np.ndarray:
        x = torch.from_numpy(np.ascontiguousarray(images)).to(self.device, non_blocking=True)
        x = x.to(PRECISIONS[self.precision]).div_(255.0)
        out = self.net(x.contiguous(memory_format=torch.channels_last))
        return out.float().cpu().numpy()


def _conv_weights(net: LeNet) -> dict[str, np.ndarray]:
    sd = {k: v.detach().float().cpu().numpy() for k, v in net.state_dict().items()}
    sd["conv1.weight"] = sd["conv1.weight"] / np.float32(255.0)  # the input's scale, folded
    return sd


@dataclass
class OpenVinoRunner:
    """The network as an OpenVINO graph on the CPU plugin: float32 throughout (the inference
    precision is pinned: the plugin's own default is bfloat16 on CPUs with AMX), or with the
    convolutions in int8 when ``int8_ranges`` (calibrate.py) are given."""

    net: LeNet
    threads: int = 0  # 0: the plugin's choice (every core)
    int8_ranges: dict | None = None  # {"conv2_input": [low, high]}: precision int8
    requests: int = 2  # infer requests at most: the detections that may run at once
    backend: str = field(default="openvino", init=False)
    precision: str = field(default="float32", init=False)
    device: str = field(default="cpu", init=False)
    # Larger calls amortize the plugin's per-call cost: int8 takes 0.49 s for 911 images in
    # calls of 64, 0.37 s in 128 and 0.33 s in 512 (AVX2, 2 threads).
    batch_size: int = field(default=512, init=False)

    def __post_init__(self) -> None:
        import openvino as ov

        if self.int8_ranges is not None:
            self.precision = "int8"
        config = {"INFERENCE_PRECISION_HINT": "f32", "PERFORMANCE_HINT": "LATENCY"}
        if self.threads > 0:
            config["INFERENCE_NUM_THREADS"] = int(self.threads)
        self.compiled = ov.Core().compile_model(self._graph(), "CPU", config)
        self._pool: queue.SimpleQueue = queue.SimpleQueue()
        self._lock = threading.Lock()
        self._created = 0

    def _graph(self):
        import openvino as ov
        import openvino.opset13 as op

        net = self.net
        w = _conv_weights(net)
        side = ((net.size - 4) // 2 - 4) // 2
        x = op.parameter([-1, net.channels, net.size, net.size], ov.Type.u8, name="images")
        h = op.convert(x, ov.Type.f32)
        ranges = self.int8_ranges
        # int8: fake-quantize nodes that OpenVINO's low-precision passes turn into int8
        # kernels. The images' own 256 levels are exact; the second input's come from the
        # calibration.
        inputs = {"conv1": (0.0, 255.0), "conv2": None}
        if ranges is not None:
            inputs["conv2"] = tuple(ranges["conv2_input"])

        def fq(h, low, high, levels):
            lo, hi = np.asarray(low, np.float32), np.asarray(high, np.float32)
            return op.fake_quantize(
                h, op.constant(lo), op.constant(hi), op.constant(lo), op.constant(hi), levels
            )

        def conv(h, name):
            weight = op.constant(w[f"{name}.weight"])
            if ranges is not None:
                h = fq(h, *inputs[name], 256)
                m = np.abs(w[f"{name}.weight"]).max(axis=(1, 2, 3), keepdims=True)
                weight = fq(weight, -m, m, 255)
            h = op.convolution(h, weight, [1, 1], [0, 0], [0, 0], [1, 1])
            return op.add(h, op.constant(w[f"{name}.bias"].reshape(1, -1, 1, 1)))

        def pool(h):
            return op.max_pool(h, [2, 2], [1, 1], [0, 0], [0, 0], [2, 2]).output(0)

        h = pool(conv(h, "conv1"))
        h = pool(conv(h, "conv2"))
        h = op.reshape(h, op.constant(np.array([-1, 50 * side * side], np.int64)), False)
        h = op.matmul(h, op.constant(w["ip1.weight"]), False, True)
        h = op.relu(op.add(h, op.constant(w["ip1.bias"])))
        h = op.matmul(h, op.constant(w["ip2.weight"]), False, True)
        h = op.add(h, op.constant(w["ip2.bias"]))
        return ov.Model([h], [x], "lenet")

    def logits(self, images: np.ndarray) -> np.ndarray:
        # A pool of infer requests, one per concurrent caller up to ``requests``: a compiled
        # model's own request serves one call at a time ("Infer Request is busy" under
        # concurrent detections), and each request keeps its intermediate buffers (about
        # 300 MB at 512 images), so one per server thread would grow without bound.
        try:
            request = self._pool.get_nowait()
        except queue.Empty:
            with self._lock:
                new = self._created < self.requests
                self._created += new
            request = self.compiled.create_infer_request() if new else self._pool.get()
        try:
            x = np.ascontiguousarray(images, dtype=np.uint8)
            return np.array(request.infer([x])[0], dtype=np.float32)
        finally:
            self._pool.put(request)

    def warm_up(self) -> None:
        """Allocate every pooled request's buffers at full batch size now, so that they count
        in the idle process's memory rather than in the first requests'."""
        x = np.zeros((self.batch_size, self.net.channels, self.net.size, self.net.size), np.uint8)
        with self._lock:
            while self._created < self.requests:
                self._created += 1
                self._pool.put(self.compiled.create_infer_request())
        held = [self._pool.get() for _ in range(self.requests)]
        for request in held:
            request.infer([x])
        for request in held:
            self._pool.put(request)


def make_runner(
    net: LeNet,
    backend: str,
    precision: str,
    device: str = "cpu",
    threads: int = 0,
    int8_ranges: dict | None = None,
    concurrency: int = 2,
) -> NetRunner:
    """A runner for resolved names (resolve_backend, resolve_device)."""
    if backend == "openvino":
        if device != "cpu":
            raise InvalidArgumentError("device", "the openvino backend runs on the CPU only")
        if precision == "int8" and int8_ranges is None:
            raise InvalidArgumentError("precision", "int8 needs a calibration (calibrate.py)")
        return OpenVinoRunner(
            net, threads, int8_ranges if precision == "int8" else None, max(1, concurrency)
        )
    return TorchRunner(net, precision, device)
