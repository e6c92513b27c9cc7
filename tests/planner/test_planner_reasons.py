"""PlanResult.reasons: why each input grasp was not planned, on synthetic scenes."""

from __future__ import annotations

import numpy as np
import pytest

from services.planner.inputs import GraspBatch
from services.planner.params import PlannerParams, SceneParams
from services.planner.planning import COUNTED_AS, PRUNE_REASONS, PruneReason, plan_grasps
from services.planner.scenes import box_grasps, hand_rotation, tray_scene

Q_NOW = np.array([0.0, -0.55, 0.0, 0.75, 0.0, 1.26, 0.0])
DOWN = np.array([0.0, 0.0, -1.0])
CENTRE = np.array([0.6, -0.35, -0.15])
NO_CLOUD = np.zeros((0, 3))


def above(height: float) -> np.ndarray:
    return CENTRE + np.array([0.0, 0.0, height])


def top_down(centre, width=0.05, binormal=(0.0, 1.0, 0.0)) -> GraspBatch:
    rot = hand_rotation(DOWN, np.array(binormal))
    pos = np.asarray(centre, float) - 0.03 * rot[:, 0]
    return GraspBatch(pos[None], rot[None], np.array([width]))


def block(centre, size, step=0.01) -> np.ndarray:
    axes = [np.arange(-s / 2, s / 2 + 1e-9, step) for s in size]
    g = np.stack(np.meshgrid(*axes, indexing="ij"), -1).reshape(-1, 3)
    return g + np.asarray(centre)


def ball(centre, radius, count=4000) -> np.ndarray:
    """The upper three quarters of a sphere's surface (what sensors above a ball see)."""
    i = np.arange(count) + 0.5
    z = 1.0 - 2.0 * i / count
    phi = np.pi * (1.0 + 5**0.5) * i
    r = np.sqrt(1.0 - z**2)
    unit = np.stack([r * np.cos(phi), r * np.sin(phi), z], axis=1)
    return np.asarray(centre) + radius * unit[z >= -0.5]


def _tray_wall_grasp() -> GraspBatch:
    """2.5 cm from the tray's +x wall, closing toward it to 3 cm: the closing finger sweeps
    through the wall (tests/planner/test_planner_planning.py)."""
    scene = SceneParams()
    wall_x = scene.tray_centre_xy[0] + 0.5 * scene.tray_size_xy[0] - 0.5 * scene.tray_wall_thickness
    top = scene.table_top_z + scene.tray_wall_height
    return top_down([wall_x - 0.025, scene.tray_centre_xy[1], top - 0.01], 0.03, (1.0, 0.0, 0.0))


# the object a free grasp closes on: 4 cm across where the pads are
SOLID = block(CENTRE, (0.03, 0.04, 0.03), step=0.002)
FIXED_PADS = PlannerParams(fit_pads=False)
CASES = {
    "planned": (top_down(CENTRE), SOLID, None, PruneReason.PLANNED),
    "too narrow for Baxter": (top_down(CENTRE, 0.02), SOLID, None, PruneReason.WIDTH),
    # the pads would close on a 1.4 cm plate under a 5 cm cap
    "pads on a sliver": (
        top_down(CENTRE),
        np.concatenate(
            [
                block(CENTRE, (0.03, 0.014, 0.03), step=0.002),
                block(above(0.025), (0.03, 0.05, 0.006), step=0.002),
            ]
        ),
        None,
        PruneReason.PAD_SPAN,
    ),
    # pads 3 cm deep end on a ball's cap
    "pads on a taper": (
        top_down(above(0.033), 0.057),
        ball(CENTRE, 0.0285),
        FIXED_PADS,
        PruneReason.TAPER,
    ),
    "out of reach": (top_down([2.5, 0.0, 0.0]), NO_CLOUD, None, PruneReason.NO_IK),
    # right_e1's range is 2.668 rad: no configuration keeps 1.4 rad from both limits
    "joint margin": (
        top_down(CENTRE),
        NO_CLOUD,
        PlannerParams(joint_limit_margin=1.4),
        PruneReason.JOINT_LIMITS,
    ),
    "inside an obstacle": (
        top_down(CENTRE),
        block(CENTRE, (0.2, 0.2, 0.3)),
        None,
        PruneReason.GRIPPER_COLLISION,
    ),
    "closing onto the tray wall": (
        _tray_wall_grasp(),
        NO_CLOUD,
        FIXED_PADS,
        PruneReason.CLOSING_COLLISION,
    ),
    "lift out of reach": (
        top_down(CENTRE),
        SOLID,
        PlannerParams(lift_distance=1.5),
        PruneReason.NO_APPROACH,
    ),
    # a shelf 40 cm above the object: clear of the gripper's approach, not of the arm
    "arm under a shelf": (
        top_down(CENTRE),
        np.concatenate([SOLID, block(above(0.40), (0.3, 0.3, 0.02))]),
        None,
        PruneReason.ARM_COLLISION,
    ),
}


@pytest.mark.parametrize("case", list(CASES))
def test_each_stage_says_why_it_dropped_a_grasp(case):
    grasps, cloud, params, expected = CASES[case]
    result = plan_grasps(grasps, cloud, Q_NOW, params)
    assert result.reasons.shape == (1,)
    assert PruneReason(result.reasons[0]) == expected
    assert len(result.plans) == (expected == PruneReason.PLANNED)
    if expected != PruneReason.PLANNED:
        assert result.pruned[COUNTED_AS[expected]] == 1


def test_every_reason_counts_toward_one_api_count():
    assert set(COUNTED_AS) == set(PruneReason) - {PruneReason.PLANNED}
    assert set(COUNTED_AS.values()) == set(PRUNE_REASONS)


@pytest.mark.parametrize("params", [PlannerParams(), PlannerParams(voxel_size=0.02)])
def test_reasons_on_a_tray_scene_match_the_plans_and_the_counts(params):
    scene = tray_scene(12000, 8, seed=1)
    grasps = box_grasps(scene, 250, seed=101)
    result = plan_grasps(grasps, scene.points, Q_NOW, params)
    reasons = result.reasons
    assert reasons.shape == (len(grasps),)
    planned = np.flatnonzero(reasons == PruneReason.PLANNED)
    assert sorted(p.grasp_index for p in result.plans) == planned.tolist()
    counts = dict.fromkeys(PRUNE_REASONS, 0)
    for r in reasons[reasons != PruneReason.PLANNED]:
        counts[COUNTED_AS[PruneReason(r)]] += 1
    assert counts == result.pruned
    # more than the width and collision stages at work
    assert len(set(reasons.tolist())) >= 3


def test_an_empty_batch_has_no_reasons():
    empty = GraspBatch(np.zeros((0, 3)), np.zeros((0, 3, 3)), np.zeros(0))
    assert plan_grasps(empty, NO_CLOUD, Q_NOW).reasons.shape == (0,)
