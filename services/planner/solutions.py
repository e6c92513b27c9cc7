"""A batch of tool poses' IK solutions, followed along the approach and tested for clearance.

Rows: every IK solution of a pose on the free-joint grid plus its twin with right_w2 turned by
pi (the gripper's half-turn symmetry: the same grasp), each row owned by its pose. follow
solves each row's pre-grasp ... grasp samples and its lift on the row's own free value and
branch; first_clear_rows follows and tests a pose's rows in distance order until it has its
first clear one (the planner's step 4, planning.py).
"""

from __future__ import annotations

import numpy as np

from services.planner import gripper
from services.planner.clearance import Clearance
from services.planner.ik import ArmIk
from services.planner.params import PlannerParams
from services.planner.robot_model import ArmModel


def solutions_with_twins(
    arm: ArmModel, ik: ArmIk, rot: np.ndarray, pos: np.ndarray
) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """Every IK solution of the tool poses plus its twin with right_w2 turned by pi (the
    gripper's half-turn symmetry) where that is within limits: (q (R, 7), owner (R,) pose
    index, branch (R,), flip (R,) True for a twin), the twins after all the solutions."""
    sol = ik.solve(rot, pos)
    q, owner, branch = sol.q, sol.pose_index, sol.branch.astype(np.int64)
    flipped = q.copy()
    flipped[:, 6] -= np.pi * np.sign(flipped[:, 6] + 1e-12)
    twin = arm.within_limits(flipped)
    q = np.concatenate([q, flipped[twin]])
    owner = np.concatenate([owner, owner[twin]])
    branch = np.concatenate([branch, branch[twin]])
    flip = np.concatenate([np.zeros(len(sol), bool), np.ones(int(twin.sum()), bool)])
    return q, owner, branch, flip


def follow(arm: ArmModel, ik: ArmIk, rot, pos, q_grasp, branch, params: PlannerParams):
    """Pre-grasp ... grasp samples and the lift on each row's branch.

    Returns (configs (R, A + 1, 7) = approach samples then lift, ok (R,))."""
    a_count = params.approach_arm_samples
    frac = np.linspace(0.0, 1.0, a_count)  # 0 = pre-grasp, 1 = grasp
    pre = gripper.pregrasp_positions(pos, rot, params.pregrasp_distance)
    lift = gripper.lift_positions(pos, params.lift_distance)
    r = len(pos)
    targets = [pre + f * (pos - pre) for f in frac[:-1]] + [lift]
    k = len(targets)
    q_s, ok_s = ik.solve_fixed_free(
        np.tile(rot, (k, 1, 1)),
        np.concatenate(targets),
        np.tile(q_grasp[:, 0], k),
        np.tile(branch, k),
    )
    q_s, ok_s = q_s.reshape(k, r, 7), ok_s.reshape(k, r)
    configs = np.concatenate([q_s[:-1], q_grasp[None], q_s[-1:]], axis=0)  # (A + 1, R, 7)
    ok = ok_s.all(axis=0)
    steps = np.abs(np.diff(configs[:a_count], axis=0)).max(axis=(0, 2)) if a_count > 1 else 0
    ok &= steps <= params.max_joint_step
    ok &= np.abs(configs[-1] - q_grasp).max(axis=1) <= 2.0 * params.max_joint_step
    # The margin holds along the whole approach and at the lift, not only at the grasp: a
    # pre-grasp with the elbow at its limit cannot rise from there, so the robot's transit
    # to it fell back to a joint-space swing that hit the bin (1-5 times a clutter run).
    ok &= arm.within_limits(configs, params.joint_limit_margin).all(axis=0)
    return configs.transpose(1, 0, 2), ok


def check_rows(
    clearance: Clearance, ik: ArmIk, rot, pos, q, branch, owner, obstacles, regions, scene, params
):
    """For rows (tool pose, grasp configuration): (ik_ok, clear, configs (R, A + 1, 7))."""
    configs, ik_ok = follow(clearance.arm, ik, rot, pos, q, branch, params)
    clear = np.zeros(len(q), dtype=bool)
    idx = np.flatnonzero(ik_ok)
    if len(idx):
        clear[idx] = clearance.configs_clear(
            configs[idx], owner[idx], obstacles, regions, scene, params
        )
    return ik_ok, clear, configs


def first_clear_rows(
    clearance: Clearance,
    ik: ArmIk,
    rot,
    pos,
    q,
    branch,
    flip,
    owner,
    rows,
    g_count,
    obstacles,
    regions,
    scene,
    params: PlannerParams,
):
    """Follow and test the candidate rows (solutions, sorted by grasp then distance) until
    each grasp has its first clear one.

    The rule (planning.py's docstring, step 4): a grasp's plan is its first row in distance
    order that follows to the pre-grasp and lift and is clear, among its first
    max_solutions_per_grasp rows that follow. Here rows are followed in two rounds (each
    grasp's nearest row; then all the rows of the grasps still open) and tested one rank
    at a time, a grasp stopping at its first clear row: the same rows come out as
    following and testing all of them, at a fraction of the work (most grasps are settled
    by their first row).

    Returns, per row of ``rows``: configs (R, A + 1, 7) (zeros where not followed), ik_ok
    (R,) (False where not followed) and clear (R,)."""
    r_count = len(rows)
    a_count = params.approach_arm_samples
    configs = np.zeros((r_count, a_count + 1, 7))
    ik_ok = np.zeros(r_count, dtype=bool)
    clear = np.zeros(r_count, dtype=bool)
    if r_count == 0:
        return configs, ik_ok, clear
    ro = owner[rows]
    grasps = np.arange(g_count)
    nxt = np.searchsorted(ro, grasps, side="left")
    end = np.searchsorted(ro, grasps, side="right")
    tested = np.zeros(g_count, dtype=np.int64)
    done = np.zeros(g_count, dtype=bool)
    quota = params.max_solutions_per_grasp
    chunk = 1
    while True:
        act = np.flatnonzero(~done & (tested < quota) & (nxt < end))
        if len(act) == 0:
            break
        n_take = np.minimum(chunk, end[act] - nxt[act])
        start = np.repeat(nxt[act] - (np.cumsum(n_take) - n_take), n_take)
        take = start + np.arange(int(n_take.sum()))  # each grasp's next rows, in order
        nxt[act] += n_take
        tr = rows[take]
        c_t, ok_t = follow(
            clearance.arm,
            ik,
            flip_rot(rot[owner[tr]], flip[tr]),
            pos[owner[tr]],
            q[tr],
            branch[tr],
            params,
        )
        configs[take], ik_ok[take] = c_t, ok_t
        rank = rank_within(ro[take], ok_t)
        for k in range(chunk):
            sel = take[rank == k]
            sel = sel[~done[ro[sel]] & (tested[ro[sel]] < quota)]
            if len(sel) == 0:
                break
            clear[sel] = clearance.configs_clear(
                configs[sel], ro[sel], obstacles, regions, scene, params
            )
            tested[ro[sel]] += 1
            done[ro[sel[clear[sel]]]] = True
        # the grasps left after the nearest row are few: all their rows in one more round
        chunk = params.max_follow_solutions
    return configs, ik_ok, clear


def lexsort_owner_dist(owner: np.ndarray, dist: np.ndarray) -> np.ndarray:
    """np.lexsort((dist, owner)) as two stable sorts, the owner one on a small integer type
    (radix sort): the same order, in half the time."""
    by_dist = np.argsort(dist, kind="stable")
    small = np.uint16 if len(owner) == 0 or owner.max() < 65535 else np.int64
    return by_dist[np.argsort(owner[by_dist].astype(small), kind="stable")]


def rank_within(owner: np.ndarray, mask: np.ndarray) -> np.ndarray:
    """Rank of each row among the ``mask`` rows of its owner (rows sorted by owner);
    rows outside the mask get a rank too large to keep."""
    c = np.cumsum(mask)
    first = np.searchsorted(owner, owner, side="left")
    before = np.where(first > 0, c[first - 1], 0)
    return np.where(mask, c - 1 - before, np.iinfo(np.int64).max)


def flip_rot(rot: np.ndarray, flip: np.ndarray) -> np.ndarray:
    """Tool rotations turned by pi about their z axis where ``flip``."""
    out = rot.copy()
    out[flip, :, 0] *= -1.0
    out[flip, :, 1] *= -1.0
    return out
