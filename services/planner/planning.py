"""The planner's public entry point: detected grasps -> ranked, collision-free joint-space plans.

plan_grasps follows the paper's section V-D, batched over all grasps:

1. Width: grasps needing a width outside [min_width, max_width] are pruned ("width"). Pads:
   each grasp's pads are centred on the cloud points between its fingers along the approach
   (gripper.fitted_pad_depths, params.fit_pads); a grasp whose pads moved deeper is planned
   at params.pad_depth_steps depths from there back to params.pad_depth, and keeps the first
   that passes. An entry (grasp at one pad depth) whose pads would span less of the cloud than
   min_width (less a tolerance) is pruned for width too (gripper.pad_spans,
   params.check_pad_width), and so is one whose object is wider past the pads' ends than
   within them by more than params.max_taper (gripper.taper_past_pads: the pads would close
   on a tapering top and squeeze it out; params.check_taper). The cloud's points within
   scene.surface_points_band of the table and tray are dropped first: those boxes model them.
2. IK: every grasp's gripper target (gripper.py) is solved for all solutions on the free-joint
   grid (ik.py), plus each solution's twin with right_w2 turned by pi (the gripper's half-turn
   symmetry); grasps without one are pruned ("no_ik").
3. Joint limits: solutions closer than joint_limit_margin to a limit are dropped; grasps left
   with none are pruned ("joint_limits"). The margin holds at the pre-grasp, along the
   approach and at the lift too (step 4 follows each solution there; a solution that comes
   within it is not followed: "no_ik" when no solution of the grasp is left).
4. Collisions. The max_follow_solutions solutions nearest the reference configuration are
   followed on their branch to the pre-grasp and the lift (IK at every approach sample); of
   those that make it, the max_solutions_per_grasp nearest are tested:
   the gripper at the grasp and every approach_step back to the pre-grasp against the cloud
   (voxel_size cubes, the grasp's closing region left out) and the table/tray, and its
   fingers closing from open to the grasp's width against the table/tray (check_closing:
   the tray's wall can stand between open fingers); the arm at the grasp,
   along the approach (IK followed on the same free value and branch) and at the lift against
   the cloud, the table/tray and the robot's body, and itself. Grasps with no clear solution
   are pruned ("collision"; "no_ik" when the pre-grasp or lift pose had no solution on any of
   its solutions' branches). A grasp's plan is its nearest solution that passes.
   How it is made fast, with the same answers (tests/test_planner_collision.py compares each
   shortcut with the direct test): the gripper's whole approach is checked at once against a
   distance grid of the swept gripper in its own frame (gripper_sweep.py); solutions are
   followed in growing chunks and tested one rank at a time, each grasp stopping at its first
   clear one (_first_clear_rows); the body and the table/tray are distance grids too
   (collision.StaticObstacles); self-collision tests only the sphere pairs of rigid blocks
   whose bounding spheres meet.
5. Averaging (averaging.py): each surviving grasp's position becomes the mean of the similar
   survivors'. The averaged grasp is re-solved on its solution's branch and re-checked; if it
   fails, the grasp keeps its own position (Plan.averaged says which).
6. Utility (utility.py) and ranking, best first.
"""

from __future__ import annotations

import time
from dataclasses import dataclass, field, fields
from functools import lru_cache

import numpy as np
from scipy.spatial import cKDTree

from services.common.deadline import NO_DEADLINE, Deadline
from services.planner import gripper
from services.planner.averaging import averaged_positions
from services.planner.balance import gravity_lever_arms
from services.planner.collision import (
    ClosingRegions,
    StaticObstacles,
    VoxelObstacles,
    points_near_boxes,
    spheres_hit_boxes,
    voxel_means,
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
from services.planner.gripper_sweep import GripperSweep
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
PAD_FIT_CELL = 0.005  # m, the cloud's resolution for fitting the pads
PAD_FIT_MIN_SHIFT = 0.0025  # m, the least move of the pads worth planning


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
    pad_depth: float = 0.03  # m along the approach from ``position`` to the pads' centre


@dataclass(frozen=True)
class PlanResult:
    plans: list[Plan]  # best first
    pruned: dict[str, int]  # PRUNE_REASONS -> number of input grasps pruned for it
    num_grasps: int
    seconds: dict[str, float] = field(default_factory=dict)


@dataclass(frozen=True)
class _Call:
    """What every depth level of one plan() call shares."""

    ik: ArmIk
    q_ref: np.ndarray
    obstacles: VoxelObstacles
    region_lo: np.ndarray
    region_hi: np.ndarray
    scene_lo: np.ndarray
    scene_hi: np.ndarray
    scene_grid: StaticObstacles
    params: PlannerParams
    seconds: dict[str, float]  # stage timings, summed over the levels


@dataclass(frozen=True)
class _Entries:
    """Steps 2-4 for a batch of entries (grasp at one pad depth): per entry, then per row
    (an IK solution that passed the joint-limit margin, sorted by entry then distance)."""

    rot: np.ndarray  # (E, 3, 3) tool rotation
    pos: np.ndarray  # (E, 3) tool position
    depth: np.ndarray  # (E,) pad depth
    narrow: np.ndarray  # (E,) the pads would span less of the cloud than min_width
    shift: np.ndarray  # (E, 3) base moved by this along the approach
    bases: np.ndarray  # (E, 3) moved hand base
    q: np.ndarray  # (R, 7)
    owner: np.ndarray  # (R,) entry
    branch: np.ndarray  # (R,)
    flip: np.ndarray  # (R,) the w2 half-turn twin
    row_configs: np.ndarray  # (R, A + 1, 7) pre-grasp .. grasp, lift (zeros where not followed)
    has_ik: np.ndarray  # (E,)
    has_margin: np.ndarray  # (E,)
    grip_ok: np.ndarray  # (E,)
    reached: np.ndarray  # (E,) a row followed to the pre-grasp and lift
    best: np.ndarray  # (E,) row of the plan, -1 if none

    @property
    def failed(self) -> np.ndarray:
        return self.has_margin & (self.best < 0)

    @staticmethod
    def concatenate(parts: list[_Entries]) -> _Entries:
        """One batch (of at least one part); rows and entries renumbered."""
        e_off = np.cumsum([0] + [len(p.rot) for p in parts[:-1]])
        r_off = np.cumsum([0] + [len(p.q) for p in parts[:-1]])
        out = {
            f.name: np.concatenate([getattr(p, f.name) for p in parts]) for f in fields(_Entries)
        }
        out["owner"] = np.concatenate([p.owner + o for p, o in zip(parts, e_off, strict=True)])
        out["best"] = np.concatenate(
            [np.where(p.best >= 0, p.best + o, -1) for p, o in zip(parts, r_off, strict=True)]
        )
        return _Entries(**out)


class Planner:
    """Holds what a plan needs that does not change between calls (models, IK constants)."""

    def __init__(self, arm: ArmModel | None = None, finger_slot_offset: float = 0.01175) -> None:
        self.arm = arm or right_arm()
        self.finger_slot_offset = finger_slot_offset
        fine = arm_spheres(self.arm, 1.0, finger_slot_offset)
        self.arm_links = fine.subset(fine.frame != TOOL_FRAME)
        self.gripper = _symmetrized(fine.subset(fine.frame == TOOL_FRAME))
        # the finger links' spheres, which move in along the tool's y as the fingers close
        is_finger = np.array(["finger" in part for part in self.gripper.part])
        self.fingers = self.gripper.subset(is_finger)
        self.finger_inward = -np.sign(self.fingers.centres[:, 1])[:, None] * np.array(
            [0.0, 1.0, 0.0]
        )
        self.self_gripper = _coarse_gripper()
        self.body = body_model(self.arm)
        self.body_grid = StaticObstacles(
            self.body.box_lo, self.body.box_hi, self.body.sphere_centres, self.body.sphere_radii
        )
        self._scenes: dict[tuple, StaticObstacles] = {}
        self.dims = gripper_dimensions(self.arm, finger_slot_offset)
        self._iks: dict[IkParams, ArmIk] = {}
        self._sweeps: dict[tuple, GripperSweep] = {}
        # sphere index pairs for self-collision: arm links + coarse gripper (group 7)
        self_set = _concat(self.arm_links, self.self_gripper)
        self.self_set = self_set
        pi, pj = [], []
        for a, b in GROUP_PAIRS:
            ia, ib = np.flatnonzero(self_set.group == a), np.flatnonzero(self_set.group == b)
            pi.append(np.repeat(ia, len(ib)))
            pj.append(np.tile(ib, len(ia)))
        self.pair_i, self.pair_j = np.concatenate(pi), np.concatenate(pj)
        self._self_blocks()
        # the default parameters' grids now, so the first plan does not wait for them
        self.sweep(PlannerParams())
        self.scene_obstacles(PlannerParams())
        self.body_rows = np.flatnonzero(
            np.isin(self_set.group, GROUPS_VS_BODY)
            & ~np.isin(np.array(self_set.part), PARTS_NOT_VS_BODY)
        )

    def ik(self, params: IkParams) -> ArmIk:
        if params not in self._iks:
            self._iks[params] = ArmIk(self.arm, params)
        return self._iks[params]

    # -- placement of sphere sets -------------------------------------------------------------

    def _frames(self, q: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """(C, 7) configurations -> frames F0..F6 and the tool: (C, 8, 3, 3), (C, 8, 3)."""
        rots, poss = joint_frames(self.arm, q)
        t = self.arm.tool
        rots = np.concatenate([rots, (rots[:, 6] @ t[:3, :3])[:, None]], axis=1)
        poss = np.concatenate([poss, (poss[:, 6] + rots[:, 6] @ t[:3, 3])[:, None]], axis=1)
        return rots, poss

    @staticmethod
    def _place_in(spheres: SphereSet, rots: np.ndarray, poss: np.ndarray) -> np.ndarray:
        """Frames from _frames -> (C, S, 3) sphere centres in the base frame."""
        r = rots[:, spheres.frame]  # (C, S, 3, 3)
        c = spheres.centres
        # R c as a sum of R's columns: faster than einsum for these shapes
        return (
            r[..., 0] * c[:, 0, None]
            + r[..., 1] * c[:, 1, None]
            + r[..., 2] * c[:, 2, None]
            + poss[:, spheres.frame]
        )

    def sweep(self, params: PlannerParams) -> GripperSweep:
        """The gripper's approach-sweep grid for these parameters (built once, then cached)."""
        back = _approach_samples(params)
        reach = 0.5 * params.voxel_size * np.sqrt(3.0) + params.collision_margin
        key = (tuple(back.tolist()), round(reach, 9))
        if key not in self._sweeps:
            if len(self._sweeps) >= 4:
                self._sweeps.pop(next(iter(self._sweeps)))
            self._sweeps[key] = GripperSweep(self.gripper, back, reach)
        return self._sweeps[key]

    def scene_obstacles(
        self, params: PlannerParams
    ) -> tuple[np.ndarray, np.ndarray, StaticObstacles]:
        """The table and tray boxes (lo (B, 3), hi (B, 3)) and their grid (cached)."""
        boxes = [b for _, b in params.scene.boxes()]
        lo = np.array([b.lo for b in boxes]).reshape(-1, 3)
        hi = np.array([b.hi for b in boxes]).reshape(-1, 3)
        key = tuple(np.r_[lo.ravel(), hi.ravel()].tolist())
        if key not in self._scenes:
            if len(self._scenes) >= 4:
                self._scenes.pop(next(iter(self._scenes)))
            self._scenes[key] = StaticObstacles(lo, hi)
        return lo, hi, self._scenes[key]

    # -- checks ---------------------------------------------------------------------------------

    def _gripper_clear(self, rot, pos, obstacles, region_lo, region_hi, scene_lo, scene_hi, params):
        """(G,) True where the gripper is clear at the grasp and at every approach_step back to
        the pre-grasp, against the cloud (the grasp's closing region left out) and the scene
        boxes (gripper_sweep.py: the same answer as testing every sphere at every sample)."""
        return self.sweep(params).clear(
            obstacles,
            rot,
            pos,
            region_lo,
            region_hi,
            params.collision_margin,
            scene_lo,
            scene_hi,
        )

    def _closing_clear(self, rot, pos, closed_gap, scene_lo, scene_hi, params) -> np.ndarray:
        """(G,) True where the fingers, closing from open to ``closed_gap`` (m, the grasp's
        width), stay clear of the scene boxes. _gripper_clear tests the open fingers only, and
        a box's edge (the tray's wall) can stand between them, where a closing finger sweeps
        through it (seen on active scene 1003: one pad pressed on the tray at 8.7 N and stayed
        open while the other closed on a clamp). A plane cannot: a closed finger is never
        lower than the other, open one. The object itself is between the fingers, and the
        cloud there is the closing region, left out as for the open fingers."""
        if not params.check_closing or not len(pos):
            return np.ones(len(pos), dtype=bool)
        travel = 0.5 * np.clip(self.dims.open_gap - np.asarray(closed_gap), 0.0, None)
        # thirds of the travel: a step under the finger spheres' 9-11 mm radii
        steps = travel[:, None] * np.array([1.0 / 3.0, 2.0 / 3.0, 1.0])[None, :]  # (G, 3)
        local = (
            self.fingers.centres[None, None]
            + steps[:, :, None, None] * self.finger_inward[None, None]
        )  # (G, 3, F, 3)
        world = np.einsum("gij,gkfj->gkfi", rot, local) + pos[:, None, None, :]
        radii = np.broadcast_to(
            self.fingers.radii + params.collision_margin, world.shape[:3]
        ).reshape(-1)
        hit = spheres_hit_boxes(world.reshape(-1, 3), radii, scene_lo, scene_hi)
        return ~hit.reshape(len(pos), -1).any(axis=1)

    def _gripper_clear_spheres(
        self, rot, pos, obstacles, region_lo, region_hi, scene_lo, scene_hi, params
    ):
        """The reference for _gripper_clear: every gripper sphere at every approach sample
        through VoxelObstacles.hits (what the planner did before gripper_sweep.py)."""
        g = len(pos)
        back = _approach_samples(params)
        t_count = len(back)
        regions = ClosingRegions(rot, pos, region_lo, region_hi)
        poses = pos[:, None, :] - back[None, :, None] * rot[:, None, :, 2]  # (G, T, 3)
        r = np.repeat(rot, t_count, 0)
        sc = np.einsum("cij,sj->csi", r, self.gripper.centres) + poses.reshape(-1, 3)[:, None]
        s = len(self.gripper)
        centres = sc.reshape(-1, 3)
        radii = np.tile(self.gripper.radii + params.collision_margin, g * t_count)
        owner = np.repeat(np.arange(g), t_count * s)
        hit = spheres_hit_boxes(centres, radii, scene_lo, scene_hi)
        rest = np.flatnonzero(~hit)
        hit[rest] = obstacles.hits(centres[rest], radii[rest], owner[rest], regions)
        return ~np.bincount(owner, weights=hit, minlength=g).astype(bool)

    def _arm_clear(self, q, owner, obstacles, regions, scene, params, lift):
        """(C,) True where configuration c is clear: arm links vs cloud, scene, body and self;
        at a lift also the gripper against the scene (not the cloud: it carries the object)."""
        c_count = len(q)
        margin = params.collision_margin
        rots, poss = self._frames(q)
        ss = self._place_in(self.self_set, rots, poss)  # (C, S, 3); the arm links come first
        l_count = len(self.arm_links)
        centres = ss[:, :l_count].reshape(-1, 3)
        radii = np.tile(self.arm_links.radii + margin, c_count)
        who = np.repeat(np.arange(c_count), l_count)
        hit = scene.hits(centres, radii)
        rest = np.flatnonzero(~hit)
        hit[rest] = obstacles.hits(
            centres[rest], radii[rest], np.repeat(owner, l_count)[rest], regions
        )
        bad = np.bincount(who, weights=hit, minlength=c_count) > 0
        if lift.any():
            li = np.flatnonzero(lift)
            gs = self._place_in(self.gripper, rots[li], poss[li])
            gh = scene.hits(gs.reshape(-1, 3), np.tile(self.gripper.radii + margin, len(li)))
            bad[li] |= gh.reshape(len(li), -1).any(axis=1)
        # the body and self
        sb = ss[:, self.body_rows].reshape(-1, 3)
        rb = np.tile(self.self_set.radii[self.body_rows] + margin, c_count)
        body_hit = self.body_grid.hits(sb, rb)
        bad |= body_hit.reshape(c_count, -1).any(axis=1)
        bad |= self._self_hits(ss, rots, poss)
        return ~bad

    def _self_blocks(self) -> None:
        """Self-collision pairs grouped by rigid block (spheres of one group on one frame),
        each block with a bounding sphere: a block pair whose bounding spheres are apart
        cannot hold a touching sphere pair, so only the pairs of touching blocks are tested."""
        ss = self.self_set
        key = ss.group * 16 + ss.frame
        blocks, block_of = np.unique(key, return_inverse=True)
        block_of = block_of.reshape(-1)
        self.block_frame = blocks % 16
        centre = np.zeros((len(blocks), 3))
        radius = np.zeros(len(blocks))
        for b in range(len(blocks)):
            m = block_of == b
            lo = (ss.centres[m] - ss.radii[m, None]).min(axis=0)
            hi = (ss.centres[m] + ss.radii[m, None]).max(axis=0)
            centre[b] = 0.5 * (lo + hi)
            radius[b] = (np.linalg.norm(ss.centres[m] - centre[b], axis=1) + ss.radii[m]).max()
        self.block_centre, self.block_radius = centre, radius
        bi, bj = block_of[self.pair_i], block_of[self.pair_j]
        pair_key = bi * len(blocks) + bj
        order = np.argsort(pair_key, kind="stable")
        self.pair_i, self.pair_j = self.pair_i[order], self.pair_j[order]
        keys, start, count = np.unique(pair_key[order], return_index=True, return_counts=True)
        self.bpair_i, self.bpair_j = keys // len(blocks), keys % len(blocks)
        self.bpair_start, self.bpair_count = start, count
        self.pair_reach2 = (ss.radii[self.pair_i] + ss.radii[self.pair_j]) ** 2

    def _self_hits(self, ss: np.ndarray, rots: np.ndarray, poss: np.ndarray) -> np.ndarray:
        """(C,) True where two spheres of groups three or more joints apart touch."""
        f = self.block_frame
        bc = np.einsum("cbij,bj->cbi", rots[:, f], self.block_centre) + poss[:, f]
        d = bc[:, self.bpair_i] - bc[:, self.bpair_j]
        reach = self.block_radius[self.bpair_i] + self.block_radius[self.bpair_j]
        cfg, bp = np.nonzero(np.einsum("cpi,cpi->cp", d, d) <= reach**2)
        bad = np.zeros(len(ss), dtype=bool)
        if len(cfg) == 0:
            return bad
        n = self.bpair_count[bp]
        total = int(n.sum())
        first = np.repeat(self.bpair_start[bp] - (np.cumsum(n) - n), n)
        pair = first + np.arange(total)
        c = np.repeat(cfg, n)
        dd = ss[c, self.pair_i[pair]] - ss[c, self.pair_j[pair]]
        touch = np.einsum("mi,mi->m", dd, dd) <= self.pair_reach2[pair]
        bad[c[touch]] = True
        return bad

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
        # The margin holds along the whole approach and at the lift, not only at the grasp: a
        # pre-grasp with the elbow at its limit cannot rise from there, so the robot's transit
        # to it fell back to a joint-space swing that hit the bin (1-5 times a clutter run).
        ok &= self.arm.within_limits(configs, params.joint_limit_margin).all(axis=0)
        return configs.transpose(1, 0, 2), ok

    def _configs_clear(self, configs, owner, obstacles, regions, scene, params):
        """(R,) True where all of a row's configurations (R, A + 1, 7) are clear."""
        r, k = configs.shape[:2]
        lift = np.tile(np.arange(k) == k - 1, r)
        ok = self._arm_clear(
            configs.reshape(-1, 7), np.repeat(owner, k), obstacles, regions, scene, params, lift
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

    def _first_clear_rows(
        self, ik, rot, pos, q, branch, flip, owner, rows, g_count, obstacles, regions, scene, params
    ):
        """Follow and test the candidate rows (solutions, sorted by grasp then distance) until
        each grasp has its first clear one.

        The rule (module docstring, step 4): a grasp's plan is its first row in distance order
        that follows to the pre-grasp and lift and is clear, among its first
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
            c_t, ok_t = self._follow(
                ik, _flip_rot(rot[owner[tr]], flip[tr]), pos[owner[tr]], q[tr], branch[tr], params
            )
            configs[take], ik_ok[take] = c_t, ok_t
            rank = _rank_within(ro[take], ok_t)
            for k in range(chunk):
                sel = take[rank == k]
                sel = sel[~done[ro[sel]] & (tested[ro[sel]] < quota)]
                if len(sel) == 0:
                    break
                clear[sel] = self._configs_clear(
                    configs[sel], ro[sel], obstacles, regions, scene, params
                )
                tested[ro[sel]] += 1
                done[ro[sel[clear[sel]]]] = True
            # the grasps left after the nearest row are few: all their rows in one more round
            chunk = params.max_follow_solutions
        return configs, ik_ok, clear

    def solutions_with_twins(
        self, ik: ArmIk, rot: np.ndarray, pos: np.ndarray
    ) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        """Every IK solution of the tool poses plus its twin with right_w2 turned by pi (the
        gripper's half-turn symmetry) where that is within limits: (q (R, 7), owner (R,) pose
        index, branch (R,), flip (R,) True for a twin), the twins after all the solutions."""
        sol = ik.solve(rot, pos)
        q, owner, branch = sol.q, sol.pose_index, sol.branch.astype(np.int64)
        flipped = q.copy()
        flipped[:, 6] -= np.pi * np.sign(flipped[:, 6] + 1e-12)
        twin = self.arm.within_limits(flipped)
        q = np.concatenate([q, flipped[twin]])
        owner = np.concatenate([owner, owner[twin]])
        branch = np.concatenate([branch, branch[twin]])
        flip = np.concatenate([np.zeros(len(sol), bool), np.ones(int(twin.sum()), bool)])
        return q, owner, branch, flip

    def _plan_entries(
        self, c: _Call, rot, pos, depth, narrow, shift, bases, closed_gap
    ) -> _Entries:
        """Steps 2-4 for a batch of entries (tool poses): IK, joint-limit margin, collisions.
        Entries flagged ``narrow`` are solved (for has_ik) but planned no further;
        ``closed_gap`` is where each entry's fingers stop (its grasp's width)."""
        ik, q_ref, obstacles, params, seconds = c.ik, c.q_ref, c.obstacles, c.params, c.seconds
        region_lo, region_hi, scene_lo, scene_hi = c.region_lo, c.region_hi, c.scene_lo, c.scene_hi
        scene_grid = c.scene_grid
        n = len(rot)
        # 2. IK, with the w2 half-turn twins
        t = time.perf_counter()
        q, owner, branch, flip = self.solutions_with_twins(ik, rot, pos)
        has_ik = np.bincount(owner, minlength=n) > 0
        seconds["ik"] = seconds.get("ik", 0.0) + time.perf_counter() - t
        keep = ~narrow[owner]  # too narrow where the pads will be: pruned for width
        q, owner, branch, flip = q[keep], owner[keep], branch[keep], flip[keep]

        # 3. joint-limit margin
        keep = self.arm.within_limits(q, params.joint_limit_margin)
        q, owner, branch, flip = q[keep], owner[keep], branch[keep], flip[keep]
        has_margin = np.bincount(owner, minlength=n) > 0

        # nearest solutions to the reference first, max_follow_solutions of them
        dist = np.linalg.norm(q - q_ref, axis=1)
        order = _lexsort_owner_dist(owner, dist)
        owner, q, branch, flip = owner[order], q[order], branch[order], flip[order]
        keep = _rank_within(owner, np.ones(len(owner), bool)) < params.max_follow_solutions
        owner, q, branch, flip = owner[keep], q[keep], branch[keep], flip[keep]

        # 4. collisions
        t = time.perf_counter()
        regions = ClosingRegions(rot, pos, region_lo, region_hi)
        candidates = np.flatnonzero(has_margin)
        grip_ok = np.zeros(n, dtype=bool)
        if len(candidates):
            grip_ok[candidates] = self._gripper_clear(
                rot[candidates],
                pos[candidates],
                obstacles,
                region_lo,
                region_hi,
                scene_lo,
                scene_hi,
                params,
            )
            clear_open = candidates[grip_ok[candidates]]
            grip_ok[clear_open] = self._closing_clear(
                rot[clear_open], pos[clear_open], closed_gap[clear_open], scene_lo, scene_hi, params
            )
        seconds["collision_gripper"] = (
            seconds.get("collision_gripper", 0.0) + time.perf_counter() - t
        )
        # pre-grasp, approach and lift on each solution's branch, for the nearest
        # max_follow_solutions; then collisions for the nearest max_solutions_per_grasp of
        # those that made it
        rows = np.flatnonzero(grip_ok[owner])
        configs, ik_ok, clear = self._first_clear_rows(
            ik,
            rot,
            pos,
            q,
            branch,
            flip,
            owner,
            rows,
            n,
            obstacles,
            regions,
            scene_grid,
            params,
        )
        seconds["collision"] = seconds.get("collision", 0.0) + time.perf_counter() - t
        best = np.full(n, -1, dtype=np.int64)
        # rows are sorted by (owner, dist): the first clear row of an entry is its best
        rev = rows[clear][::-1]
        best[owner[rev]] = rev
        row_configs = np.zeros((len(owner), params.approach_arm_samples + 1, 7))
        if len(rows):
            row_configs[rows] = configs
        reached = np.zeros(n, dtype=bool)
        reached[owner[rows[ik_ok]]] = True
        return _Entries(
            rot=rot,
            pos=pos,
            depth=depth,
            narrow=narrow,
            shift=shift,
            bases=bases,
            q=q,
            owner=owner,
            branch=branch,
            flip=flip,
            row_configs=row_configs,
            has_ik=has_ik,
            has_margin=has_margin,
            grip_ok=grip_ok,
            reached=reached,
            best=best,
        )

    # -- the plan ---------------------------------------------------------------------------------

    def plan(
        self,
        grasps: GraspBatch,
        cloud_points: np.ndarray,
        joint_state: np.ndarray,
        params: PlannerParams | None = None,
        deadline: Deadline = NO_DEADLINE,
    ) -> PlanResult:
        """``deadline`` is checked between the stages (pad fit, each depth level, averaging),
        so a call past it stops with DEADLINE_EXCEEDED instead of finishing for nobody."""
        params = params or PlannerParams()
        t0 = time.perf_counter()
        lower, upper = self.arm.lower, self.arm.upper
        grasps = validate_grasps(grasps)
        cloud = validate_cloud(cloud_points)
        scene_lo, scene_hi, scene_grid = self.scene_obstacles(params)
        # The table and the tray are boxes already, exactly: their own points (the tray floor
        # under every object) would add cubes on top of them, which at 2 cm reach a centimetre
        # above the floor and prune every grasp of a low object.
        cloud = cloud[
            ~points_near_boxes(cloud, scene_lo, scene_hi, params.scene.surface_points_band)
        ]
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
        if len(gi) == 0:
            seconds["total"] = time.perf_counter() - t0
            return PlanResult([], pruned, n, seconds)
        # Pads fitted to what lies between the fingers (gripper.fitted_pad_depths). A grasp
        # whose pads moved deeper is planned at up to pad_depth_steps depths, fitted first and
        # params.pad_depth last (the deeper pads may meet the tray or what lies below), each
        # level only for the grasps that failed every depth before it. An entry is one (grasp,
        # depth): gi holds its grasp, and its base is moved along its approach by (its depth -
        # params.pad_depth), so that every later step (IK, collisions, averaging, utility)
        # places its pads there with the one pad_depth. A grasp keeps its first entry that
        # survives; it is pruned for its last entry's reason.
        t = time.perf_counter()
        extra = np.zeros(len(gi))
        fractions = [1.0]
        first_spans = None  # pad spans at the first depth, when the pad fit measured them
        # 5 mm cell means: a ninth of the points of a 2-sensor capture; a cell's mean lies on a
        # flat face through it, so depths and spans move by less than the cell
        fit_cloud, fit_tree = cloud[:0], None
        if (params.fit_pads or params.check_pad_width or params.check_taper) and len(cloud):
            fit_cloud = voxel_means(cloud, PAD_FIT_CELL)[0]
            fit_tree = cKDTree(fit_cloud)
        if params.fit_pads and fit_tree is not None:
            # a few millimetres deeper is not worth a second plan: those keep pad_depth
            fitted, first_spans = gripper.fitted_pad_depths(
                grasps.positions[gi],
                grasps.rotations[gi],
                fit_cloud,
                fit_tree,
                0.5 * self.dims.open_gap,
                params.pad_depth,
                max(params.pad_depth, gripper.DEEPEST_PAD_DEPTH),
                min_shift=PAD_FIT_MIN_SHIFT,
                with_spans=True,
            )
            extra = fitted - params.pad_depth
            # fitted, then evenly up to params.pad_depth
            fractions = list(np.linspace(1.0, 0.0, max(params.pad_depth_steps, 2)))
        seconds["pad_fit"] = time.perf_counter() - t
        deadline.check("the pad fit")

        obstacles = VoxelObstacles(cloud, params.voxel_size)
        region_lo, region_hi = gripper.closing_region(
            self.dims.open_gap, 0.5 * params.voxel_size, self.dims.palm_z
        )
        # what the pads will touch must be at least min_width across (gripper.pad_spans), and
        # not narrower than what lies past their ends (gripper.taper_past_pads)
        span_tree = fit_tree if params.check_pad_width else None
        taper_tree = fit_tree if params.check_taper else None
        call = _Call(
            ik,
            q_ref,
            obstacles,
            region_lo,
            region_hi,
            scene_lo,
            scene_hi,
            scene_grid,
            params,
            seconds,
        )
        levels: list[tuple[np.ndarray, _Entries]] = []
        pending = np.arange(len(gi))
        for level, f in enumerate(fractions):
            if level:
                failed = levels[-1][1].best < 0
                pending = pending[failed & (extra[pending] > 0)]
            if len(pending) == 0:
                break
            d = params.pad_depth + f * extra[pending]
            g_rot = grasps.rotations[gi[pending]]
            lvl_shift = (d - params.pad_depth)[:, None] * g_rot[:, :, 0]
            lvl_bases = grasps.positions[gi[pending]] + lvl_shift
            narrow = np.zeros(len(pending), dtype=bool)
            if span_tree is not None:
                t = time.perf_counter()
                spans = (
                    first_spans
                    if level == 0 and first_spans is not None
                    else gripper.pad_spans(
                        grasps.positions[gi[pending]],
                        g_rot,
                        d,
                        fit_cloud,
                        span_tree,
                        0.5 * self.dims.open_gap,
                    )
                )
                narrow = spans < params.min_width - params.pad_width_tolerance
                seconds["pad_width"] = seconds.get("pad_width", 0.0) + time.perf_counter() - t
            if taper_tree is not None:
                t = time.perf_counter()
                taper = gripper.taper_past_pads(
                    grasps.positions[gi[pending]],
                    g_rot,
                    d,
                    fit_cloud,
                    taper_tree,
                    0.5 * self.dims.open_gap,
                )
                narrow |= taper > params.max_taper
                seconds["taper"] = seconds.get("taper", 0.0) + time.perf_counter() - t
            deadline.check("planning")
            levels.append(
                (
                    pending,
                    self._plan_entries(
                        call,
                        gripper.tool_rotations(g_rot),
                        gripper.tool_positions(lvl_bases, g_rot, params.pad_depth),
                        d,
                        narrow,
                        lvl_shift,
                        lvl_bases,
                        grasps.widths[gi[pending]],
                    ),
                )
            )
        gi = gi[np.concatenate([p for p, _ in levels])]
        e = _Entries.concatenate([x for _, x in levels])
        rot, depth, shift, bases = e.rot, e.depth, e.shift, e.bases
        q, branch, flip, row_configs, best = e.q, e.branch, e.flip, e.row_configs, e.best
        reason = np.select(
            [e.narrow, ~e.has_ik, ~e.has_margin, e.failed & (~e.grip_ok | e.reached), e.failed],
            ["width", "no_ik", "joint_limits", "collision", "no_ik"],
            default="",
        )
        # per grasp: its first surviving entry (fitted before fallback), else the last entry's
        # reason (np.unique's first index of the reversed array is the last entry)
        alive = best >= 0
        first_alive = np.full(n, -1, dtype=np.int64)
        alive_rows = np.flatnonzero(alive)[::-1]
        first_alive[gi[alive_rows]] = alive_rows
        survivors = np.sort(first_alive[first_alive >= 0])
        grasp_ids, last_rev = np.unique(gi[::-1], return_index=True)
        last = len(gi) - 1 - last_rev
        dead = last[first_alive[grasp_ids] < 0]
        for name, count in zip(*np.unique(reason[dead], return_counts=True), strict=True):
            pruned[str(name)] += int(count)

        # 5. averaging
        deadline.check("collision checks")
        t = time.perf_counter()
        final_pos = bases[survivors].copy()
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
                idx = np.flatnonzero(ok_m)
                ok_m[idx] = self._gripper_clear(
                    m_rot[idx],
                    m_pos[idx],
                    obstacles,
                    region_lo,
                    region_hi,
                    scene_lo,
                    scene_hi,
                    params,
                )
                idx = np.flatnonzero(ok_m)
                ok_m[idx] = self._closing_clear(
                    m_rot[idx],
                    m_pos[idx],
                    grasps.widths[gi[survivors[moved[idx]]]],
                    scene_lo,
                    scene_hi,
                    params,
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
                        scene_grid,
                        params,
                    )
                    use = idx[ik_ok2 & clear2]
                    pick = np.flatnonzero(ik_ok2 & clear2)
                    target = moved[use]
                    final_pos[target] = mean_pos[moved[use]]
                    final_q[target] = configs2[pick]
                    averaged[target] = True
        seconds["averaging"] = time.perf_counter() - t
        deadline.check("averaging")

        # 6. utility and ranking
        a_count = params.approach_arm_samples
        q_grasp = final_q[:, a_count - 1]
        g_rot = grasps.rotations[gi[survivors]]
        # ranked on GPD's own grasp (its closing region's middle), whatever depth the pads took
        centres = final_pos - shift[survivors] + params.pad_depth * g_rot[:, :, 0]
        widths = grasps.widths[gi[survivors]]
        scores = grasps.scores if grasps.scores is not None else np.full(n, np.nan)
        # Only where it is weighted: 40 ms on a 40k-point cloud, a fifth of a plan's time.
        levers = None
        if params.utility.lever_arm > 0.0:
            t = time.perf_counter()
            levers = gravity_lever_arms(centres, g_rot[:, :, 1], cloud, params.lever_arm_voxel)
            seconds["lever_arm"] = time.perf_counter() - t
        terms = utility_terms(
            centres, g_rot[:, :, 0], widths, q_grasp, q_ref, scores[gi[survivors]], levers
        )
        util = terms.utility(params.utility)
        order = np.argsort(-util, kind="stable")
        t_rot = _flip_rot(rot[survivors], flip[final_rows])
        t_pos = gripper.tool_positions(final_pos, g_rot, params.pad_depth)
        term_arrays = [
            terms.height,
            terms.width,
            terms.approach_angle,
            terms.cspace_distance,
            terms.score_values(),
            terms.lever_arm_values(),
        ]
        plans = [
            Plan(
                grasp_index=int(gi[survivors[k]]),
                position=final_pos[k] - shift[survivors[k]],
                pad_depth=float(depth[survivors[k]]),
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


def _approach_samples(params: PlannerParams) -> np.ndarray:
    """Distances back from the grasp (m) at which the gripper is tested: 0 = at the grasp, then
    every approach_step (or a little less) to pregrasp_distance."""
    steps = int(np.ceil(params.pregrasp_distance / params.approach_step - 1e-9))
    return np.linspace(0.0, params.pregrasp_distance, steps + 1)


def _lexsort_owner_dist(owner: np.ndarray, dist: np.ndarray) -> np.ndarray:
    """np.lexsort((dist, owner)) as two stable sorts, the owner one on a small integer type
    (radix sort): the same order, in half the time."""
    by_dist = np.argsort(dist, kind="stable")
    small = np.uint16 if len(owner) == 0 or owner.max() < 65535 else np.int64
    return by_dist[np.argsort(owner[by_dist].astype(small), kind="stable")]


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
def default_planner(finger_slot_offset: float = 0.01175) -> Planner:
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
