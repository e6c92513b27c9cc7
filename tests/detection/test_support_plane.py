"""The support plane and sampling above it, on scenes whose floor is known."""

import numpy as np
import pytest

from graspd.schema.errors import InvalidArgumentError
from services.detection.candidates import draw_samples, region_pool, sample_grasp_candidates
from services.detection.cloud import ViewCloud
from services.detection.params import CandidateParams
from services.detection.preprocess import prepare_cloud
from services.detection.support_plane import fit_support_plane
from tests.scenes import floor_scene


@pytest.mark.parametrize("tilt", [0.0, 20.0])
def test_fit_recovers_the_floor(tilt):
    cloud, normal = floor_scene(tilt)
    plane = fit_support_plane(cloud.points, cloud.viewpoints, seed=4)
    assert plane is not None
    assert np.degrees(np.arccos(min(1.0, plane.normal @ normal))) < 1.0
    assert abs(plane.offset) < 0.001
    assert 0.3 < plane.inlier_fraction < 0.95


def test_normal_points_to_the_viewpoints_side():
    cloud, normal = floor_scene()
    below = fit_support_plane(-cloud.points, -cloud.viewpoints, seed=0)
    assert below is not None and below.normal @ -normal > 0.99


def test_points_above_are_the_objects():
    cloud, normal = floor_scene(20.0)
    above = fit_support_plane(cloud.points, cloud.viewpoints, seed=1).height(cloud.points) > 0.01
    true_height = cloud.points @ normal
    assert not above[true_height < 0.005].any()
    assert above[true_height > 0.015].all()


def test_degenerate_inputs():
    assert fit_support_plane(np.zeros((2, 3)), np.ones((1, 3))) is None
    same = np.tile([[0.1, 0.2, 0.3]], (50, 1))
    assert fit_support_plane(same, np.ones((1, 3))) is None
    # Where no plane fits, sampling above the plane samples everywhere.
    prepared = prepare_cloud(ViewCloud.create(same), CandidateParams(), {})
    assert len(region_pool(prepared, None, 0, above_plane=0.01).points) == len(prepared.points)


def test_samples_skip_the_floor():
    cloud, normal = floor_scene()
    params = CandidateParams(num_samples=300, seed=2)
    prepared = prepare_cloud(cloud, params, {})
    everywhere = draw_samples(region_pool(prepared, None, 2).points, 300, 2)
    above = draw_samples(region_pool(prepared, None, 2, above_plane=0.01).points, 300, 2)
    assert (everywhere @ normal < 0.005).mean() > 0.3
    assert len(above) == 300
    assert (above @ normal > 0.01).all()


def test_floor_alone_gives_no_candidates_and_no_error():
    cloud, _ = floor_scene(objects=False)
    cs = sample_grasp_candidates(
        cloud, params=CandidateParams(num_samples=100, sample_above_plane=0.01)
    )
    assert len(cs.grasps) == 0 and cs.num_samples == 0


@pytest.mark.parametrize("bad", [-0.01, float("nan"), float("inf")])
def test_bad_height_names_the_field(bad):
    with pytest.raises(InvalidArgumentError) as err:
        CandidateParams(sample_above_plane=bad)
    assert err.value.field == "sample_above_plane"
