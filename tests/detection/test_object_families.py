"""The thousand-object training set: procedural families and rescaled random_urdfs, watertight,
sized to the aperture range, a validation set apart from training and test; a tiny generation
pass over one object of each source."""

from __future__ import annotations

import numpy as np
import pytest

from services.common.object_families import FAMILIES, LONG_MAX_M, family_mesh
from services.common.objects import ObjectInfo, load_mesh, resolve_object_set
from services.detection.hand import HandGeometry
from services.detection.training.dataset import run_generation, shard_specs, skip_reason


@pytest.mark.parametrize("family", FAMILIES)
def test_every_family_is_watertight_and_sized_for_the_gripper(family):
    for index in range(4):
        mesh = family_mesh(family, index)
        assert mesh.is_watertight, (family, index)
        extents = np.sort(mesh.bounding_box_oriented.primitive.extents)
        assert 0.014 <= extents[0] <= 0.0851, (family, index, extents)
        assert extents[-1] <= LONG_MAX_M + 1e-6, (family, index, extents)
    # seeded: the same index gives the same mesh
    assert np.array_equal(family_mesh(family, 1).vertices, family_mesh(family, 1).vertices)


def test_a_thousand_objects_apart_from_validation_and_test():
    large = {o.name for o in resolve_object_set("large")}
    validation = {o.name for o in resolve_object_set("validation")}
    test = {o.name for o in resolve_object_set("test")}
    assert len(large) >= 1000 and len(validation) >= 100
    assert not large & validation and not large & test and not validation & test
    sources = {o.source for o in resolve_object_set("large")}
    assert sources == {"ycb", "family", "random_urdfs_wide"}


def test_rescaled_blobs_span_the_aperture_range():
    hand = HandGeometry()
    smallest = []
    for i in range(0, 1000, 97):
        mesh = load_mesh(ObjectInfo(f"rurdf_{i:03d}", "other", source="random_urdfs_wide"))
        if skip_reason(mesh, hand, watertight=True) is None:
            smallest.append(np.sort(mesh.bounding_box_oriented.primitive.extents)[0])
    assert len(smallest) >= 8
    assert min(smallest) < 0.04 < 0.06 < max(smallest) <= 0.0851


def test_a_tiny_generation_pass_over_each_source(tmp_path):
    objs = resolve_object_set("fam_mug_000,rurdf_001,065-e_cups")
    specs = shard_specs(objs, 1, 5, "real", samples_per_view=20, max_examples=40)
    manifest = run_generation(specs, tmp_path, workers=1, progress=False)
    assert manifest["shards"] + manifest["skipped_count"] == 3
    assert manifest["examples"] > 0 and manifest["label"]["label"] == "reference"
