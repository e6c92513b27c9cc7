"""The one table of detect-request options (graspd.schema.request_options): it covers every
field of DetectionParams, HandGeometry and the GraspRegion oneof, its defaults are the
server's, and flags and query parameters set the same request fields."""

from __future__ import annotations

import argparse

import numpy as np
import pytest

from graspd.schema.errors import InvalidArgumentError
from graspd.schema.request_options import (
    OPTIONS,
    add_request_arguments,
    apply_arguments,
    apply_query,
    option,
)
from graspd.v1 import detection_pb2, hand_pb2, image_pb2

TARGETS = {o.target for o in OPTIONS}


def _parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(exit_on_error=False)
    add_request_arguments(p)
    return p


def test_the_table_covers_every_detection_params_field():
    missing = [
        f.name
        for f in detection_pb2.DetectionParams.DESCRIPTOR.fields
        if f"params.{f.name}" not in TARGETS
    ]
    assert not missing, f"DetectionParams fields without an option: {missing}"


def test_the_table_covers_every_hand_geometry_field():
    missing = [
        f.name for f in hand_pb2.HandGeometry.DESCRIPTOR.fields if f"hand.{f.name}" not in TARGETS
    ]
    assert not missing, f"HandGeometry fields without an option: {missing}"


def test_the_table_covers_the_region_oneof_and_the_mask():
    oneof = detection_pb2.GraspRegion.DESCRIPTOR.oneofs_by_name["region"]
    missing = [
        f.name
        for f in oneof.fields
        if not any(t == f"region.{f.name}" or t.startswith(f"region.{f.name}.") for t in TARGETS)
    ]
    missing += [
        f"mask.{f.name}"
        for f in detection_pb2.ImageMask.DESCRIPTOR.fields
        if f"region.mask.{f.name}" not in TARGETS
    ]
    assert not missing, f"GraspRegion variants without an option: {missing}"


def test_every_target_is_a_request_field():
    """No option points at a field the request does not have (a renamed field fails here)."""
    for opt in OPTIONS:
        msg = detection_pb2.DetectGraspsRequest()
        *path, leaf = opt.target.split(".")
        for part in path:
            msg = getattr(msg, part)
        assert leaf in msg.DESCRIPTOR.fields_by_name, opt.target


def test_flags_are_the_field_names_in_kebab_case():
    for opt in OPTIONS:
        field = opt.target.split(".")[-1]
        if opt.target.startswith("params."):
            assert opt.flag == "--" + field.replace("_", "-")
        elif opt.target.startswith("hand."):
            assert opt.flag == "--hand-" + field.replace("_", "-")
    assert option("cluster_grasps").flags == ("--cluster-grasps", "--cluster")
    assert option("representation").flags == ("--representation", "--channels")
    assert option("region_box").flag == "--region-box"
    assert option("sample_above_plane_m").flag == "--sample-above-plane-m"


def test_defaults_are_the_servers():
    """The help's defaults are what the detection service uses for an unset field."""
    from services.detection.hand import HandGeometry
    from services.detection.params import CandidateParams, ImageParams

    cp, hand = CandidateParams(), HandGeometry()
    assert option("num_samples").default == cp.num_samples
    assert option("num_orientations").default == cp.num_orientations
    assert option("seed").default == cp.seed
    assert option("voxel_size_m").default == cp.voxel_size
    assert option("check_behind_hand").default == cp.check_behind_hand
    assert option("min_aperture_m").default == cp.min_aperture
    assert option("max_aperture_m").default == cp.max_aperture
    assert option("sample_above_plane_m").default == cp.sample_above_plane
    assert option("tabletop").default == cp.tabletop
    assert option("representation").default == ImageParams().representation
    for field in ("finger_width", "outer_diameter", "depth", "height", "init_bite"):
        assert option(f"hand_{field}_m").default == getattr(hand, field), field


def test_unset_flags_leave_the_request_empty():
    req = apply_arguments(detection_pb2.DetectGraspsRequest(), _parser().parse_args([]))
    assert req == detection_pb2.DetectGraspsRequest()


def test_flags_set_the_fields():
    args = _parser().parse_args(
        [
            "--num-samples", "40", "--channels", "3", "--cluster", "--min-score", "0.2",
            "--workspace", "-1", "-1", "0", "1", "1", "2", "--voxel-size-m", "0.004",
            "--no-check-behind-hand", "--sample-above-plane-m", "0.01", "--tabletop",
            "--hand-outer-diameter-m", "0.1", "--hand-depth-m", "0.05",
            "--region-box", "0", "0", "0", "0.1", "0.1", "0.1", "--mirror-average",
        ]
    )  # fmt: skip
    req = apply_arguments(detection_pb2.DetectGraspsRequest(), args)
    p = req.params
    assert p.num_samples == 40 and p.representation == detection_pb2.IMAGE_REPRESENTATION_CHANNELS_3
    assert p.cluster_grasps and p.min_score == pytest.approx(0.2)
    assert p.workspace.max_corner_m.z == 2.0 and p.voxel_size_m == pytest.approx(0.004)
    assert p.HasField("check_behind_hand") and not p.check_behind_hand
    assert p.sample_above_plane_m == pytest.approx(0.01) and p.tabletop and p.mirror_average
    assert req.hand.outer_diameter_m == pytest.approx(0.1)
    assert req.hand.depth_m == pytest.approx(0.05) and not req.hand.HasField("height_m")
    assert req.region.WhichOneof("region") == "box"
    assert not p.HasField("seed")  # unset: the server's default


def test_region_indices_points_and_mask(tmp_path):
    (tmp_path / "idx.txt").write_text("3 4\n5,6\n")
    req = apply_arguments(
        detection_pb2.DetectGraspsRequest(),
        _parser().parse_args(["--region-indices", "@" + str(tmp_path / "idx.txt")]),
    )
    assert list(req.region.point_indices.indices) == [3, 4, 5, 6]
    args = _parser().parse_args(
        ["--region-sample-points", "0", "0", "1", "--region-sample-points", "0.1", "0", "1"]
    )
    req = apply_arguments(detection_pb2.DetectGraspsRequest(), args)
    assert len(req.region.sample_points.points) == 2
    mask = np.zeros((4, 6), dtype=np.uint8)
    mask[1:3, 2:4] = 255
    np.save(tmp_path / "m.npy", mask)
    args = _parser().parse_args(
        ["--mask", str(tmp_path / "m.npy"), "--mask-depth-image-index", "0"]
    )
    req = apply_arguments(detection_pb2.DetectGraspsRequest(), args)
    m = req.region.mask
    assert (m.mask.width, m.mask.height) == (6, 4)
    assert m.mask.encoding == image_pb2.Image.ENCODING_UINT8
    assert m.HasField("depth_image_index") and m.depth_image_index == 0
    assert np.frombuffer(m.mask.data, np.uint8).sum() == 4  # nonzero pixels as 1
    png = b"\x89PNG\r\n\x1a\n" + b"rest of a png"
    (tmp_path / "m.png").write_bytes(png)
    req = apply_arguments(
        detection_pb2.DetectGraspsRequest(),
        _parser().parse_args(["--mask", str(tmp_path / "m.png")]),
    )
    assert req.region.mask.mask.encoding == image_pb2.Image.ENCODING_PNG
    assert req.region.mask.mask.data == png


def test_flag_errors_name_the_flag(tmp_path):
    cases = [
        (["--region-indices", "1,x"], "--region-indices"),
        (["--region-box", "1", "0", "0", "0", "1", "1"], "--region-box"),
        (["--num-samples", "-3"], "--num-samples"),
        (["--mask", str(tmp_path / "none.png")], "--mask"),
        (
            ["--region-box", "0", "0", "0", "1", "1", "1", "--region-indices", "1"],
            "--region-box",
        ),
        (["--min-score", "nan"], "--min-score"),
    ]
    for argv, flag in cases:
        with pytest.raises(InvalidArgumentError) as exc:
            apply_arguments(detection_pb2.DetectGraspsRequest(), _parser().parse_args(argv))
        assert exc.value.field == flag, (argv, exc.value)


def test_query_parameters_set_the_same_fields_as_flags():
    flags = _parser().parse_args(
        ["--num-samples", "50", "--tabletop", "--hand-depth-m", "0.05", "--channels", "3",
         "--workspace", "-1", "-1", "0", "1", "1", "2", "--region-indices", "1,2,3",
         "--no-check-behind-hand", "--sample-above-plane-m", "0.01"]
    )  # fmt: skip
    from_flags = apply_arguments(detection_pb2.DetectGraspsRequest(), flags)
    from_query = apply_query(
        detection_pb2.DetectGraspsRequest(),
        {
            "num_samples": "50",
            "tabletop": "true",
            "hand_depth_m": "0.05",
            "representation": "3",
            "workspace": "-1,-1,0,1,1,2",
            "region_indices": "1,2,3",
            "check_behind_hand": "false",
            "sample_above_plane_m": "0.01",
        },
    )
    assert from_query == from_flags
    req = apply_query(
        detection_pb2.DetectGraspsRequest(),
        {"region_sample_points": ["0,0,1", "0.1,0,1;0.2,0,1"], "seed": ["1", "7"], "tabletop": ""},
    )
    assert len(req.region.sample_points.points) == 3
    assert req.params.seed == 7 and req.params.tabletop


@pytest.mark.parametrize(
    "params, name, problem",
    [
        ({"num_samples": "many"}, "num_samples", "must be an integer"),
        ({"num_samples": "-1"}, "num_samples", ">= 0"),
        ({"min_score": "high"}, "min_score", "must be a number"),
        ({"tabletop": "maybe"}, "tabletop", "true or false"),
        ({"workspace": "0,0,0,1,1"}, "workspace", "expected 6 numbers"),
        ({"representation": "7"}, "representation", "one of"),
        ({"region_indices": "a,b"}, "region_indices", "integers"),
        ({"region_indices": "@/etc/passwd"}, "region_indices", "command line"),
        ({"mask": "x"}, "mask", "multipart"),
        ({"num_sample": "5"}, "num_sample", "not a detect option"),
        ({"region_box": "0,0,0,1,1,1", "region_indices": "1"}, "region_box", "one region"),
        ({"max_grasps": str(2**40)}, "max_grasps", "out of range"),
        ({"hand_depth_m": "inf"}, "hand_depth_m", "finite"),
    ],
)
def test_query_errors_name_the_parameter(params, name, problem):
    with pytest.raises(InvalidArgumentError, match=problem) as exc:
        apply_query(detection_pb2.DetectGraspsRequest(), params)
    assert exc.value.field == name


def test_query_ignores_the_callers_own_parameters():
    req = apply_query(
        detection_pb2.DetectGraspsRequest(), {"format": "pcd", "seed": "3"}, ignore={"format"}
    )
    assert req.params.seed == 3
