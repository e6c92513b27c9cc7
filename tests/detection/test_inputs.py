"""Bad input raises InvalidArgumentError naming the argument and the problem."""

import numpy as np
import pytest

from graspd.schema.errors import InvalidArgumentError
from services.detection.candidates import sample_grasp_candidates
from services.detection.cloud import Box, GraspRegion, ViewCloud
from services.detection.hand import HandGeometry
from services.detection.params import CandidateParams, ImageParams


def _raises(field: str, fn, *args, **kwargs) -> InvalidArgumentError:
    with pytest.raises(InvalidArgumentError) as info:
        fn(*args, **kwargs)
    assert info.value.field == field, str(info.value)
    assert str(info.value).startswith(field + ":")
    return info.value


def test_empty_cloud():
    err = _raises("points", ViewCloud.create, np.zeros((0, 3)))
    assert "empty" in err.problem


def test_all_nan_cloud():
    err = _raises("points", ViewCloud.create, np.full((10, 3), np.nan))
    assert "finite" in err.problem


@pytest.mark.parametrize("shape", [(10,), (10, 2), (10, 4), (2, 3, 3)])
def test_wrong_point_shape(shape):
    err = _raises("points", ViewCloud.create, np.zeros(shape))
    assert "(N, 3)" in err.problem


def test_points_not_numbers():
    _raises("points", ViewCloud.create, [["a", "b", "c"]])


def test_viewpoints_shape():
    _raises("viewpoints", ViewCloud.create, np.zeros((5, 3)), viewpoints=np.zeros((2, 2)))


def test_camera_index_out_of_range():
    err = _raises(
        "camera_index",
        ViewCloud.create,
        np.zeros((4, 3)),
        viewpoints=np.zeros((2, 3)),
        camera_index=[0, 1, 2, 0],
    )
    assert "2" in err.problem and "out of range" in err.problem


def test_camera_index_negative_and_shape():
    _raises("camera_index", ViewCloud.create, np.zeros((3, 3)), camera_index=[0, -1, 0])
    _raises("camera_index", ViewCloud.create, np.zeros((3, 3)), camera_index=[0, 0])


def test_seen_by_shape_and_unseen_point():
    _raises("seen_by", ViewCloud.create, np.zeros((3, 3)), seen_by=np.ones((3, 2), bool))
    mask = np.ones((3, 1), bool)
    mask[1] = False
    err = _raises("seen_by", ViewCloud.create, np.zeros((3, 3)), seen_by=mask)
    assert "point 1" in err.problem


def test_normals_shape():
    _raises("normals", ViewCloud.create, np.zeros((3, 3)), normals=np.zeros((2, 3)))


def test_hand_that_cannot_close():
    err = _raises("hand.outer_diameter", HandGeometry, finger_width=0.05, outer_diameter=0.1)
    assert "two finger widths" in err.problem


@pytest.mark.parametrize("name", ["finger_width", "outer_diameter", "depth", "height"])
def test_hand_non_positive(name):
    _raises(f"hand.{name}", HandGeometry, **{name: 0.0})


def test_hand_bite_deeper_than_fingers():
    _raises("hand.init_bite", HandGeometry, init_bite=0.07)


def test_zero_samples():
    err = _raises("num_samples", CandidateParams, num_samples=0)
    assert "positive" in err.problem


def test_bad_counts_and_sizes():
    _raises("num_orientations", CandidateParams, num_orientations=-1)
    _raises("voxel_size", CandidateParams, voxel_size=float("nan"))
    _raises("seed", CandidateParams, seed=-3)
    _raises("representation", ImageParams, representation="7")
    _raises("occlusion_grid", ImageParams, occlusion_grid=7)


def test_workspace_excludes_everything():
    cloud = ViewCloud.create(np.random.default_rng(0).random((100, 3)))
    params = CandidateParams(workspace=Box.create([5, 5, 5], [6, 6, 6]))
    _raises("workspace", sample_grasp_candidates, cloud, params=params)


def test_bad_workspace_bounds():
    _raises("workspace", Box.create, [0, 0, 0], [1, -1, 1])
    _raises("workspace", Box.from_limits, [0, 1, 0, 1])


def test_region_indices_out_of_range():
    cloud = ViewCloud.create(np.random.default_rng(0).random((100, 3)))
    err = _raises(
        "region.indices",
        sample_grasp_candidates,
        cloud,
        region=GraspRegion.from_indices([3, 100]),
    )
    assert "100" in err.problem


def test_region_forms_are_exclusive():
    _raises("region", GraspRegion, indices=np.array([1]), sample_points=np.zeros((1, 3)))
    _raises("region.indices", GraspRegion.from_indices, [])
    _raises("region.sample_points", GraspRegion.from_sample_points, [[0.0, np.nan, 0.0]])


def test_nonfinite_points_are_dropped_not_fatal():
    rng = np.random.default_rng(0)
    pts = rng.random((500, 3)) * 0.1
    pts[::7] = np.nan
    cs = sample_grasp_candidates(ViewCloud.create(pts), params=CandidateParams(num_samples=20))
    assert np.isfinite(cs.prepared.points).all()
    assert (cs.prepared.voxel_of_input[::7] == -1).all()
