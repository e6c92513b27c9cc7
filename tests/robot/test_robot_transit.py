"""Transit paths (services/robot/transit.py): from home over the bin to pre-grasps over the
tray, the hand stays up (no joint-space arc dipping into the bin or the pile) and the path
ends on the goal's own joints."""

from __future__ import annotations

import itertools

import numpy as np
import pytest

from services.robot.settings import SimSettings
from services.robot.transit import lowering_transit_path, transit_path


@pytest.fixture(scope="module")
def sim(tmp_path_factory):
    from services.robot.sim import RobotSim

    with RobotSim(SimSettings(cache_dir=tmp_path_factory.mktemp("robot_cache"))) as s:
        yield s


def tilted_rotation(approach: np.ndarray) -> np.ndarray:
    a = approach / np.linalg.norm(approach)
    b = np.cross(a, [1.0, 0.0, 0.0])
    b /= np.linalg.norm(b)
    return np.stack([np.cross(b, a), b, a], axis=1)


# The pre-grasp of the planner's best plan on scene seed 2 (first attempt, passive): the
# joint-space arc from home to it dipped 16 cm, into the bin's wall (100 N, the arm stuck).
SEED2_PRE = np.array([-0.372, -0.558, 0.381, 2.133, -1.497, -0.305, -0.04])
# A pre-grasp planned on a passive scene (seed 2, 13 December) with the wrist near its
# singularity (right_w1 -0.23): pybullet's solver drifted 5-14 mm off the leg up from it and no
# path was found; the least-motion solver (Kinematics.refine) follows it.
NEAR_SINGULAR_PRE = np.array([0.065, -0.762, 0.417, 2.221, 1.138, -0.229, -0.501])


def top_down_pre_grasp(sim, xy):
    kin = sim.kinematics
    floor = sim.settings.layout.tray_floor_top_z
    rot = tilted_rotation(np.array([0.0, 0.0, -1.0]))
    q_grasp, err, _ = kin.inverse(np.array([*xy, floor + 0.04]), rot, sim.home)
    assert err < 0.005
    q_pre, err, _ = kin.inverse(np.array([*xy, floor + 0.14]), rot, q_grasp)
    assert err < 0.005
    return q_pre


@pytest.mark.parametrize(
    "case", ["seed2_plan", "near_singular_wrist", "top_down_centre", "top_down_corner"]
)
def test_transit_to_a_pre_grasp_stays_above_it_and_ends_on_its_joints(sim, case):
    kin = sim.kinematics
    floor = sim.settings.layout.tray_floor_top_z
    q_pre = {
        "seed2_plan": lambda: SEED2_PRE,
        "near_singular_wrist": lambda: NEAR_SINGULAR_PRE,
        "top_down_centre": lambda: top_down_pre_grasp(sim, (0.60, -0.35)),
        "top_down_corner": lambda: top_down_pre_grasp(sim, (0.70, -0.20)),
    }[case]()
    pre = kin.forward(q_pre)[0]
    transit_z = floor + sim.settings.control.transit_height
    path = transit_path(kin, sim.home, q_pre, transit_z)
    assert path is not None
    np.testing.assert_allclose(path[0], sim.home)
    np.testing.assert_allclose(path[-1], q_pre)
    lowest = min(pre[2], transit_z)
    for q0, q1 in itertools.pairwise(path):
        for s in np.linspace(0.0, 1.0, 5):
            assert kin.forward(q0 + s * (q1 - q0))[0][2] > lowest - 0.005
    if case == "seed2_plan":  # the joint-space arc it replaces goes below the bin's rim
        lay = sim.settings.layout
        rim = lay.tray_floor_top_z + lay.bin_wall_height
        arc = np.array(
            [kin.forward(sim.home + s * (q_pre - sim.home))[0] for s in np.linspace(0, 1, 41)]
        )
        over_bin = np.abs(arc[:, 1] - lay.bin_center_xy[1]) < lay.bin_size_xy[1] / 2
        assert (arc[over_bin, 2] < rim - 0.02).any()


def test_refine_reaches_a_nearby_pose_with_little_joint_motion(sim):
    kin = sim.kinematics
    rng = np.random.default_rng(3)
    for _ in range(5):
        q0 = NEAR_SINGULAR_PRE + rng.uniform(-0.2, 0.2, 7)
        p, r = kin.forward(q0)
        target = p + rng.uniform(-0.03, 0.03, 3)
        q, err, ang = kin.refine(target, r, q0)
        assert err < 2e-4 and ang < 2e-3
        np.testing.assert_allclose(kin.forward(q)[0], target, atol=2e-4)
        assert np.all(q >= sim.controller.robot.limits.lower - 1e-9)


# The pre-grasp of the best plan on active scene 1006 (13 December): the hand tilted back
# toward the robot (approach +x, 45 degrees); on the way up its elbow (right_e1) meets its
# 2.62 rad limit below the 0.23 m transit height, and the joint-space fallback hit the bin.
ELBOW_LIMITED_PRE = np.array([-0.196, -0.294, 0.311, 2.492, -0.283, -1.194, -1.112])


def test_a_lower_across_leg_is_tried_before_the_joint_space_fallback(sim):
    floor = sim.settings.layout.tray_floor_top_z
    control = sim.settings.control
    transit_z = floor + control.transit_height
    assert transit_path(sim.kinematics, sim.home, ELBOW_LIMITED_PRE, transit_z) is None
    sim.reset_scene(1006)
    ctl = sim.controller
    before = ctl.transit_fallbacks
    ctl.transit(ELBOW_LIMITED_PRE, transit_z)
    assert ctl.transit_fallbacks == before  # a crane path was found, lower down
    assert np.allclose(sim.world.robot.arm_positions(), ELBOW_LIMITED_PRE, atol=0.01)
    # the path it took: its across leg over the bin's rim with room to spare
    lay = sim.settings.layout
    rim = lay.table_top_z + lay.bin_wall_height
    path = lowering_transit_path(
        sim.kinematics, sim.home, ELBOW_LIMITED_PRE, transit_z, control.transit_lower_by
    )
    heights = [sim.kinematics.forward(q)[0][2] for q in path]
    pre_z = sim.kinematics.forward(ELBOW_LIMITED_PRE)[0][2]
    assert min(heights) >= pre_z - 0.002
    assert transit_z - max(control.transit_lower_by) - rim >= 0.05


# The pre-grasp of the best plan on active scene 1025 (14 December), over the tray's far side:
# the arm reaches out and its shoulder (right_s1, 50 N m) carries most of its 20 kg.
FAR_SIDE_PRE = np.array([0.72, -0.28, 0.23, 0.76, -0.32, 1.51, -0.36])


def _largest_tracking_error(sim, q_goal, compensate: bool) -> float:
    """Farthest the hand gets from where the commanded joints put it, on the transit from
    home to ``q_goal`` in an empty tray (m)."""
    sim.reset_scene(0, object_names=[])
    ctl = sim.controller  # a new one with every scene
    assert ctl.gravity == pytest.approx(sim.settings.physics.gravity_mps2)
    if not compensate:
        ctl.gravity = 0.0
    robot = sim.world.robot
    errors = []

    def monitor():
        actual = robot.link_pose(robot.gripper_link)[0]
        errors.append(float(np.linalg.norm(actual - sim.kinematics.forward(ctl.target)[0])))

    transit_z = sim.settings.layout.tray_floor_top_z + sim.settings.control.transit_height
    ctl.transit(q_goal, transit_z, monitor=monitor)
    return max(errors)


def test_the_hand_follows_its_path_out_over_the_far_side_with_gravity_compensated(sim):
    assert _largest_tracking_error(sim, FAR_SIDE_PRE, compensate=True) < 0.01
    # Without compensation the shoulder saturates and the hand sags far below its path
    # (measured: 3.7 mm with it, 19 cm without, where the fingers hit a banana on the way down).
    assert _largest_tracking_error(sim, FAR_SIDE_PRE, compensate=False) > 0.05


def test_a_path_is_cut_into_legs_where_it_turns():
    from services.robot.controller import _legs

    up = [[0.0, 0.0, z] for z in (0.0, 0.01, 0.02)]
    across = [[x, 0.0, 0.02] for x in (0.01, 0.02, 0.03, 0.03 + 1e-6)]  # a tiny last step
    down = [[0.03 + 0.01 * s, 0.0, 0.02 - 0.01 * s] for s in (1, 2)]  # a 45-degree turn
    tips = np.array(up + across + down)
    legs = _legs(tips, 30.0)
    assert [(leg.start, leg.stop) for leg in legs] == [(0, 3), (2, 7), (6, 9)]
    assert [(leg.start, leg.stop) for leg in _legs(tips, 50.0)] == [(0, 3), (2, 9)]
    assert _legs(tips[:1], 30.0) == []


def test_the_hand_carries_its_load_gently_from_the_lift_to_the_bin(sim):
    # Clamps held after the lift were shaken out where the transit turned from its up leg
    # into the across leg (one smoothstep over the whole path kept its speed through the
    # turn; legs timed by speed alone made the 2 cm up leg a 3.4 g jolt). Each leg now
    # starts and ends at rest, under max_accel.
    sim.reset_scene(0, object_names=[])
    ctl = sim.controller
    robot = sim.world.robot
    kin = sim.kinematics
    floor = sim.settings.layout.tray_floor_top_z
    control = sim.settings.control
    rot = tilted_rotation(np.array([0.0, 0.0, -1.0]))
    q_lift, err, _ = kin.inverse(np.array([0.61, -0.31, floor + 0.21]), rot, sim.home)
    assert err < 0.005
    ctl.move(q_lift)
    path = []
    ctl.transit(
        sim.home,
        floor + control.transit_height,
        monitor=lambda: path.append(robot.link_pose(robot.gripper_link)[0]),
    )
    p = np.array(path)
    accel = np.linalg.norm(np.diff(p, 2, axis=0), axis=1) / ctl.dt**2
    lay = sim.settings.layout
    over_tray = p[1:-1, 1] > lay.tray_center_xy[1] - lay.tray_size_xy[1] / 2
    # Measured: 1.9 m/s^2 at most over the tray (43 before), 5-6 only in the last steps over
    # the bin, where the arm changes over to home's joints.
    assert accel[over_tray].max() < 1.1 * control.max_accel
    assert np.percentile(accel, 95) < 1.1 * control.max_accel
    speed = np.linalg.norm(np.diff(p, axis=0), axis=1) / ctl.dt
    assert speed.max() < 1.05 * control.transit_speed
