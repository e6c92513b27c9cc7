"""The planner's public entry point: detected grasps -> ranked, collision-free joint-space plans.

plan_grasps follows the paper's section V-D, batched over all grasps:

1. Width: grasps needing a width outside [min_width, max_width] are pruned ("width").
2. IK: every grasp's gripper target (gripper.py) is solved for all solutions on the free-joint
   grid (ik.py), plus each solution's twin with right_w2 turned by pi (the gripper's half-turn
   symmetry); grasps without one are pruned ("no_ik").
3. Joint limits: solutions closer than joint_limit_margin to a limit are dropped; grasps left
   with none are pruned ("joint_limits").
4. Collisions. The max_follow_solutions solutions nearest the reference configuration are
   followed on their branch to the pre-grasp and the lift (IK at every approach sample); of
   those that make it, the max_solutions_per_grasp nearest are tested:
   the gripper at the grasp and every approach_step back to the pre-grasp against the cloud
   (2 cm cubes, the grasp's closing region left out) and the table/tray; the arm at the grasp,
   along the approach (IK followed on the same free value and branch) and at the lift against
   the cloud, the table/tray and the robot's body, and itself. Grasps with no clear solution
   are pruned ("collision"; "no_ik" when the pre-grasp or lift pose had no solution on any of
   its solutions' branches).
5. Averaging (averaging.py): each surviving grasp's position becomes the mean of the similar
   survivors'. The averaged grasp is re-solved on its solution's branch and re-checked; if it
   fails, the grasp keeps its own position (Plan.averaged says which).
6. Utility (utility.py) and ranking, best first.
"""

from __future__ import annotations

import time
from dataclasses import dataclass, field
from functools import lru_cache

import numpy as np

from services.planner import gripper
from services.planner.averaging import averaged_positions
from services.planner.collision import (
    ClosingRegions,
    VoxelObstacles,
    spheres_hit_boxes,
    spheres_hit_spheres,
)
from services.planner.collision_model import (
    GROUP_PAIRS,
    GROUPS_VS_BODY,
    PARTS_NOT_VS_BODY,
    TOOL_FRAME,
    SphereSet,
    arm_spheres,
    body_model,
    gripper_dimensions,
)
from services.planner.ik import ArmIk, IkParams
from services.planner.inputs import (
    GraspBatch,
    validate_cloud,
    validate_grasps,
    validate_joint_state,
)
from services.planner.kinematics import joint_frames
from services.planner.params import PlannerParams
from services.planner.robot_model import ArmModel, right_arm
from services.planner.utility import TERMS, utility_terms

PRUNE_REASONS = ("width", "no_ik", "joint_limits", "collision")


@dataclass(frozen=True)
class Plan:
    """One executable grasp. Joint vectors are (7,) radians in joint_names() order."""

    grasp_index: int  # index into the input batch
    position: np.ndarray  # (3,) hand-base centre after averaging (GPD convention), base frame
    rotation: np.ndarray  # (3, 3) GPD hand rotation (approach, binormal, axis)
    averaged: bool  # True: ``position`` is the neighbourhood mean; False: the grasp's own
    neighbours: int  # similar grasps averaged over, itself included
    tool_position: np.ndarray  # (3,) right_gripper target at the grasp
    tool_rotation: np.ndarray  # (3, 3)
    pregrasp: np.ndarray  # (7,)
    grasp: np.ndarray  # (7,)
    lift: np.ndarray  # (7,)
    width: float  # m
    score: float  # detector score (NaN if none)
    utility: float
    terms: dict[str, float]  # utility.TERMS -> value (units in utility.py)


@dataclass(frozen=True)
class PlanResult:
    plans: list[Plan]  # best first
    pruned: dict[str, int]  # PRUNE_REASONS -> number of input grasps pruned for it
    num_grasps: int
    seconds: dict[str, float] = field(default_factory=dict)


class Planner:
    """Holds what a plan needs that does not change between calls (models, IK constants)."""

    def __init__(self, arm: ArmModel | None = None, finger_slot_offset: float = 0.01275) -> None:
        self.arm = arm or right_arm()
        self.finger_slot_offset = finger_slot_offset
        fine = arm_spheres(self.arm, 1.0, finger_slot_offset)
        self.arm_links = fine.subset(fine.frame != TOOL_FRAME)
        self.gripper = _symmetrized(fine.subset(fine.frame == TOOL_FRAME))
        self.self_gripper = _coarse_gripper()
        self.body = body_model(self.arm)
        self.dims = gripper_dimensions(self.arm, finger_slot_offset)
        self._iks: dict[IkParams, ArmIk] = {}
        # sphere index pairs for self-collision: arm links + coarse gripper (group 7)
        self_set = _concat(self.arm_links, self.self_gripper)
        self.self_set = self_set
        pi, pj = [], []
        for a, b in GROUP_PAIRS:
            ia, ib = np.flatnonzero(self_set.group == a), np.flatnonzero(self_set.group == b)
            pi.append(np.repeat(ia, len(ib)))
            pj.append(np.tile(ib, len(ia)))
        self.pair_i, self.pair_j = np.concatenate(pi), np.concatenate(pj)
        self.body_rows = np.flatnonzero(
            np.isin(self_set.group, GROUPS_VS_BODY)
            & ~np.isin(np.array(self_set.part), PARTS_NOT_VS_BODY)
        )

    def ik(self, params: IkParams) -> ArmIk:
        if params not in self._iks:
            self._iks[params] = ArmIk(self.arm, params)
        return self._iks[params]

    # -- placement of sphere sets -------------------------------------------------------------

    def _place(self, spheres: SphereSet, q: np.ndarray) -> np.ndarray:
        """(C, 7) configurations -> (C, S, 3) sphere centres in the base frame."""
        rots, poss = joint_frames(self.arm, q)
        t = self.arm.tool
        rots = np.concatenate([rots, (rots[:, 6] @ t[:3, :3])[:, None]], axis=1)
        poss = np.concatenate([poss, (poss[:, 6] + rots[:, 6] @ t[:3, 3])[:, None]], axis=1)
        r = rots[:, spheres.frame]
        return np.einsum("csij,sj->csi", r, spheres.centres) + poss[:, spheres.frame]

    @staticmethod
    def _place_tool(spheres: SphereSet, rot: np.ndarray, pos: np.ndarray) -> np.ndarray:
        """(C, 3, 3), (C, 3) tool poses -> (C, S, 3)."""
        return np.einsum("cij,sj->csi", rot, spheres.centres) + pos[:, None, :]

    # -- checks ---------------------------------------------------------------------------------

    def _gripper_clear(self, rot, pos, obstacles, regions, scene_lo, scene_hi, params):
        """(G,) True where the gripper is clear at the grasp and along the approach.

        The grasp pose is tested first; the approach samples (every approach_step back to the
        pre-grasp) only for the grasps still clear."""
        g = len(pos)
        steps = int(np.ceil(params.pregrasp_distance / params.approach_step - 1e-9))
        back = np.linspace(0.0, params.pregrasp_distance, steps + 1)  # 0 = at the grasp
        clear = self._gripper_clear_at(
            rot, pos, np.arange(g), back[:1], obstacles, regions, scene_lo, scene_hi, params
        )
        idx = np.flatnonzero(clear)
        if len(idx) and len(back) > 1:
            clear[idx] = self._gripper_clear_at(
                rot[idx], pos[idx], idx, back[1:], obstacles, regions, scene_lo, scene_hi, params
            )
        return clear

    def _gripper_clear_at(
        self, rot, pos, region_index, back, obstacles, regions, scene_lo, scene_hi, params
    ):
        g, t_count = len(pos), len(back)
        poses = pos[:, None, :] - back[None, :, None] * rot[:, None, :, 2]  # (G, T, 3)
        sc = self._place_tool(self.gripper, np.repeat(rot, t_count, 0), poses.reshape(-1, 3))
        s = len(self.gripper)
        centres = sc.reshape(-1, 3)
        radii = np.tile(self.gripper.radii + params.collision_margin, g * t_count)
        owner = np.repeat(np.arange(g), t_count * s)
        hit = spheres_hit_boxes(centres, radii, scene_lo, scene_hi)
        rest = np.flatnonzero(~hit)
        hit[rest] = obstacles.hits(centres[rest], radii[rest], region_index[owner[rest]], regions)
        return ~np.bincount(owner, weights=hit, minlength=g).astype(bool)

    def _arm_clear(self, q, owner, obstacles, regions, scene_lo, scene_hi, params, lift):
        """(C,) True where configuration c is clear: arm links vs cloud, scene, body and self;
        at a lift also the gripper against the scene (not the cloud: it carries the object)."""
        c_count = len(q)
        margin = params.collision_margin
        links = self._place(self.arm_links, q)  # (C, L, 3)
        l_count = len(self.arm_links)
        centres = links.reshape(-1, 3)
        radii = np.tile(self.arm_links.radii + margin, c_count)
        who = np.repeat(np.arange(c_count), l_count)
        hit = spheres_hit_boxes(centres, radii, scene_lo, scene_hi)
        rest = np.flatnonzero(~hit)
        hit[rest] = obstacles.hits(
            centres[rest], radii[rest], np.repeat(owner, l_count)[rest], regions
        )
        bad = np.bincount(who, weights=hit, minlength=c_count) > 0
        if lift.any():
            li = np.flatnonzero(lift)
            gs = self._place(self.gripper, q[li])
            gh = spheres_hit_boxes(
                gs.reshape(-1, 3), np.tile(self.gripper.radii + margin, len(li)), scene_lo, scene_hi
            )
            bad[li] |= gh.reshape(len(li), -1).any(axis=1)
        # the body and self
        ss = self._place(self.self_set, q)  # (C, S, 3)
        sb = ss[:, self.body_rows].reshape(-1, 3)
        rb = np.tile(self.self_set.radii[self.body_rows] + margin, c_count)
        body_hit = spheres_hit_boxes(sb, rb, self.body.box_lo, self.body.box_hi)
        body_hit |= spheres_hit_spheres(sb, rb, self.body.sphere_centres, self.body.sphere_radii)
        bad |= body_hit.reshape(c_count, -1).any(axis=1)
        d = ss[:, self.pair_i] - ss[:, self.pair_j]
        reach = self.self_set.radii[self.pair_i] + self.self_set.radii[self.pair_j]
        bad |= (np.einsum("cpi,cpi->cp", d, d) <= reach**2).any(axis=1)
        return ~bad

    def _follow(self, ik, rot, pos, q_grasp, branch, params):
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
        return configs.transpose(1, 0, 2), ok

    def _configs_clear(self, configs, owner, obstacles, regions, scene, params):
        """(R,) True where all of a row's configurations (R, A + 1, 7) are clear."""
        r, k = configs.shape[:2]
        lift = np.tile(np.arange(k) == k - 1, r)
        ok = self._arm_clear(
            configs.reshape(-1, 7), np.repeat(owner, k), obstacles, regions, *scene, params, lift
        )
        return ok.reshape(r, k).all(axis=1)

    def _check_rows(self, ik, rot, pos, q, branch, owner, obstacles, regions, scene, params):
        """For rows (tool pose, grasp configuration): (ik_ok, clear, configs (R, A + 1, 7))."""
        configs, ik_ok = self._follow(ik, rot, pos, q, branch, params)
        clear = np.zeros(len(q), dtype=bool)
        idx = np.flatnonzero(ik_ok)
        if len(idx):
            clear[idx] = self._configs_clear(
                configs[idx], owner[idx], obstacles, regions, scene, params
            )
        return ik_ok, clear, configs

    # -- the plan ---------------------------------------------------------------------------------

    def plan(
        self,
        grasps: GraspBatch,
        cloud_points: np.ndarray,
        joint_state: np.ndarray,
        params: PlannerParams | None = None,
    ) -> PlanResult:
        params = params or PlannerParams()
        t0 = time.perf_counter()
        lower, upper = self.arm.lower, self.arm.upper
        grasps = validate_grasps(grasps)
        cloud = validate_cloud(cloud_points)
        q_now = validate_joint_state(joint_state, lower, upper, "joint_state", self.arm.joint_names)
        q_ref = (
            q_now
            if params.nominal_joints is None
            else validate_joint_state(
                params.nominal_joints, lower, upper, "nominal_joints", self.arm.joint_names
            )
        )
        n = len(grasps)
        pruned = dict.fromkeys(PRUNE_REASONS, 0)
        if n == 0:
            return PlanResult([], pruned, 0, {"total": time.perf_counter() - t0})
        seconds: dict[str, float] = {}
        ik = self.ik(params.ik)

        # 1. width
        width_ok = (grasps.widths >= params.min_width) & (grasps.widths <= params.max_width)
        pruned["width"] = int((~width_ok).sum())
        gi = np.flatnonzero(width_ok)
        rot = gripper.tool_rotations(grasps.rotations[gi])
        pos = gripper.tool_positions(grasps.positions[gi], grasps.rotations[gi], params.pad_depth)

        # 2. IK, with the w2 half-turn twins
        t = time.perf_counter()
        sol = ik.solve(rot, pos)
        q, owner, branch = sol.q, sol.pose_index, sol.branch.astype(np.int64)
        flipped = q.copy()
        flipped[:, 6] -= np.pi * np.sign(flipped[:, 6] + 1e-12)
        twin = self.arm.within_limits(flipped)
        q = np.concatenate([q, flipped[twin]])
        owner = np.concatenate([owner, owner[twin]])
        branch = np.concatenate([branch, branch[twin]])
        flip = np.concatenate([np.zeros(len(sol), bool), np.ones(int(twin.sum()), bool)])
        has_ik = np.bincount(owner, minlength=len(gi)) > 0
        seconds["ik"] = time.perf_counter() - t

        # 3. joint-limit margin
        keep = self.arm.within_limits(q, params.joint_limit_margin)
        q, owner, branch, flip = q[keep], owner[keep], branch[keep], flip[keep]
        has_margin = np.bincount(owner, minlength=len(gi)) > 0
        pruned["no_ik"] = int((~has_ik).sum())
        pruned["joint_limits"] = int((has_ik & ~has_margin).sum())

        # nearest solutions to the reference first, max_solutions_per_grasp of them
        dist = np.linalg.norm(q - q_ref, axis=1)
        order = np.lexsort((dist, owner))
        owner, q, branch, flip, dist = (
            owner[order],
            q[order],
            branch[order],
            flip[order],
            dist[order],
        )
        keep = _rank_within(owner, np.ones(len(owner), bool)) < params.max_follow_solutions
        owner, q, branch, flip, dist = owner[keep], q[keep], branch[keep], flip[keep], dist[keep]

        # 4. collisions
        t = time.perf_counter()
        obstacles = VoxelObstacles(cloud, params.voxel_size)
        scene = [b for _, b in params.scene.boxes()]
        scene_lo = np.array([b.lo for b in scene]).reshape(-1, 3)
        scene_hi = np.array([b.hi for b in scene]).reshape(-1, 3)
        region_lo, region_hi = gripper.closing_region(
            self.dims.open_gap, 0.5 * params.voxel_size, self.dims.palm_z
        )
        regions = ClosingRegions(rot, pos, region_lo, region_hi)
        candidates = np.flatnonzero(has_margin)
        grip_ok = np.zeros(len(gi), dtype=bool)
        if len(candidates):
            grip_ok[candidates] = self._gripper_clear(
                rot[candidates],
                pos[candidates],
                obstacles,
                ClosingRegions(rot[candidates], pos[candidates], region_lo, region_hi),
                scene_lo,
                scene_hi,
                params,
            )
        # pre-grasp, approach and lift on each solution's branch, for the nearest
        # max_follow_solutions; then collisions for the nearest max_solutions_per_grasp of
        # those that made it
        rows = np.flatnonzero(grip_ok[owner])
        row_rot = _flip_rot(rot[owner[rows]], flip[rows])
        configs, ik_ok = self._follow(ik, row_rot, pos[owner[rows]], q[rows], branch[rows], params)
        test = ik_ok & (_rank_within(owner[rows], ik_ok) < params.max_solutions_per_grasp)
        clear = np.zeros(len(rows), dtype=bool)
        ti = np.flatnonzero(test)
        if len(ti):
            clear[ti] = self._configs_clear(
                configs[ti], owner[rows[ti]], obstacles, regions, (scene_lo, scene_hi), params
            )
        seconds["collision"] = time.perf_counter() - t
        good_rows = rows[clear]
        best = np.full(len(gi), -1, dtype=np.int64)
        # rows are sorted by (owner, dist): the first clear row of a grasp is its best
        rev = good_rows[::-1]
        best[owner[rev]] = rev
        row_configs = np.zeros((len(owner), params.approach_arm_samples + 1, 7))
        if len(rows):
            row_configs[rows] = configs
        survivors = np.flatnonzero(best >= 0)
        reached = np.zeros(len(gi), dtype=bool)
        reached[owner[rows[ik_ok]]] = True
        failed = has_margin & (best < 0)
        pruned["collision"] = int((failed & (~grip_ok | reached)).sum())
        pruned["no_ik"] += int((failed & grip_ok & ~reached).sum())

        # 5. averaging
        t = time.perf_counter()
        final_pos = grasps.positions[gi[survivors]].copy()
        final_rows = best[survivors]
        final_q = row_configs[final_rows]  # (S, A + 1, 7)
        averaged = np.zeros(len(survivors), dtype=bool)
        neighbours = np.ones(len(survivors), dtype=np.int64)
        if params.average and len(survivors) > 1:
            g_rot = grasps.rotations[gi[survivors]]
            mean_pos, neighbours = averaged_positions(
                final_pos, g_rot, params.average_distance, params.average_angle
            )
            moved = np.flatnonzero(neighbours > 1)
            if len(moved):
                m_pos = gripper.tool_positions(mean_pos[moved], g_rot[moved], params.pad_depth)
                m_rot = rot[survivors[moved]]
                r_m = final_rows[moved]
                q_m, ok_m = ik.solve_fixed_free(
                    _flip_rot(m_rot, flip[r_m]), m_pos, q[r_m, 0], branch[r_m]
                )
                ok_m &= self.arm.within_limits(q_m, params.joint_limit_margin)
                ok_m &= np.abs(q_m - q[r_m]).max(axis=1) <= params.max_joint_step
                m_regions = ClosingRegions(m_rot, m_pos, region_lo, region_hi)
                ok_m &= self._gripper_clear(
                    m_rot, m_pos, obstacles, m_regions, scene_lo, scene_hi, params
                )
                idx = np.flatnonzero(ok_m)
                if len(idx):
                    ik_ok2, clear2, configs2 = self._check_rows(
                        ik,
                        _flip_rot(m_rot[idx], flip[r_m[idx]]),
                        m_pos[idx],
                        q_m[idx],
                        branch[r_m[idx]],
                        idx,
                        obstacles,
                        m_regions,
                        (scene_lo, scene_hi),
                        params,
                    )
                    use = idx[ik_ok2 & clear2]
                    pick = np.flatnonzero(ik_ok2 & clear2)
                    target = moved[use]
                    final_pos[target] = mean_pos[moved[use]]
                    final_q[target] = configs2[pick]
                    averaged[target] = True
        seconds["averaging"] = time.perf_counter() - t

        # 6. utility and ranking
        a_count = params.approach_arm_samples
        q_grasp = final_q[:, a_count - 1]
        g_rot = grasps.rotations[gi[survivors]]
        centres = final_pos + params.pad_depth * g_rot[:, :, 0]
        widths = grasps.widths[gi[survivors]]
        terms = utility_terms(centres, g_rot[:, :, 0], widths, q_grasp, q_ref)
        util = terms.utility(params.utility)
        order = np.argsort(-util, kind="stable")
        scores = grasps.scores if grasps.scores is not None else np.full(n, np.nan)
        t_rot = _flip_rot(rot[survivors], flip[final_rows])
        t_pos = gripper.tool_positions(final_pos, g_rot, params.pad_depth)
        term_arrays = [terms.height, terms.width, terms.approach_angle, terms.cspace_distance]
        plans = [
            Plan(
                grasp_index=int(gi[survivors[k]]),
                position=final_pos[k],
                rotation=g_rot[k],
                averaged=bool(averaged[k]),
                neighbours=int(neighbours[k]),
                tool_position=t_pos[k],
                tool_rotation=t_rot[k],
                pregrasp=final_q[k, 0].copy(),
                grasp=q_grasp[k].copy(),
                lift=final_q[k, -1].copy(),
                width=float(widths[k]),
                score=float(scores[gi[survivors[k]]]),
                utility=float(util[k]),
                terms={name: float(v[k]) for name, v in zip(TERMS, term_arrays, strict=True)},
            )
            for k in order
        ]
        seconds["total"] = time.perf_counter() - t0
        return PlanResult(plans, pruned, n, seconds)


def _rank_within(owner: np.ndarray, mask: np.ndarray) -> np.ndarray:
    """Rank of each row among the ``mask`` rows of its owner (rows sorted by owner);
    rows outside the mask get a rank too large to keep."""
    c = np.cumsum(mask)
    first = np.searchsorted(owner, owner, side="left")
    before = np.where(first > 0, c[first - 1], 0)
    return np.where(mask, c - 1 - before, np.iinfo(np.int64).max)


def _flip_rot(rot: np.ndarray, flip: np.ndarray) -> np.ndarray:
    """Tool rotations turned by pi about their z axis where ``flip``."""
    out = rot.copy()
    out[flip, :, 0] *= -1.0
    out[flip, :, 1] *= -1.0
    return out


def _concat(a: SphereSet, b: SphereSet) -> SphereSet:
    return SphereSet(
        np.concatenate([a.centres, b.centres]),
        np.concatenate([a.radii, b.radii]),
        np.concatenate([a.frame, b.frame]),
        np.concatenate([a.group, b.group]),
        a.part + b.part,
    )


def _symmetrized(g: SphereSet) -> SphereSet:
    """The gripper spheres plus their half turn about the tool z axis (duplicates removed), so
    one check covers both of a grasp's symmetric gripper poses."""
    turned = g.centres * np.array([-1.0, -1.0, 1.0])
    both = _concat(g, SphereSet(turned, g.radii, g.frame, g.group, g.part))
    key = np.round(np.c_[both.centres, both.radii] * 1e5).astype(np.int64)
    _, first = np.unique(key, axis=0, return_index=True)
    return both.subset(np.isin(np.arange(len(both)), first))


def _coarse_gripper() -> SphereSet:
    """Five 6 cm spheres along the tool axis enclosing hand, gripper base and open fingers
    (|y| <= 5 cm, z from -0.20 to +0.005): the gripper as seen by the self-collision test,
    as coarse as the arm's own 6 cm link cylinders."""
    z = -0.19 + 0.045 * np.arange(5)
    return SphereSet(
        np.c_[np.zeros(5), np.zeros(5), z],
        np.full(5, 0.06),
        np.full(5, TOOL_FRAME),
        np.full(5, 7),
        ("gripper_coarse",) * 5,
    )


@lru_cache(maxsize=2)
def default_planner(finger_slot_offset: float = 0.01275) -> Planner:
    return Planner(finger_slot_offset=finger_slot_offset)


def plan_grasps(
    grasps: GraspBatch,
    cloud_points: np.ndarray,
    joint_state: np.ndarray,
    params: PlannerParams | None = None,
) -> PlanResult:
    """Ranked plans for detected grasps (see the module docstring).

    grasps: base frame, GPD convention (inputs.GraspBatch); cloud_points: (P, 3) base frame,
    metres; joint_state: (7,) current right-arm joints in joint_names() order (radians).
    Raises InvalidArgumentError naming the field for malformed input; an empty grasp batch
    gives an empty plan list.
    """
    params = params or PlannerParams()
    return default_planner(params.finger_slot_offset).plan(
        grasps, cloud_points, joint_state, params
    )
