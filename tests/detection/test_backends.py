"""Where the network runs: torch and OpenVINO give the same scores on the shipped weights, the
choice follows the machine, and a bad choice is a named error."""

from __future__ import annotations

import numpy as np
import pytest
import torch

from graspd.schema.errors import InvalidArgumentError
from services.detection import backends
from services.detection.backends import resolve_backend, resolve_device
from services.detection.classifier import GraspClassifier
from services.detection.detector import Detector, DetectorConfig


@pytest.fixture(scope="module")
def images():
    """Sparse uint8 images like grasp images (mostly empty, some full-scale pixels)."""
    rng = np.random.default_rng(0)
    x = rng.integers(0, 256, size=(300, 15, 60, 60), dtype=np.uint8)
    x[rng.random(x.shape) < 0.7] = 0
    return x


@pytest.fixture(scope="module")
def torch_f32():
    return GraspClassifier.load(None, "15", "float32", backend="torch")


@pytest.mark.skipif(not backends.openvino_available(), reason="openvino is not installed")
def test_openvino_scores_equal_float32_torch_on_the_shipped_weights(images, torch_f32):
    ov = GraspClassifier.load(None, "15", "float32", backend="openvino")
    assert (ov.backend, ov.precision, ov.device) == ("openvino", "float32", "cpu")
    a = torch_f32.runner.logits(images)
    b = ov.runner.logits(images)
    assert a.dtype == b.dtype == np.float32 and a.shape == b.shape == (len(images), 2)
    assert np.abs(a - b).max() < 1e-4
    assert np.abs(torch_f32.score(images) - ov.score(images)).max() < 1e-5
    # Mirror averaging goes through the same runner.
    m1 = torch_f32.score(images[:40], mirror_average=True)
    m2 = ov.score(images[:40], mirror_average=True)
    assert np.abs(m1 - m2).max() < 1e-5


@pytest.mark.parametrize("backend", ["torch", "openvino"])
def test_scores_do_not_depend_on_the_batch_size(images, backend):
    if backend == "openvino" and not backends.openvino_available():
        pytest.skip("openvino is not installed")
    clf = GraspClassifier.load(None, "15", "float32", backend=backend)
    whole = clf.score(images)
    clf.batch_size = 37
    assert np.abs(clf.score(images) - whole).max() < 1e-6


def test_auto_follows_the_machine(monkeypatch):
    monkeypatch.delenv(backends.ENV_BACKEND, raising=False)
    bf16, ov = backends.bf16_native(), backends.openvino_available()

    def expected(calibrated: bool) -> tuple[str, str]:
        if bf16:
            return "torch", "bfloat16"
        if ov:
            return "openvino", "int8" if calibrated else "float32"
        return "torch", "float32"

    assert resolve_backend("auto", "auto") == expected(False)
    assert resolve_backend("auto", "auto", int8_calibrated=True) == expected(True)
    # float32 asked for explicitly still gets the fastest float32 backend
    assert resolve_backend("auto", "float32", int8_calibrated=True)[1] == "float32"
    assert resolve_backend("auto", "bfloat16") == ("torch", "bfloat16")
    assert resolve_backend("torch", "float32") == ("torch", "float32")
    # The shipped weights carry their calibration.
    clf = GraspClassifier.load(None, "15")
    assert (clf.backend, clf.precision) == expected(True)


@pytest.mark.skipif(not backends.openvino_available(), reason="openvino is not installed")
def test_int8_stays_close_to_float32_and_needs_its_own_calibration(images, torch_f32, tmp_path):
    q = GraspClassifier.load(None, "15", "int8")
    assert (q.backend, q.precision) == ("openvino", "int8")
    a, b = torch_f32.score(images), q.score(images)
    assert np.abs(a - b).max() < 0.15 and np.corrcoef(a, b)[0, 1] > 0.99
    # A copy of the weights without the calibration file: int8 is refused by name, auto
    # falls back to float32.
    import shutil

    from services.detection.classifier import DEFAULT_WEIGHTS
    from services.detection.training.calibrate import calibration_path

    w = tmp_path / "lenet_15.pt"
    shutil.copy(DEFAULT_WEIGHTS["15"], w)
    with pytest.raises(InvalidArgumentError, match="calibration") as info:
        GraspClassifier.load(w, "15", "int8")
    assert info.value.field == "precision"
    if not backends.bf16_native():
        assert GraspClassifier.load(w, "15", backend="openvino").precision == "float32"
    # A calibration made for other weights is refused.
    doc = calibration_path(DEFAULT_WEIGHTS["15"]).read_text()
    calibration_path(w).write_text(doc.replace(q.meta["sha256"], "0" * 64))
    with pytest.raises(InvalidArgumentError, match="other weights"):
        GraspClassifier.load(w, "15", "int8")


def test_the_environment_variable_forces_a_backend(monkeypatch):
    monkeypatch.setenv(backends.ENV_BACKEND, "torch")
    clf = GraspClassifier.load(None, "15", "float32")
    assert clf.backend == "torch"
    monkeypatch.setenv(backends.ENV_BACKEND, "tensorrt")
    with pytest.raises(InvalidArgumentError) as info:
        GraspClassifier.load(None, "15")
    assert info.value.field == "backend" and "tensorrt" in str(info.value)


@pytest.mark.parametrize(
    ("backend", "precision", "field"),
    [("nope", "auto", "backend"), ("torch", "fp16", "precision"), ("openvino", "bfloat16", "")],
)
def test_bad_choices_name_their_field(backend, precision, field):
    if backend == "openvino":
        if not backends.openvino_available():
            pytest.skip("openvino is not installed")
        field = "precision"
    with pytest.raises(InvalidArgumentError) as info:
        resolve_backend(backend, precision)
    assert info.value.field == field


def test_device_selection_on_this_machine():
    assert resolve_device("cpu") == "cpu"
    assert resolve_device("auto") == ("cuda" if torch.cuda.is_available() else "cpu")
    with pytest.raises(InvalidArgumentError) as info:
        resolve_device("tpu")
    assert info.value.field == "device"
    if not torch.cuda.is_available():
        with pytest.raises(InvalidArgumentError, match="no GPU") as info:
            resolve_device("cuda")
        assert info.value.field == "device"
        with pytest.raises(InvalidArgumentError):
            GraspClassifier.load(None, "15", device="cuda")


@pytest.mark.skipif(not torch.cuda.is_available(), reason="needs a CUDA GPU")
def test_cuda_scores_equal_the_cpu_ones(images, torch_f32):
    gpu = GraspClassifier.load(None, "15", "float32", device="cuda")
    assert gpu.device == "cuda" and gpu.backend == "torch"
    assert np.abs(gpu.score(images) - torch_f32.score(images)).max() < 1e-3


def test_the_detector_reports_where_its_network_runs():
    det = Detector(DetectorConfig(representations=("15",), backend="torch", precision="float32"))
    det.load()
    assert det.model_ids["15"].startswith("15-channel LeNet torch float32 cpu sha256:")


@pytest.mark.skipif(not backends.openvino_available(), reason="openvino is not installed")
def test_openvino_serves_concurrent_callers(images):
    from concurrent.futures import ThreadPoolExecutor

    clf = GraspClassifier.load(None, "15", "float32", backend="openvino")
    parts = [images[i::4] for i in range(4)]
    serial = [clf.score(p) for p in parts]
    with ThreadPoolExecutor(4) as pool:
        together = list(pool.map(clf.score, parts * 2))
    for a, b in zip(serial * 2, together, strict=True):
        assert np.array_equal(a, b)
