"""plan_grasps on synthetic scenes whose right answers are known."""

from __future__ import annotations

import numpy as np
import pytest

from graspd.schema.errors import InvalidArgumentError
from services.planner.averaging import averaged_positions
from services.planner.inputs import GraspBatch
from services.planner.params import PlannerParams, SceneParams, UtilityWeights
from services.planner.planning import plan_grasps
from services.planner.scenes import box_grasps, hand_rotation, tray_scene
from services.planner.utility import UtilityTerms

Q_NOW = np.array([0.0, -0.55, 0.0, 0.75, 0.0, 1.26, 0.0])
DOWN = np.array([0.0, 0.0, -1.0])


def top_down(centre, width=0.05, binormal=(0.0, 1.0, 0.0), pad_depth=0.03) -> GraspBatch:
    rot = hand_rotation(DOWN, np.array(binormal))
    pos = np.asarray(centre, float) - pad_depth * rot[:, 0]
    return GraspBatch(pos[None], rot[None], np.array([width]))


def block(centre, size, step=0.01) -> np.ndarray:
    axes = [np.arange(-s / 2, s / 2 + 1e-9, step) for s in size]
    g = np.stack(np.meshgrid(*axes, indexing="ij"), -1).reshape(-1, 3)
    return g + np.asarray(centre)


def test_a_free_top_down_grasp_is_planned():
    grasps = top_down([0.6, -0.35, -0.15])
    result = plan_grasps(grasps, np.zeros((0, 3)), Q_NOW)
    assert len(result.plans) == 1, result.pruned
    plan = result.plans[0]
    for q in (plan.pregrasp, plan.grasp, plan.lift):
        assert q.shape == (7,)
    assert plan.terms["approach_angle"] == pytest.approx(0.0, abs=1e-9)
    # the pre-grasp is above the grasp, the lift higher still
    from services.planner.kinematics import tool_pose
    from services.planner.robot_model import right_arm

    _, p = tool_pose(right_arm(), np.stack([plan.pregrasp, plan.grasp, plan.lift]))
    assert p[0, 2] == pytest.approx(p[1, 2] + 0.10, abs=1e-3)
    assert p[2, 2] == pytest.approx(p[1, 2] + 0.15, abs=1e-3)
    assert np.allclose(p[1], plan.tool_position, atol=1e-3)


def test_a_grasp_inside_an_obstacle_is_pruned_for_collision():
    centre = [0.6, -0.35, -0.15]
    grasps = top_down(centre)
    cloud = block(centre, (0.2, 0.2, 0.3))
    result = plan_grasps(grasps, cloud, Q_NOW)
    assert result.plans == []
    assert result.pruned["collision"] == 1


def test_the_object_between_the_fingers_does_not_collide():
    centre = np.array([0.6, -0.35, -0.15])
    # a box 9 cm along x, 6 cm along y and 8 cm tall, its top 1.5 cm above the pads' centre
    cloud = block(centre - [0.0, 0.0, 0.025], (0.09, 0.06, 0.08), step=0.005)
    across_y = top_down(centre, width=0.06, binormal=(0.0, 1.0, 0.0))
    result = plan_grasps(across_y, cloud, Q_NOW)
    assert len(result.plans) == 1, result.pruned
    # closing across its 9 cm side instead, the pads land on the box
    across_x = top_down(centre, width=0.06, binormal=(1.0, 0.0, 0.0))
    assert plan_grasps(across_x, cloud, Q_NOW).pruned["collision"] == 1


def test_the_tray_floor_prunes_a_grasp_too_low():
    floor_z = -0.24
    grasps = top_down([0.6, -0.35, floor_z + 0.01])  # pad centres 1 cm above the floor
    assert plan_grasps(grasps, np.zeros((0, 3)), Q_NOW).pruned["collision"] == 1


def test_width_filter():
    rot = hand_rotation(DOWN, np.array([0.0, 1.0, 0.0]))
    pos = np.array([[0.6, -0.35, -0.12]] * 4)
    widths = np.array([0.02, 0.05, 0.071, 0.03])
    result = plan_grasps(
        GraspBatch(pos, np.repeat(rot[None], 4, 0), widths), np.zeros((0, 3)), Q_NOW
    )
    assert result.pruned["width"] == 2
    assert sorted(p.grasp_index for p in result.plans) == [1, 3]
    wide = PlannerParams(max_width=0.08)
    assert (
        plan_grasps(
            GraspBatch(pos, np.repeat(rot[None], 4, 0), widths), np.zeros((0, 3)), Q_NOW, wide
        ).pruned["width"]
        == 1
    )


def test_joint_limit_margin():
    grasps = top_down([0.6, -0.35, -0.15])
    assert plan_grasps(grasps, np.zeros((0, 3)), Q_NOW).plans
    # right_e1's range is 2.668 rad: no configuration keeps 1.4 rad from both of its limits
    result = plan_grasps(grasps, np.zeros((0, 3)), Q_NOW, PlannerParams(joint_limit_margin=1.4))
    assert result.plans == [] and result.pruned["joint_limits"] == 1
    # every returned configuration keeps the margin
    margin = 0.2
    from services.planner.robot_model import right_arm

    arm = right_arm()
    for p in plan_grasps(
        grasps, np.zeros((0, 3)), Q_NOW, PlannerParams(joint_limit_margin=margin)
    ).plans:
        assert arm.within_limits(np.stack([p.pregrasp, p.grasp, p.lift]), margin - 1e-9).all()


def test_the_margin_holds_at_the_pre_grasp_and_lift_too():
    # A tilted grasp low in the tray, found by search: its grasp configuration keeps 0.26 rad
    # from right_e1's upper limit, but on the same branch the pre-grasp and the lift bend the
    # elbow to within 0.05 rad of it (0.0 and 0.05), and the robot's transit cannot rise from
    # such a pre-grasp. Every configuration of a plan keeps the margin.
    rot = hand_rotation(np.array([0.5371, -0.252, -0.805]), np.array([-0.0289, -0.9592, 0.2811]))
    grasps = GraspBatch(np.array([[0.5703, -0.3591, -0.0932]]), rot[None], np.array([0.05]))
    from services.planner.robot_model import right_arm

    arm = right_arm()
    margin = 0.05
    result = plan_grasps(grasps, np.zeros((0, 3)), Q_NOW, PlannerParams(joint_limit_margin=margin))
    assert sum(result.pruned.values()) + len(result.plans) == 1
    for p in result.plans:
        assert arm.within_limits(np.stack([p.pregrasp, p.grasp, p.lift]), margin - 1e-9).all()


def test_unreachable_grasp_is_no_ik():
    result = plan_grasps(top_down([2.5, 0.0, 0.0]), np.zeros((0, 3)), Q_NOW)
    assert result.pruned["no_ik"] == 1


def test_top_down_ranks_above_side_when_other_terms_are_equal():
    w = UtilityWeights()
    terms = UtilityTerms(
        height=np.array([0.0, 0.0]),
        width=np.array([0.05, 0.05]),
        approach_angle=np.array([0.0, np.pi / 2]),
        cspace_distance=np.array([1.0, 1.0]),
    )
    u = terms.utility(w)
    assert u[0] > u[1]
    # through the planner: a top-down and a 40-degree tilted grasp at the same point, with
    # the c-space term switched off so only the approach angle differs
    centre = np.array([0.6, -0.35, -0.12])
    tilt = np.deg2rad(40.0)
    tilted = hand_rotation(np.array([np.sin(tilt), 0.0, -np.cos(tilt)]), np.array([0.0, 1.0, 0.0]))
    down = hand_rotation(DOWN, np.array([0.0, 1.0, 0.0]))
    rots = np.stack([tilted, down])
    pos = centre - 0.03 * rots[:, :, 0]
    params = PlannerParams(utility=UtilityWeights(cspace=0.0), average=False)
    result = plan_grasps(
        GraspBatch(pos, rots, np.array([0.05, 0.05])), np.zeros((0, 3)), Q_NOW, params
    )
    assert [p.grasp_index for p in result.plans] == [1, 0]
    assert result.plans[0].terms["height"] == pytest.approx(result.plans[1].terms["height"])


def test_higher_grasps_rank_first():
    rot = hand_rotation(DOWN, np.array([0.0, 1.0, 0.0]))
    pos = np.array([[0.6, -0.35, -0.15], [0.6, -0.30, -0.05]]) - 0.03 * rot[:, 0]
    params = PlannerParams(utility=UtilityWeights(cspace=0.0), average=False)
    result = plan_grasps(
        GraspBatch(pos, np.stack([rot, rot]), np.array([0.05, 0.05])),
        np.zeros((0, 3)),
        Q_NOW,
        params,
    )
    assert [p.grasp_index for p in result.plans] == [1, 0]


def test_the_score_term_ranks_a_lower_but_surer_grasp_first():
    # 2 cm lower (0.2 of utility at the default height weight) but scored 0.9 against 0.55
    rot = hand_rotation(DOWN, np.array([0.0, 1.0, 0.0]))
    pos = np.array([[0.6, -0.35, -0.12], [0.6, -0.30, -0.14]]) - 0.03 * rot[:, 0]
    grasps = GraspBatch(
        pos, np.stack([rot, rot]), np.array([0.05, 0.05]), scores=np.array([0.55, 0.9])
    )
    by_height = PlannerParams(utility=UtilityWeights(cspace=0.0, score=0.0), average=False)
    by_score = PlannerParams(utility=UtilityWeights(cspace=0.0, score=2.0), average=False)
    first = [plan_grasps(grasps, np.zeros((0, 3)), Q_NOW, p).plans for p in (by_height, by_score)]
    assert [p.grasp_index for p in first[0]] == [0, 1]
    assert [p.grasp_index for p in first[1]] == [1, 0]
    assert first[1][0].terms["score"] == pytest.approx(0.9)
    assert first[1][0].utility - first[0][0].utility == pytest.approx(2.0 * 0.9 - 0.2, abs=0.02)
    # a batch without scores: the term is 0 for every grasp
    plain = GraspBatch(pos, np.stack([rot, rot]), np.array([0.05, 0.05]))
    assert [
        p.terms["score"] for p in plan_grasps(plain, np.zeros((0, 3)), Q_NOW, by_score).plans
    ] == [0.0, 0.0]


def test_averaging_on_a_synthetic_cluster():
    rng = np.random.default_rng(0)
    rot = hand_rotation(DOWN, np.array([0.0, 1.0, 0.0]))
    centre = np.array([0.6, -0.35, -0.12])
    cluster = centre + rng.normal(0.0, 0.003, (6, 3))
    far = centre + np.array([0.1, 0.0, 0.0])
    turned = hand_rotation(np.array([np.sin(0.8), 0.0, -np.cos(0.8)]), np.array([0.0, 1.0, 0.0]))
    positions = np.vstack([cluster, far, centre])
    rotations = np.stack([rot] * 7 + [turned])
    mean, count = averaged_positions(positions, rotations, 0.02, np.deg2rad(20.0))
    assert np.allclose(mean[:6], cluster.mean(axis=0))
    assert count[:6].tolist() == [6] * 6
    assert np.allclose(mean[6], far) and count[6] == 1  # too far
    assert np.allclose(mean[7], centre) and count[7] == 1  # too different an approach
    # through the planner
    grasps = GraspBatch(positions[:7], rotations[:7], np.full(7, 0.05))
    result = plan_grasps(grasps, np.zeros((0, 3)), Q_NOW)
    clustered = [p for p in result.plans if p.grasp_index < 6]
    assert len(clustered) == 6
    for p in clustered:
        assert p.averaged and p.neighbours == 6
        assert np.allclose(p.position, cluster.mean(axis=0))


def test_synthetic_tray_scene_plans_and_counts_add_up():
    scene = tray_scene(5000, 6, seed=0)
    grasps = box_grasps(scene, 60, seed=1)
    result = plan_grasps(grasps, scene.points, Q_NOW)
    assert sum(result.pruned.values()) + len(result.plans) == len(grasps)
    assert len(result.plans) > 0
    utilities = [p.utility for p in result.plans]
    assert utilities == sorted(utilities, reverse=True)
    again = plan_grasps(grasps, scene.points, Q_NOW)
    assert [p.grasp_index for p in again.plans] == [p.grasp_index for p in result.plans]


def test_empty_grasp_list_is_an_empty_plan():
    result = plan_grasps(GraspBatch.empty(), np.zeros((10, 3)), Q_NOW)
    assert result.plans == [] and result.num_grasps == 0


def quats(*qs):
    return np.array(qs, dtype=float)


@pytest.mark.parametrize(
    ("quaternions", "field"),
    [
        (quats([0, 0, 0, 1], [0, 0, 0, 2]), "grasps[1].orientation"),
        (quats([0, 0, 0, 1], [0, 0, 0, 1], [np.nan, 0, 0, 1]), "grasps[2].orientation"),
        (quats([0, 0, 0, 0.5]), "grasps[0].orientation"),
    ],
)
def test_bad_quaternions_name_the_grasp(quaternions, field):
    n = len(quaternions)
    with pytest.raises(InvalidArgumentError) as err:
        GraspBatch.from_quaternions(np.zeros((n, 3)), quaternions, np.full(n, 0.05))
    assert err.value.field == field


def test_bad_rotation_matrix_names_the_grasp():
    rot = np.stack([np.eye(3), np.eye(3) * 2.0])
    with pytest.raises(InvalidArgumentError) as err:
        plan_grasps(GraspBatch(np.zeros((2, 3)), rot, np.full(2, 0.05)), np.zeros((0, 3)), Q_NOW)
    assert err.value.field == "grasps[1].orientation"


@pytest.mark.parametrize(
    "joint_state",
    [
        np.zeros(6),
        np.zeros(8),
        np.array([0, 0, 0, 0, 0, 0, np.nan]),
        np.array([0, 0, 0, 3.0, 0, 0, 0]),
    ],
)
def test_bad_joint_state(joint_state):
    with pytest.raises(InvalidArgumentError) as err:
        plan_grasps(top_down([0.6, -0.35, -0.15]), np.zeros((0, 3)), joint_state)
    assert err.value.field == "joint_state"


def test_bad_cloud():
    with pytest.raises(InvalidArgumentError) as err:
        plan_grasps(top_down([0.6, -0.35, -0.15]), np.full((3, 3), np.nan), Q_NOW)
    assert err.value.field == "cloud_points"


def test_pads_fit_an_object_near_the_fingertips():
    """GPD's hand stopped high above a short box (its top 4.6 cm past the hand base): the pads
    move down to GPD's fingertips instead of closing on the box's top edge."""
    from scipy.spatial import cKDTree

    from services.planner import gripper

    base = np.array([0.6, -0.35, -0.10])
    grasps = top_down(base + np.array([0.0, 0.0, -0.03]), width=0.05)  # hand base at ``base``
    assert np.allclose(grasps.positions[0], base)
    box = block(base + np.array([0.0, 0.0, -0.046 - 0.02]), (0.05, 0.05, 0.04), step=0.004)
    rot = grasps.rotations
    depth = gripper.fitted_pad_depths(
        grasps.positions, rot, box, cKDTree(box), 0.035, 0.03, gripper.DEEPEST_PAD_DEPTH
    )
    assert depth[0] == pytest.approx(gripper.DEEPEST_PAD_DEPTH)
    # a tall box filling the whole region keeps the pads in its middle
    tall = block(base + np.array([0.0, 0.0, -0.06]), (0.05, 0.05, 0.12), step=0.004)
    tree = cKDTree(tall)
    depth = gripper.fitted_pad_depths(grasps.positions, rot, tall, tree, 0.035, 0.03, 0.0415)
    assert depth[0] == pytest.approx(0.03, abs=0.003)
    # points beside the pads (outside the gap) or none at all: the default depth
    beside = box + np.array([0.0, 0.08, 0.0])
    for cloud in (beside, np.zeros((0, 3))):
        tree = cKDTree(cloud) if len(cloud) else None
        depth = gripper.fitted_pad_depths(grasps.positions, rot, cloud, tree, 0.035, 0.03, 0.0415)
        assert depth[0] == pytest.approx(0.03)

    fitted = plan_grasps(grasps, box, Q_NOW)
    fixed = plan_grasps(grasps, box, Q_NOW, PlannerParams(fit_pads=False))
    assert len(fitted.plans) == 1 and len(fixed.plans) == 1, (fitted.pruned, fixed.pruned)
    p_fit, p_fixed = fitted.plans[0], fixed.plans[0]
    assert p_fit.pad_depth == pytest.approx(gripper.DEEPEST_PAD_DEPTH)
    assert p_fixed.pad_depth == pytest.approx(0.03)
    # the tool goes 1.15 cm further down; the reported hand base is the one GPD gave
    assert p_fixed.tool_position[2] - p_fit.tool_position[2] == pytest.approx(0.0115, abs=1e-6)
    assert np.allclose(p_fit.position, base) and np.allclose(p_fixed.position, base)


def test_fitted_pads_that_would_hit_the_floor_fall_back_to_the_default_depth():
    from scipy.spatial import cKDTree

    from services.planner import gripper

    floor_z = -0.24
    # default pads' tips 7.5 mm above the floor, fitted ones (GPD's fingertips) 2 mm below it
    base = np.array([0.6, -0.35, floor_z + 0.058])
    grasps = top_down(base + np.array([0.0, 0.0, -0.03]), width=0.05)
    # 2 cm tall: its points more than 1 cm above the floor are obstacles (the rest is "floor")
    flat = block([0.6, -0.35, floor_z + 0.01], (0.05, 0.05, 0.02), step=0.0025)
    above = flat[flat[:, 2] > floor_z + 0.01]
    fitted = gripper.fitted_pad_depths(
        grasps.positions, grasps.rotations, above, cKDTree(above), 0.035, 0.03, 0.0415
    )
    assert fitted[0] == pytest.approx(gripper.DEEPEST_PAD_DEPTH)  # the fit wants the fingertips
    result = plan_grasps(grasps, flat, Q_NOW)
    assert len(result.plans) == 1, result.pruned
    assert result.plans[0].pad_depth == pytest.approx(0.03)
    assert sum(result.pruned.values()) == 0
    # the fitted depth alone is pruned, and counted once
    down = np.array([0.0, 0.0, -0.0115])
    lowered = GraspBatch(grasps.positions + down, grasps.rotations, grasps.widths)
    alone = plan_grasps(lowered, flat, Q_NOW, PlannerParams(fit_pads=False))
    assert alone.plans == [] and alone.pruned["collision"] == 1
    # 4.5 mm higher, the middle depth (half-way to the fingertips) clears the floor
    higher = GraspBatch(grasps.positions - down * 0.0045 / 0.0115, grasps.rotations, grasps.widths)
    middle = plan_grasps(higher, flat, Q_NOW)
    assert len(middle.plans) == 1, middle.pruned
    half_way = 0.5 * (0.03 + gripper.DEEPEST_PAD_DEPTH)
    assert middle.plans[0].pad_depth == pytest.approx(half_way, abs=1e-6)
    two = plan_grasps(higher, flat, Q_NOW, PlannerParams(pad_depth_steps=2))
    assert two.plans[0].pad_depth == pytest.approx(0.03)


def test_the_tray_floors_own_points_are_not_obstacles():
    """A 2.5 cm block on the tray floor, the floor's points captured around it: the 2 cm cubes
    of those points would reach 1 cm above the floor, into the pads' tips; the floor is a box
    of the scene already, so its points are dropped."""
    floor_z = -0.24
    centre = np.array([0.6, -0.35, floor_z + 0.0125])
    grasps = top_down(centre + np.array([0.0, 0.0, 0.016]), width=0.04)  # pad tips 1 cm up
    block_pts = block(centre, (0.03, 0.03, 0.025), step=0.004)
    xy = np.stack(np.meshgrid(np.arange(0.50, 0.70, 0.004), np.arange(-0.45, -0.25, 0.004)), -1)
    # 2 mm up: a depth sensor's noise
    floor = np.concatenate([xy.reshape(-1, 2), np.full((xy.size // 2, 1), floor_z + 0.002)], 1)
    floor = floor[np.abs(floor[:, :2] - centre[:2]).max(axis=1) > 0.015]  # under the block
    cloud = np.concatenate([block_pts, floor])
    params = PlannerParams(voxel_size=0.02, fit_pads=False)
    assert len(plan_grasps(grasps, cloud, Q_NOW, params).plans) == 1
    # (the taper check off: the kept floor points past the pads' ends would prune it for width)
    kept = PlannerParams(
        voxel_size=0.02,
        fit_pads=False,
        check_taper=False,
        scene=SceneParams(surface_points_band=0.0),
    )
    assert plan_grasps(grasps, cloud, Q_NOW, kept).pruned["collision"] == 1


def test_pads_that_would_close_on_a_sliver_are_pruned_for_width():
    """GPD's width spans its whole closing region; the pads touch only their own footprint. A
    5 cm cap near the hand base over a 1.4 cm plate where the pads are (a clamp's jaw over its
    handle): GPD's 5 cm is within 3-7 cm, the pads' 1.4 cm is not."""
    from scipy.spatial import cKDTree

    from services.planner import gripper

    centre = np.array([0.6, -0.35, -0.15])
    plate = block(centre, (0.03, 0.014, 0.03), step=0.002)
    cap = block(centre + np.array([0.0, 0.0, 0.025]), (0.03, 0.05, 0.006), step=0.002)
    cloud = np.concatenate([plate, cap])
    grasps = top_down(centre, width=0.05)
    spans = gripper.pad_spans(
        grasps.positions, grasps.rotations, np.array([0.03]), cloud, cKDTree(cloud), 0.035
    )
    assert spans[0] == pytest.approx(0.014, abs=1e-6)
    result = plan_grasps(grasps, cloud, Q_NOW)
    assert result.plans == [] and result.pruned["width"] == 1
    unchecked = plan_grasps(grasps, cloud, Q_NOW, PlannerParams(check_pad_width=False))
    assert len(unchecked.plans) == 1, unchecked.pruned
    # a 4 cm block where the pads are is planned with the check on
    solid = block(centre, (0.03, 0.04, 0.03), step=0.002)
    assert len(plan_grasps(grasps, solid, Q_NOW).plans) == 1


def test_fingers_closing_onto_the_tray_wall_are_a_collision():
    """A grasp beside the tray's +x wall, 2.5 cm from it, the wall's top 1 cm above the pads:
    the open +x finger reaches past the wall and clears it by 5 mm; closing to 3 cm it would
    sweep through the wall, so the grasp is a collision. Wide enough, it stops short."""
    scene = SceneParams()
    half = 0.5 * scene.tray_wall_thickness
    wall_x = scene.tray_centre_xy[0] + 0.5 * scene.tray_size_xy[0] - half
    wall_top = scene.table_top_z + scene.tray_wall_height
    centre = [wall_x - 0.025, scene.tray_centre_xy[1], wall_top - 0.01]
    across = (1.0, 0.0, 0.0)
    fixed = PlannerParams(fit_pads=False)
    narrow = top_down(centre, width=0.03, binormal=across)
    closing = plan_grasps(narrow, np.zeros((0, 3)), Q_NOW, fixed)
    assert closing.plans == [] and closing.pruned["collision"] == 1
    open_only = PlannerParams(fit_pads=False, check_closing=False)
    assert len(plan_grasps(narrow, np.zeros((0, 3)), Q_NOW, open_only).plans) == 1
    # 6.6 cm wide: the +x pad stops 3.3 cm out, beyond the wall's face (2 mm clear)
    wide = top_down(centre, width=0.066, binormal=across)
    assert len(plan_grasps(wide, np.zeros((0, 3)), Q_NOW, fixed).plans) == 1


def sphere_cloud(centre, radius, lowest=-0.5, count=4000) -> np.ndarray:
    """Points on a sphere's surface (Fibonacci lattice), those above ``lowest`` x radius from
    its centre: what sensors looking down at a ball in a pile see of it."""
    i = np.arange(count) + 0.5
    z = 1.0 - 2.0 * i / count
    phi = np.pi * (1.0 + 5**0.5) * i
    r = np.sqrt(1.0 - z**2)
    unit = np.stack([r * np.cos(phi), r * np.sin(phi), z], axis=1)
    return np.asarray(centre) + radius * unit[z >= lowest]


def test_pads_ending_above_a_balls_widest_section_are_pruned_for_width():
    """A 5.7 cm ball (the racquetball of passive scene 1003), GPD's hand base 6.3 cm above its
    centre: pads 3 cm deep end 1.45 cm above the centre, on the cap, which is 8 mm wider below
    them; pads moved down to GPD's fingertips close on the equator."""
    from scipy.spatial import cKDTree

    from services.planner import gripper

    centre = np.array([0.6, -0.35, -0.15])
    r = 0.0285
    cloud = sphere_cloud(centre, r)
    grasps = top_down(centre + np.array([0.0, 0.0, 0.063 - 0.03]), width=2 * r)
    tree = cKDTree(cloud)
    depths = np.array([0.03, gripper.DEEPEST_PAD_DEPTH])
    taper = gripper.taper_past_pads(
        np.repeat(grasps.positions, 2, 0),
        np.repeat(grasps.rotations, 2, 0),
        depths,
        cloud,
        tree,
        0.035,
    )
    expected = 2 * r - 2 * np.sqrt(r**2 - (0.063 - 0.03 - 0.0185) ** 2)  # 8.0 mm
    assert taper[0] == pytest.approx(expected, abs=0.001)
    assert taper[1] == 0.0  # nothing lies past pads that end at GPD's fingertips
    # a box is as wide past the pads as within them
    box = block(centre, (0.03, 0.05, 0.06), step=0.002)
    flat = gripper.taper_past_pads(
        grasps.positions, grasps.rotations, depths[:1], box, cKDTree(box), 0.035
    )
    assert flat[0] == pytest.approx(0.0, abs=1e-9)

    fixed = PlannerParams(fit_pads=False)
    pruned = plan_grasps(grasps, cloud, Q_NOW, fixed)
    assert pruned.plans == [] and pruned.pruned["width"] == 1
    assert (
        len(
            plan_grasps(
                grasps, cloud, Q_NOW, PlannerParams(fit_pads=False, check_taper=False)
            ).plans
        )
        == 1
    )
    fitted = plan_grasps(grasps, cloud, Q_NOW).plans
    assert len(fitted) == 1 and fitted[0].pad_depth > 0.04
