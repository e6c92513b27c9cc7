"""The planner's fast collision paths against the exact tests they stand in for, on random poses.

Each fast path (gripper_sweep.GripperSweep, VoxelObstacles.hits, StaticObstacles, the
one-rank-at-a-time solution tests of solutions.first_clear_rows) must give exactly the answer
of the direct test: every sphere against every cube or box.
"""

from __future__ import annotations

import numpy as np
import pytest

from services.planner import gripper, solutions
from services.planner.clearance import approach_samples
from services.planner.collision import (
    ClosingRegions,
    StaticObstacles,
    VoxelObstacles,
    spheres_hit_boxes,
    spheres_hit_spheres,
)
from services.planner.params import PlannerParams
from services.planner.planning import default_planner
from services.planner.scenes import box_grasps, hand_rotation, tray_scene

Q_NOW = np.array([0.0, -0.55, 0.0, 0.75, 0.0, 1.26, 0.0])


@pytest.fixture(scope="module")
def planner():
    return default_planner()


@pytest.fixture(scope="module")
def clearance(planner):
    return planner.clearance


@pytest.fixture(scope="module")
def scene():
    return tray_scene(8000, 6, seed=3)


def random_rotations(rng: np.random.Generator, n: int) -> np.ndarray:
    q = rng.normal(size=(n, 4))
    q /= np.linalg.norm(q, axis=1, keepdims=True)
    x, y, z, w = q.T
    return np.stack(
        [
            np.stack([1 - 2 * (y * y + z * z), 2 * (x * y - z * w), 2 * (x * z + y * w)], -1),
            np.stack([2 * (x * y + z * w), 1 - 2 * (x * x + z * z), 2 * (y * z - x * w)], -1),
            np.stack([2 * (x * z - y * w), 2 * (y * z + x * w), 1 - 2 * (x * x + y * y)], -1),
        ],
        1,
    )


def random_tool_poses(rng, scene, n):
    """Tool poses around the cloud: half from the scene's grasps jittered, half uniformly
    random orientations with the fingers placed on random cloud points."""
    grasps = box_grasps(scene, n // 2, seed=int(rng.integers(1 << 30)))
    rot = gripper.tool_rotations(grasps.rotations)
    pos = gripper.tool_positions(grasps.positions, grasps.rotations, 0.03)
    pos = pos + rng.normal(0.0, 0.01, pos.shape)
    m = n - len(pos)
    r2 = random_rotations(rng, m)
    anchor = scene.points[rng.integers(0, len(scene.points), m)]
    p2 = anchor - 0.015 * r2[:, :, 2] + rng.normal(0.0, 0.02, (m, 3))
    return np.concatenate([rot, r2]), np.concatenate([pos, p2])


@pytest.mark.parametrize(("margin", "voxel_size"), [(0.0, 0.02), (0.004, 0.02), (0.0, 0.015)])
def test_gripper_sweep_matches_every_sphere_at_every_sample(clearance, scene, margin, voxel_size):
    rng = np.random.default_rng(int(margin * 1e4) + int(voxel_size * 1e3))
    params = PlannerParams(collision_margin=margin, voxel_size=voxel_size)
    obstacles = VoxelObstacles(scene.points, voxel_size)
    lo, hi, _ = clearance.scene_obstacles(params)
    region_lo, region_hi = gripper.closing_region(
        clearance.dims.open_gap, 0.5 * voxel_size, clearance.dims.palm_z
    )
    rot, pos = random_tool_poses(rng, scene, 400)
    args = (rot, pos, obstacles, region_lo, region_hi, lo, hi, params)
    fast = clearance.gripper_clear(*args)
    exact = clearance.gripper_clear_spheres(*args)
    assert np.array_equal(fast, exact), np.flatnonzero(fast != exact)
    # both answers occur, and so do the grid's undecided pairs
    assert 0.1 < fast.mean() < 0.9
    no_scene = clearance.gripper_clear(
        rot, pos, obstacles, region_lo, region_hi, lo[:0], hi[:0], params
    )
    assert np.array_equal(
        no_scene,
        clearance.gripper_clear_spheres(
            rot, pos, obstacles, region_lo, region_hi, lo[:0], hi[:0], params
        ),
    )


def test_gripper_sweep_on_poses_grazing_a_single_cube(clearance):
    """One voxel, gripper poses placed so that some sphere passes within a few mm of its cube:
    the grid's undecided band is exercised on every pose."""
    rng = np.random.default_rng(7)
    params = PlannerParams(voxel_size=0.02)
    point = np.array([[0.6, -0.3, 0.0]])
    obstacles = VoxelObstacles(point, 0.02)
    sweep = clearance.sweep(params)
    back = approach_samples(params)
    n = 600
    rot = random_rotations(rng, n)
    s = rng.integers(0, len(sweep.radii), n)
    t = rng.integers(0, len(back), n)
    # put sphere s at sample t at distance radius + h * u from the voxel, u in [0.8, 3]
    direction = rng.normal(size=(n, 3))
    direction /= np.linalg.norm(direction, axis=1, keepdims=True)
    gap = sweep.radii[s] + 0.01 * rng.uniform(0.8, 3.0, n)
    centre = obstacles.centres[0] + gap[:, None] * direction
    local = sweep.centres[s] - back[t][:, None] * np.array([0.0, 0.0, 1.0])
    pos = centre - np.einsum("gij,gj->gi", rot, local)
    lo = hi = np.zeros((0, 3))
    region = (np.full(3, 1.0), np.full(3, -1.0))  # empty: no voxel left out
    fast = clearance.gripper_clear(rot, pos, obstacles, *region, lo, hi, params)
    exact = clearance.gripper_clear_spheres(rot, pos, obstacles, *region, lo, hi, params)
    assert np.array_equal(fast, exact)
    assert 0.05 < fast.mean() < 0.95


def test_voxel_hits_match_the_brute_force_test(scene):
    rng = np.random.default_rng(1)
    obstacles = VoxelObstacles(scene.points, 0.02)
    n = 3000
    centres = scene.points[rng.integers(0, len(scene.points), n)] + rng.normal(0.0, 0.06, (n, 3))
    radii = rng.choice([0.009, 0.03, 0.066], n) * rng.uniform(0.5, 1.2, n)
    rot = random_rotations(rng, 20)
    regions = ClosingRegions(
        rot,
        scene.points[rng.integers(0, len(scene.points), 20)],
        -np.full(3, 0.03),
        np.full(3, 0.03),
    )
    grasp = rng.integers(-1, 20, n)
    fast = obstacles.hits(centres, radii, grasp, regions)
    slow = obstacles.hits_brute(centres, radii, grasp, regions)
    assert np.array_equal(fast, slow)
    assert 0.1 < fast.mean() < 0.9
    assert np.array_equal(obstacles.hits(centres, radii), obstacles.hits_brute(centres, radii))


def test_static_obstacles_match_the_direct_tests(clearance):
    rng = np.random.default_rng(2)
    body = clearance.body
    grid = StaticObstacles(body.box_lo, body.box_hi, body.sphere_centres, body.sphere_radii)
    n = 50_000
    centres = rng.uniform([-0.8, -0.8, -1.2], [0.8, 0.8, 1.2], (n, 3))
    # radii below the grid's padding take the clipped lookup, larger ones the bounded one
    for r_max in (0.12, 0.3):
        radii = rng.uniform(0.0, r_max, n)
        direct = spheres_hit_boxes(centres, radii, body.box_lo, body.box_hi) | spheres_hit_spheres(
            centres, radii, body.sphere_centres, body.sphere_radii
        )
        assert np.array_equal(grid.hits(centres, radii), direct)
        assert 0.1 < direct.mean() < 0.9
    # far outside the grid: clear
    far = centres[np.abs(centres).max(axis=1) > 0.5] * 3.0
    assert not grid.hits(far, rng.uniform(0.0, 0.12, len(far))).any()


def test_self_collision_blocks_match_every_sphere_pair(clearance):
    rng = np.random.default_rng(4)
    arm = clearance.arm
    q = rng.uniform(arm.lower, arm.upper, (5000, 7))
    rots, poss = clearance.frames(q)
    spheres = clearance.place_in(clearance.self_set, rots, poss)
    d = spheres[:, clearance.pair_i] - spheres[:, clearance.pair_j]
    direct = (np.einsum("cpi,cpi->cp", d, d) <= clearance.pair_reach2).any(axis=1)
    assert np.array_equal(clearance.self_hits(spheres, rots, poss), direct)
    assert direct.any() and not direct.all()


def test_solutions_tested_rank_by_rank_give_the_plans_of_testing_them_all(planner, scene):
    """solutions.first_clear_rows against following and testing every candidate row."""
    params = PlannerParams(max_solutions_per_grasp=3, max_follow_solutions=8)
    grasps = box_grasps(scene, 80, seed=5)
    rot = gripper.tool_rotations(grasps.rotations)
    pos = gripper.tool_positions(grasps.positions, grasps.rotations, params.pad_depth)
    ik = planner.ik(params.ik)
    q, owner, branch, flip = solutions.solutions_with_twins(planner.arm, ik, rot, pos)
    order = np.lexsort((np.linalg.norm(q - Q_NOW, axis=1), owner))
    q, owner, branch, flip = q[order], owner[order], branch[order], flip[order]
    first = np.searchsorted(owner, owner)
    keep = np.arange(len(owner)) - first < params.max_follow_solutions
    q, owner, branch, flip = q[keep], owner[keep], branch[keep], flip[keep]
    obstacles = VoxelObstacles(scene.points, params.voxel_size)
    clearance = planner.clearance
    _, _, scene_grid = clearance.scene_obstacles(params)
    region_lo, region_hi = gripper.closing_region(
        clearance.dims.open_gap, 0.01, clearance.dims.palm_z
    )
    regions = ClosingRegions(rot, pos, region_lo, region_hi)
    rows = np.arange(len(owner))
    configs, ik_ok, clear = solutions.first_clear_rows(
        clearance,
        ik,
        rot,
        pos,
        q,
        branch,
        flip,
        owner,
        rows,
        len(grasps),
        obstacles,
        regions,
        scene_grid,
        params,
    )
    # all rows followed and the first max_solutions_per_grasp that follow tested
    c_all, ok_all = solutions.follow(
        planner.arm, ik, solutions.flip_rot(rot[owner], flip), pos[owner], q, branch, params
    )
    test = ok_all & (solutions.rank_within(owner, ok_all) < params.max_solutions_per_grasp)
    clear_all = np.zeros(len(rows), bool)
    clear_all[test] = clearance.configs_clear(
        c_all[test], owner[test], obstacles, regions, scene_grid, params
    )

    def best(clear_rows):
        out = np.full(len(grasps), -1)
        good = np.flatnonzero(clear_rows)[::-1]
        out[owner[good]] = good
        return out

    b_fast, b_all = best(clear), best(clear_all)
    assert np.array_equal(b_fast, b_all)
    assert (b_all >= 0).sum() > 10
    chosen = b_fast[b_fast >= 0]
    assert np.allclose(configs[chosen], c_all[chosen])
    reached = np.zeros(len(grasps), bool)
    reached[owner[ik_ok]] = True
    reached_all = np.zeros(len(grasps), bool)
    reached_all[owner[ok_all]] = True
    assert np.array_equal(reached, reached_all)


def test_grid_refuses_a_margin_it_was_not_built_for(clearance):
    params = PlannerParams()
    sweep = clearance.sweep(params)
    obstacles = VoxelObstacles(np.zeros((1, 3)), 0.02)
    rot = hand_rotation(np.array([0.0, 0.0, -1.0]), np.array([0.0, 1.0, 0.0]))[None]
    with pytest.raises(ValueError):
        sweep.clear(
            obstacles,
            rot,
            np.zeros((1, 3)),
            np.zeros(3),
            np.zeros(3),
            0.05,
            np.zeros((0, 3)),
            np.zeros((0, 3)),
        )
