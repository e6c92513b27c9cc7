"""Executing plans: a lone box is grasped and binned; empty space and a finger landing on an
object's top fail with their causes; malformed plans are refused and change nothing."""

from __future__ import annotations

import numpy as np
import pytest

from graspd.schema.errors import InvalidArgumentError
from services.robot.scripted import object_footprint, topdown_grasp_on, topdown_plan
from services.robot.settings import PhysicsSettings, SimSettings
from services.robot.sim import GraspPlan, RobotSim

BRICK = "061_foam_brick"  # 5.1 x 5.3 x 7.8 cm, 28 g


@pytest.fixture(scope="module")
def sim(tmp_path_factory):
    with RobotSim(SimSettings(cache_dir=tmp_path_factory.mktemp("robot_cache"))) as s:
        yield s


def lone_brick(sim):
    state = sim.reset_scene(0, [BRICK])
    assert len(state.objects_in_tray) == 1
    return state.objects_in_tray[0]


def test_top_down_grasp_on_a_lone_box_succeeds_and_bins_it(sim):
    brick = lone_brick(sim)
    f = object_footprint(sim, brick.object_id)
    assert 0.03 < f["narrow"] < 0.07
    outcome = sim.execute_plan(topdown_grasp_on(sim, brick.object_id))
    assert outcome.success, outcome
    assert outcome.cause == "none"
    assert (outcome.grasped_object_id, outcome.grasped_object_name) == (0, BRICK)
    assert outcome.held_height >= 0.10
    assert outcome.released_in_bin
    assert outcome.knocked_out_object_ids == []
    phases = outcome.sim_seconds
    assert phases["hold"] == pytest.approx(1.0, abs=0.01)
    assert phases["total"] == pytest.approx(
        sum(v for k, v in phases.items() if k != "total"), abs=1e-3
    )
    state = sim.state()
    assert state.objects_in_tray == [] and state.removed_object_ids == [0]
    np.testing.assert_allclose(state.joint_positions, sim.home, atol=0.01)


def test_grasp_at_empty_space_fails_with_no_contact(sim):
    brick = lone_brick(sim)
    lay = sim.settings.layout
    # The tray quadrant diagonally opposite the brick.
    x = 0.51 if brick.position[0] > lay.tray_center_xy[0] else 0.69
    y = -0.23 if brick.position[1] < lay.tray_center_xy[1] else -0.47
    plan = topdown_plan(sim, np.array([x, y]), lay.tray_floor_top_z + 0.015, np.array([0, 1]))
    outcome = sim.execute_plan(plan)
    assert not outcome.success
    assert outcome.cause == "no_contact"
    assert outcome.grasped_object_id is None
    assert len(sim.state().objects_in_tray) == 1


def test_fingers_landing_on_the_top_is_a_collision_before_closing(sim):
    brick = lone_brick(sim)
    # Shift the hand 3.5 cm along the closing direction: one pad comes down on the top face.
    outcome = sim.execute_plan(topdown_grasp_on(sim, brick.object_id, offset=0.035))
    assert not outcome.success
    assert outcome.cause == "collision_before_closing"
    assert outcome.collision_with == f"object 0 ({BRICK})"
    link, phase = outcome.collision_detail.split(" during ")
    assert phase == "approach" and link.startswith("r_gripper_"), outcome.collision_detail
    assert "close" not in outcome.sim_seconds  # the fingers never closed


def _banana_held_off_centre(sim) -> str:
    """Banana alone, grasped top-down across it 5 cm along its length from its centre."""
    state = sim.reset_scene(0, ["011_banana"])
    f = object_footprint(sim, state.objects_in_tray[0].object_id)
    centre = np.asarray(f["centre"])[:2] + 0.05 * np.asarray(f["wide_axis"])
    z = max(float(f["centre"][2]) - 0.01, sim.settings.layout.tray_floor_top_z + 0.012)
    return sim.execute_plan(topdown_plan(sim, centre, z, f["narrow_axis"])).cause


def test_pad_torsional_friction_holds_a_long_object_gripped_off_centre(sim, tmp_path):
    """Point contacts without torsional friction let the banana pivot out between the pads;
    the pads' contact-patch friction (PhysicsSettings.pad_spinning_friction) holds it."""
    assert _banana_held_off_centre(sim) == "none"
    physics = PhysicsSettings(pad_spinning_friction=0.0)
    with RobotSim(SimSettings(physics=physics, cache_dir=tmp_path)) as point_contacts:
        assert _banana_held_off_centre(point_contacts) == "slipped_or_dropped"


def valid_plan(sim):
    brick = lone_brick(sim)
    return topdown_grasp_on(sim, brick.object_id)


def mutate(plan, field, index=None, value=None, replace=None):
    kwargs = {
        "pre_grasp_joints": plan.pre_grasp_joints,
        "grasp_joints": plan.grasp_joints,
        "lift_joints": plan.lift_joints,
        "gripper_width_m": plan.gripper_width_m,
    }
    if replace is not None:
        kwargs[field] = replace
    else:
        q = np.array(kwargs[field], dtype=np.float64)
        q[index] = value
        kwargs[field] = q
    return GraspPlan(**kwargs)


@pytest.mark.parametrize(
    ("change", "field"),
    [
        ({"field": "pre_grasp_joints", "replace": np.zeros(6)}, "plan.pre_grasp_joints"),
        ({"field": "grasp_joints", "replace": np.zeros((7, 1))}, "plan.grasp_joints"),
        ({"field": "lift_joints", "replace": ["a"] * 7}, "plan.lift_joints"),
        ({"field": "grasp_joints", "index": 2, "value": np.nan}, "plan.grasp_joints[2]"),
        ({"field": "pre_grasp_joints", "index": 3, "value": 3.0}, "plan.pre_grasp_joints[3]"),
        ({"field": "lift_joints", "index": 0, "value": -1.8}, "plan.lift_joints[0]"),
        ({"field": "lift_joints", "index": 6, "value": np.inf}, "plan.lift_joints[6]"),
        ({"field": "gripper_width_m", "replace": 0.09}, "plan.gripper_width_m"),
        ({"field": "gripper_width_m", "replace": 0.01}, "plan.gripper_width_m"),
    ],
)
def test_bad_plans_name_the_field_and_leave_the_scene_as_it_was(sim, change, field):
    plan = mutate(valid_plan(sim), **change)
    before = sim.state()
    with pytest.raises(InvalidArgumentError) as err:
        sim.execute_plan(plan)
    assert err.value.field == field
    after = sim.state()
    assert after.sim_time_s == before.sim_time_s
    np.testing.assert_array_equal(after.joint_positions, before.joint_positions)
    assert [o.object_id for o in after.objects_in_tray] == [0]
    np.testing.assert_array_equal(
        after.objects_in_tray[0].position, before.objects_in_tray[0].position
    )


def test_gripper_width_within_range_is_accepted(sim):
    plan = valid_plan(sim)
    f = object_footprint(sim, 0)
    narrow = GraspPlan(
        plan.pre_grasp_joints, plan.grasp_joints, plan.lift_joints, f["narrow"] + 0.012
    )
    outcome = sim.execute_plan(narrow)
    assert outcome.success, outcome


def test_planner_variants_benchmark_reports_every_variant(capsys):
    """benchmarks.planner_variants end to end on one small scene: detector, planner variants
    and one execution each, one JSON object out."""
    import json

    from benchmarks.planner_variants import main

    rc = main(
        [
            "--seeds",
            "0",
            "--objects",
            "077_rubiks_cube,061_foam_brick",
            "--variants",
            "default,fixed_pads",
            "--execute",
            "1",
            "--json",
        ]
    )
    assert rc == 0
    out = json.loads(capsys.readouterr().out.strip().splitlines()[-1])
    assert [r["variant"] for r in out["scenes"]] == ["default", "fixed_pads"]
    for row in out["scenes"]:
        assert row["grasps"] > 0 and row["plans"] > 0, row
        assert len(row["executed"]) == 1
    assert set(out["totals"]) == {"default", "fixed_pads"}
    assert main(["--variants", "nonsense"]) == 2
