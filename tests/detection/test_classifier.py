"""LeNet's shape, the shipped weights, and detection that scores and sorts candidates."""

import numpy as np
import pytest
import torch

from graspd.schema.errors import InvalidArgumentError
from services.detection.classifier import DEFAULT_WEIGHTS, GraspClassifier, sha256
from services.detection.lenet import LeNet
from services.detection.params import CandidateParams
from services.detection.pipeline import run_detection
from tests.scenes import box_mesh, stereo_cloud


def test_lenet_is_caffes():
    net = LeNet(15)
    assert (net.conv1.in_channels, net.conv1.out_channels, net.conv1.kernel_size) == (
        15,
        20,
        (5, 5),
    )
    assert (net.conv2.out_channels, net.conv2.kernel_size) == (50, (5, 5))
    assert (net.ip1.in_features, net.ip1.out_features, net.ip2.out_features) == (7200, 500, 2)
    assert net(torch.zeros(2, 15, 60, 60, dtype=torch.uint8)).shape == (2, 2)


@pytest.mark.parametrize("rep", ["15", "3"])
def test_shipped_weights_load_and_match_the_model_card(rep):
    path = DEFAULT_WEIGHTS[rep]
    clf = GraspClassifier.load(representation=rep)
    assert clf.representation == rep and clf.net.channels == int(rep)
    card = (path.parent / "MODEL_CARD.md").read_text()
    assert sha256(path) in card
    scores = clf.score(np.zeros((3, int(rep), 60, 60), dtype=np.uint8))
    assert scores.shape == (3,) and ((scores >= 0) & (scores <= 1)).all()


def test_bad_weights_and_images_are_clear_errors(tmp_path):
    with pytest.raises(InvalidArgumentError, match="weights: no weights file"):
        GraspClassifier.load(tmp_path / "missing.pt")
    clf = GraspClassifier.load(representation="3")
    with pytest.raises(InvalidArgumentError, match="images: expected"):
        clf.score(np.zeros((2, 15, 60, 60), dtype=np.uint8))


def test_detection_scores_and_sorts_best_first():
    cloud = stereo_cloud(box_mesh((0.05, 0.07, 0.12)), np.array([0.0, 0.0, 0.06]))
    clf = GraspClassifier.load(representation="3")
    run = run_detection(cloud, CandidateParams(num_samples=60), classifier=clf)
    g = run.candidates.grasps
    assert len(g) > 10 and np.isfinite(g.scores).all()
    assert (np.diff(g.scores) <= 0).all()
    assert run.images.shape[1] == 3 and run.seconds["classify"] > 0
    # Images and closing regions follow the new order.
    again = clf.score(run.images)
    assert np.allclose(again, g.scores)
    held = np.bincount(run.candidates.closing.candidate, minlength=len(g))
    assert (held > 0).all()
