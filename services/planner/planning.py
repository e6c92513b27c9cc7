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
   How it is made fast, with the same answers (tests/planner/test_planner_collision.py
   compares each shortcut with the direct test): the gripper's whole approach is checked at
   once against a distance grid of the swept gripper in its own frame (gripper_sweep.py);
   solutions are followed in growing chunks and tested one rank at a time, each grasp
   stopping at its first clear one (solutions.first_clear_rows); the body and the table/tray
   are distance grids too (collision.StaticObstacles); self-collision tests only the sphere
   pairs of rigid blocks whose bounding spheres meet (clearance.py).
5. Averaging (averaging.py): each surviving grasp's position becomes the mean of the similar
   survivors'. The averaged grasp is re-solved on its solution's branch and re-checked; if it
   fails, the grasp keeps its own position (Plan.averaged says which).
6. Utility (utility.py) and ranking, best first.

Planner.plan runs these as named stages over one _PlanState, in this order: _stage_inputs,
_stage_width, _stage_pad_fit, _stage_obstacles, then per pad-depth level _stage_pad_contact,
_stage_ik, _stage_joint_limits, _stage_nearest, _stage_gripper_collision,
_stage_arm_collision; then _stage_select, _stage_average and _stage_rank. Each stage that
drops entries records why (PruneReason), and PlanResult.reasons keeps one per input grasp.
"""

from __future__ import annotations

import time
from dataclasses import dataclass, field, fields
from enum import IntEnum
from functools import lru_cache

import numpy as np
from scipy.spatial import cKDTree

from services.common.deadline import NO_DEADLINE, Deadline
from services.common.gripper_geometry import FINGER_SLOT_OFFSET
from services.planner import gripper
from services.planner.averaging import averaged_positions
from services.planner.balance import gravity_lever_arms
from services.planner.clearance import Clearance
from services.planner.collision import (
    ClosingRegions,
    StaticObstacles,
    VoxelObstacles,
    points_near_boxes,
    voxel_means,
)
from services.planner.ik import ArmIk, IkParams
from services.planner.inputs import (
    GraspBatch,
    validate_cloud,
    validate_grasps,
    validate_joint_state,
)
from services.planner.params import PlannerParams
from services.planner.robot_model import ArmModel, right_arm
from services.planner.solutions import (
    check_rows,
    first_clear_rows,
    flip_rot,
    lexsort_owner_dist,
    rank_within,
    solutions_with_twins,
)
from services.planner.utility import utility_terms

PRUNE_REASONS = ("width", "no_ik", "joint_limits", "collision")
PAD_FIT_CELL = 0.005  # m, the cloud's resolution for fitting the pads
PAD_FIT_MIN_SHIFT = 0.0025  # m, the least move of the pads worth planning


class PruneReason(IntEnum):
    """Why a grasp (or an entry: a grasp at one pad depth) was not planned; each counts toward
    one of the PRUNE_REASONS the API reports (COUNTED_AS)."""

    PLANNED = 0
    WIDTH = 1  # the grasp's width is outside [min_width, max_width]
    PAD_SPAN = 2  # the pads would span less of the cloud than min_width (check_pad_width)
    TAPER = 3  # wider past the pads' ends than within them by over max_taper (check_taper)
    NO_IK = 4  # no IK solution at the grasp
    JOINT_LIMITS = 5  # every solution within joint_limit_margin of a limit at the grasp
    GRIPPER_COLLISION = 6  # the open gripper meets the cloud or table/tray, grasp to pre-grasp
    CLOSING_COLLISION = 7  # the closing fingers meet the table/tray
    NO_APPROACH = 8  # no solution follows on its branch to the pre-grasp and the lift
    ARM_COLLISION = 9  # the arm meets the cloud, table/tray, body or itself on every one tested


COUNTED_AS = {
    PruneReason.WIDTH: "width",
    PruneReason.PAD_SPAN: "width",
    PruneReason.TAPER: "width",
    PruneReason.NO_IK: "no_ik",
    PruneReason.NO_APPROACH: "no_ik",
    PruneReason.JOINT_LIMITS: "joint_limits",
    PruneReason.GRIPPER_COLLISION: "collision",
    PruneReason.CLOSING_COLLISION: "collision",
    PruneReason.ARM_COLLISION: "collision",
}


@dataclass(frozen=True)
class Plan:
    """One executable grasp. Joint vectors are (7,) radians in joint_names() order."""

    grasp_index: int  # index into the input batch
    position: np.ndarray  # (3,) hand-base centre after averaging (GPD convention), base frame
    pad_depth: float  # m along the approach from ``position`` to the pads' centre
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
    # (num_grasps,) PruneReason of each input grasp (PLANNED = 0 for those planned); a grasp
    # tried at several pad depths has its last depth's reason
    reasons: np.ndarray = field(default_factory=lambda: np.zeros(0, np.int8))


def pruned_counts(reasons: np.ndarray) -> dict[str, int]:
    """How many grasps each of the API's four counts (PRUNE_REASONS) pruned, from the finer
    reasons per grasp."""
    pruned = dict.fromkeys(PRUNE_REASONS, 0)
    values, counts = np.unique(reasons, return_counts=True)
    for value, count in zip(values, counts, strict=True):
        if value != PruneReason.PLANNED:
            pruned[COUNTED_AS[PruneReason(value)]] += int(count)
    return pruned


def _no_rows() -> np.ndarray:
    return np.zeros(0, dtype=np.int64)


@dataclass
class _Entries:
    """Entries (a grasp at one pad depth: one depth level's, or every level's) and their rows:
    the IK solutions still in play, sorted by entry then distance from the reference once
    _stage_nearest has run. An entry is alive while its reason is PLANNED."""

    grasp: np.ndarray  # (E,) index into the input batch
    rot: np.ndarray  # (E, 3, 3) tool rotation
    pos: np.ndarray  # (E, 3) tool position
    depth: np.ndarray  # (E,) pad depth
    shift: np.ndarray  # (E, 3) base moved by this along the approach
    bases: np.ndarray  # (E, 3) moved hand base
    closed_gap: np.ndarray  # (E,) where the fingers stop: the grasp's width
    reason: np.ndarray  # (E,) PruneReason
    q: np.ndarray = field(default_factory=lambda: np.zeros((0, 7)))  # (R, 7)
    owner: np.ndarray = field(default_factory=_no_rows)  # (R,) entry
    branch: np.ndarray = field(default_factory=_no_rows)  # (R,)
    flip: np.ndarray = field(default_factory=lambda: np.zeros(0, bool))  # (R,) w2 half-turn twin
    # (R, A + 1, 7) pre-grasp .. grasp, lift (zeros where not followed)
    row_configs: np.ndarray = field(default_factory=lambda: np.zeros((0, 0, 7)))
    best: np.ndarray = field(default_factory=_no_rows)  # (E,) row of the plan, -1 if none

    def __len__(self) -> int:
        return len(self.grasp)

    def drop(self, mask: np.ndarray, reason: PruneReason) -> None:
        """Record ``reason`` for the alive entries of ``mask``."""
        self.reason[mask & (self.reason == PruneReason.PLANNED)] = reason

    def take_rows(self, idx: np.ndarray) -> None:
        """Keep (and order) the rows ``idx`` (indices or a mask)."""
        self.q, self.owner = self.q[idx], self.owner[idx]
        self.branch, self.flip = self.branch[idx], self.flip[idx]

    @staticmethod
    def concatenate(parts: list[_Entries]) -> _Entries:
        """One batch (of at least one part); rows and entries renumbered."""
        e_off = np.cumsum([0] + [len(p) for p in parts[:-1]])
        r_off = np.cumsum([0] + [len(p.q) for p in parts[:-1]])
        out = {
            f.name: np.concatenate([getattr(p, f.name) for p in parts]) for f in fields(_Entries)
        }
        out["owner"] = np.concatenate([p.owner + o for p, o in zip(parts, e_off, strict=True)])
        out["best"] = np.concatenate(
            [np.where(p.best >= 0, p.best + o, -1) for p, o in zip(parts, r_off, strict=True)]
        )
        return _Entries(**out)


@dataclass
class _PlanState:
    """One plan() call: its validated inputs, then what each stage adds, in stage order."""

    grasps: GraspBatch
    cloud: np.ndarray  # (P, 3) base frame, the table's and tray's own points dropped
    q_ref: np.ndarray  # (7,) the utility's c-space distance is measured from it
    params: PlannerParams
    deadline: Deadline
    ik: ArmIk
    scene_lo: np.ndarray  # (B, 3) the table and tray boxes
    scene_hi: np.ndarray  # (B, 3)
    scene_grid: StaticObstacles
    t0: float  # perf_counter at the call's start
    seconds: dict[str, float] = field(default_factory=dict)  # stage timings
    # (N,) PruneReason per input grasp: PLANNED until a stage drops it
    reasons: np.ndarray = field(default_factory=lambda: np.zeros(0, np.int8))
    # _stage_width: the input grasps that go on
    candidates: np.ndarray = field(default_factory=_no_rows)
    # _stage_pad_fit: the cloud the pads are fitted on (5 mm cell means) and its tree, and per
    # candidate how much deeper its fitted pads are than pad_depth; the depth levels as
    # fractions of that (fitted first), the first level's pad spans if the fit measured them
    fit_cloud: np.ndarray = field(default_factory=lambda: np.zeros((0, 3)))
    fit_tree: cKDTree | None = None
    extra: np.ndarray = field(default_factory=lambda: np.zeros(0))
    fractions: list[float] = field(default_factory=lambda: [1.0])
    first_spans: np.ndarray | None = None
    # _stage_obstacles: the cloud's cubes and the closing region (tool frame) left out of them
    obstacles: VoxelObstacles | None = None
    region_lo: np.ndarray = field(default_factory=lambda: np.zeros(3))
    region_hi: np.ndarray = field(default_factory=lambda: np.zeros(3))
    # the depth levels: every entry tried, in level order
    entries: _Entries | None = None
    # _stage_select: the entry of each planned grasp, in grasp order
    survivors: np.ndarray = field(default_factory=_no_rows)
    # _stage_average, per survivor: hand base, row and configurations (A + 1, 7) of its plan
    final_pos: np.ndarray = field(default_factory=lambda: np.zeros((0, 3)))
    final_rows: np.ndarray = field(default_factory=_no_rows)
    final_q: np.ndarray = field(default_factory=lambda: np.zeros((0, 0, 7)))
    averaged: np.ndarray = field(default_factory=lambda: np.zeros(0, bool))
    neighbours: np.ndarray = field(default_factory=_no_rows)

    def add_seconds(self, key: str, since: float) -> None:
        self.seconds[key] = self.seconds.get(key, 0.0) + time.perf_counter() - since

    def result(self, plans: list[Plan]) -> PlanResult:
        self.seconds["total"] = time.perf_counter() - self.t0
        pruned = pruned_counts(self.reasons)
        return PlanResult(plans, pruned, len(self.grasps), self.seconds, self.reasons)


class Planner:
    """Holds what a plan needs that does not change between calls (models, IK constants)."""

    def __init__(
        self, arm: ArmModel | None = None, finger_slot_offset: float = FINGER_SLOT_OFFSET
    ) -> None:
        self.arm = arm or right_arm()
        self.finger_slot_offset = finger_slot_offset
        self.clearance = Clearance(self.arm, finger_slot_offset)
        self._iks: dict[IkParams, ArmIk] = {}

    def ik(self, params: IkParams) -> ArmIk:
        if params not in self._iks:
            self._iks[params] = ArmIk(self.arm, params)
        return self._iks[params]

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
        s = self._stage_inputs(grasps, cloud_points, joint_state, params, deadline)
        if not self._stage_width(s):
            return s.result([])
        self._stage_pad_fit(s)
        self._stage_obstacles(s)
        self._stage_depth_levels(s)
        self._stage_select(s)
        self._stage_average(s)
        return s.result(self._stage_rank(s))

    # -- stages, in order -------------------------------------------------------------------------

    def _stage_inputs(self, grasps, cloud_points, joint_state, params, deadline) -> _PlanState:
        """Validated inputs; the cloud without the table's and tray's own points."""
        params = params or PlannerParams()
        t0 = time.perf_counter()
        lower, upper = self.arm.lower, self.arm.upper
        grasps = validate_grasps(grasps)
        cloud = validate_cloud(cloud_points)
        scene_lo, scene_hi, scene_grid = self.clearance.scene_obstacles(params)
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
        return _PlanState(
            grasps=grasps,
            cloud=cloud,
            q_ref=q_ref,
            params=params,
            deadline=deadline,
            ik=self.ik(params.ik),
            scene_lo=scene_lo,
            scene_hi=scene_hi,
            scene_grid=scene_grid,
            t0=t0,
            reasons=np.zeros(len(grasps), dtype=np.int8),
        )

    def _stage_width(self, s: _PlanState) -> bool:
        """Step 1's width filter (WIDTH); False when no grasp is left."""
        widths, params = s.grasps.widths, s.params
        width_ok = (widths >= params.min_width) & (widths <= params.max_width)
        s.reasons[~width_ok] = PruneReason.WIDTH
        s.candidates = np.flatnonzero(width_ok)
        return len(s.candidates) > 0

    def _stage_pad_fit(self, s: _PlanState) -> None:
        """Pads fitted to what lies between the fingers (gripper.fitted_pad_depths).

        A grasp whose pads moved deeper is planned at up to pad_depth_steps depths, fitted
        first and params.pad_depth last (the deeper pads may meet the tray or what lies
        below), each level only for the grasps that failed every depth before it. An entry is
        one (grasp, depth); its base is moved along its approach by (its depth -
        params.pad_depth), so that every later step (IK, collisions, averaging, utility)
        places its pads there with the one pad_depth. A grasp keeps its first entry that
        survives; it is pruned for its last entry's reason."""
        t = time.perf_counter()
        params, grasps, gi = s.params, s.grasps, s.candidates
        s.extra = np.zeros(len(gi))
        # 5 mm cell means: a ninth of the points of a 2-sensor capture; a cell's mean lies on a
        # flat face through it, so depths and spans move by less than the cell
        s.fit_cloud, s.fit_tree = s.cloud[:0], None
        if (params.fit_pads or params.check_pad_width or params.check_taper) and len(s.cloud):
            s.fit_cloud = voxel_means(s.cloud, PAD_FIT_CELL)[0]
            s.fit_tree = cKDTree(s.fit_cloud)
        if params.fit_pads and s.fit_tree is not None:
            # a few millimetres deeper is not worth a second plan: those keep pad_depth
            fitted, s.first_spans = gripper.fitted_pad_depths(
                grasps.positions[gi],
                grasps.rotations[gi],
                s.fit_cloud,
                s.fit_tree,
                0.5 * self.clearance.dims.open_gap,
                params.pad_depth,
                max(params.pad_depth, gripper.DEEPEST_PAD_DEPTH),
                min_shift=PAD_FIT_MIN_SHIFT,
                with_spans=True,
            )
            s.extra = fitted - params.pad_depth
            # fitted, then evenly up to params.pad_depth
            s.fractions = list(np.linspace(1.0, 0.0, max(params.pad_depth_steps, 2)))
        s.seconds["pad_fit"] = time.perf_counter() - t
        s.deadline.check("the pad fit")

    def _stage_obstacles(self, s: _PlanState) -> None:
        """The cloud as voxel_size cubes, and the closing region left out of them per grasp."""
        dims = self.clearance.dims
        s.obstacles = VoxelObstacles(s.cloud, s.params.voxel_size)
        s.region_lo, s.region_hi = gripper.closing_region(
            dims.open_gap, 0.5 * s.params.voxel_size, dims.palm_z
        )

    def _stage_depth_levels(self, s: _PlanState) -> None:
        """Steps 1 (the pads' contact) to 4 at each pad depth, for the grasps that failed
        every depth before it."""
        levels: list[_Entries] = []
        pending = np.arange(len(s.candidates))
        for level, fraction in enumerate(s.fractions):
            if level:
                pending = pending[(levels[-1].best < 0) & (s.extra[pending] > 0)]
            if len(pending) == 0:
                break
            e = self._stage_pad_contact(s, level, pending, fraction)
            s.deadline.check("planning")
            self._stage_ik(s, e)
            self._stage_joint_limits(s, e)
            self._stage_nearest(s, e)
            self._stage_gripper_collision(s, e)
            self._stage_arm_collision(s, e)
            levels.append(e)
        s.entries = _Entries.concatenate(levels)

    def _stage_pad_contact(
        self, s: _PlanState, level: int, pending: np.ndarray, fraction: float
    ) -> _Entries:
        """The entries of one depth level: candidates ``pending`` with their pads ``fraction``
        of the way from pad_depth to the fitted depth. What the pads will touch must be at
        least min_width across (gripper.pad_spans: PAD_SPAN), and not narrower than what lies
        past their ends (gripper.taper_past_pads: TAPER)."""
        params, grasps = s.params, s.grasps
        gi = s.candidates[pending]
        half_gap = 0.5 * self.clearance.dims.open_gap
        depth = params.pad_depth + fraction * s.extra[pending]
        g_rot = grasps.rotations[gi]
        shift = (depth - params.pad_depth)[:, None] * g_rot[:, :, 0]
        bases = grasps.positions[gi] + shift
        reason = np.zeros(len(pending), dtype=np.int8)
        if params.check_pad_width and s.fit_tree is not None:
            t = time.perf_counter()
            spans = (
                s.first_spans
                if level == 0 and s.first_spans is not None
                else gripper.pad_spans(
                    grasps.positions[gi], g_rot, depth, s.fit_cloud, s.fit_tree, half_gap
                )
            )
            reason[spans < params.min_width - params.pad_width_tolerance] = PruneReason.PAD_SPAN
            s.add_seconds("pad_width", t)
        e = _Entries(
            grasp=gi,
            rot=gripper.tool_rotations(g_rot),
            pos=gripper.tool_positions(bases, g_rot, params.pad_depth),
            depth=depth,
            shift=shift,
            bases=bases,
            closed_gap=grasps.widths[gi],
            reason=reason,
        )
        if params.check_taper and s.fit_tree is not None:
            t = time.perf_counter()
            taper = gripper.taper_past_pads(
                grasps.positions[gi], g_rot, depth, s.fit_cloud, s.fit_tree, half_gap
            )
            e.drop(taper > params.max_taper, PruneReason.TAPER)
            s.add_seconds("taper", t)
        return e

    def _stage_ik(self, s: _PlanState, e: _Entries) -> None:
        """Step 2: every IK solution with its w2 half-turn twin (NO_IK where there is none).
        The entries pruned by the pads' contact are solved too but planned no further."""
        t = time.perf_counter()
        e.q, e.owner, e.branch, e.flip = solutions_with_twins(self.arm, s.ik, e.rot, e.pos)
        has_ik = np.bincount(e.owner, minlength=len(e)) > 0
        s.add_seconds("ik", t)
        e.drop(~has_ik, PruneReason.NO_IK)
        e.take_rows(e.reason[e.owner] == PruneReason.PLANNED)

    def _stage_joint_limits(self, s: _PlanState, e: _Entries) -> None:
        """Step 3: the solutions within joint_limit_margin of a limit go (JOINT_LIMITS where
        none is left)."""
        e.take_rows(self.arm.within_limits(e.q, s.params.joint_limit_margin))
        has_margin = np.bincount(e.owner, minlength=len(e)) > 0
        e.drop(~has_margin, PruneReason.JOINT_LIMITS)

    def _stage_nearest(self, s: _PlanState, e: _Entries) -> None:
        """Each entry's max_follow_solutions solutions nearest the reference, nearest first."""
        dist = np.linalg.norm(e.q - s.q_ref, axis=1)
        e.take_rows(lexsort_owner_dist(e.owner, dist))
        rank = rank_within(e.owner, np.ones(len(e.owner), bool))
        e.take_rows(rank < s.params.max_follow_solutions)

    def _stage_gripper_collision(self, s: _PlanState, e: _Entries) -> None:
        """Step 4, the gripper: open, from the pre-grasp to the grasp (GRIPPER_COLLISION), then
        its fingers closing to the grasp's width (CLOSING_COLLISION)."""
        t = time.perf_counter()
        params, clearance = s.params, self.clearance
        alive = np.flatnonzero(e.reason == PruneReason.PLANNED)
        if len(alive):
            clear = clearance.gripper_clear(
                e.rot[alive],
                e.pos[alive],
                s.obstacles,
                s.region_lo,
                s.region_hi,
                s.scene_lo,
                s.scene_hi,
                params,
            )
            e.reason[alive[~clear]] = PruneReason.GRIPPER_COLLISION
            opened = alive[clear]
            closing = clearance.closing_clear(
                e.rot[opened], e.pos[opened], e.closed_gap[opened], s.scene_lo, s.scene_hi, params
            )
            e.reason[opened[~closing]] = PruneReason.CLOSING_COLLISION
        s.add_seconds("collision_gripper", t)
        s.add_seconds("collision", t)  # "collision" includes the gripper's share

    def _stage_arm_collision(self, s: _PlanState, e: _Entries) -> None:
        """Step 4, the arm: each alive entry's solutions followed to the pre-grasp and the lift
        and tested in order until one is clear (its plan). NO_APPROACH where none could be
        followed, ARM_COLLISION where every one tested met something."""
        t = time.perf_counter()
        params, n = s.params, len(e)
        regions = ClosingRegions(e.rot, e.pos, s.region_lo, s.region_hi)
        rows = np.flatnonzero(e.reason[e.owner] == PruneReason.PLANNED)
        configs, ik_ok, clear = first_clear_rows(
            self.clearance,
            s.ik,
            e.rot,
            e.pos,
            e.q,
            e.branch,
            e.flip,
            e.owner,
            rows,
            n,
            s.obstacles,
            regions,
            s.scene_grid,
            params,
        )
        s.add_seconds("collision", t)
        e.best = np.full(n, -1, dtype=np.int64)
        # rows are sorted by (owner, dist): the first clear row of an entry is its best
        rev = rows[clear][::-1]
        e.best[e.owner[rev]] = rev
        e.row_configs = np.zeros((len(e.owner), params.approach_arm_samples + 1, 7))
        if len(rows):
            e.row_configs[rows] = configs
        reached = np.zeros(n, dtype=bool)
        reached[e.owner[rows[ik_ok]]] = True
        failed = e.best < 0
        e.drop(failed & reached, PruneReason.ARM_COLLISION)
        e.drop(failed, PruneReason.NO_APPROACH)

    def _stage_select(self, s: _PlanState) -> None:
        """Per grasp its first surviving entry (fitted before fallback); a grasp with none is
        pruned for its last entry's reason (np.unique's first index of the reversed array is
        the last entry)."""
        e, n = s.entries, len(s.grasps)
        alive = e.best >= 0
        first_alive = np.full(n, -1, dtype=np.int64)
        alive_rows = np.flatnonzero(alive)[::-1]
        first_alive[e.grasp[alive_rows]] = alive_rows
        s.survivors = np.sort(first_alive[first_alive >= 0])
        grasp_ids, last_rev = np.unique(e.grasp[::-1], return_index=True)
        last = len(e) - 1 - last_rev
        dead = first_alive[grasp_ids] < 0
        s.reasons[grasp_ids[dead]] = e.reason[last[dead]]

    def _stage_average(self, s: _PlanState) -> None:
        """Step 5: each survivor moved to the mean of its similar survivors where the moved
        grasp still solves on its solution's branch and is clear."""
        s.deadline.check("collision checks")
        t = time.perf_counter()
        e, params, clearance, surv = s.entries, s.params, self.clearance, s.survivors
        final_pos = e.bases[surv].copy()
        final_rows = e.best[surv]
        final_q = e.row_configs[final_rows]  # (S, A + 1, 7)
        averaged = np.zeros(len(surv), dtype=bool)
        neighbours = np.ones(len(surv), dtype=np.int64)
        if params.average and len(surv) > 1:
            g_rot = s.grasps.rotations[e.grasp[surv]]
            mean_pos, neighbours = averaged_positions(
                final_pos, g_rot, params.average_distance, params.average_angle
            )
            moved = np.flatnonzero(neighbours > 1)
            if len(moved):
                m_pos = gripper.tool_positions(mean_pos[moved], g_rot[moved], params.pad_depth)
                m_rot = e.rot[surv[moved]]
                r_m = final_rows[moved]
                q_m, ok_m = s.ik.solve_fixed_free(
                    flip_rot(m_rot, e.flip[r_m]), m_pos, e.q[r_m, 0], e.branch[r_m]
                )
                ok_m &= self.arm.within_limits(q_m, params.joint_limit_margin)
                ok_m &= np.abs(q_m - e.q[r_m]).max(axis=1) <= params.max_joint_step
                m_regions = ClosingRegions(m_rot, m_pos, s.region_lo, s.region_hi)
                idx = np.flatnonzero(ok_m)
                ok_m[idx] = clearance.gripper_clear(
                    m_rot[idx],
                    m_pos[idx],
                    s.obstacles,
                    s.region_lo,
                    s.region_hi,
                    s.scene_lo,
                    s.scene_hi,
                    params,
                )
                idx = np.flatnonzero(ok_m)
                ok_m[idx] = clearance.closing_clear(
                    m_rot[idx],
                    m_pos[idx],
                    e.closed_gap[surv[moved[idx]]],
                    s.scene_lo,
                    s.scene_hi,
                    params,
                )
                idx = np.flatnonzero(ok_m)
                if len(idx):
                    ik_ok2, clear2, configs2 = check_rows(
                        clearance,
                        s.ik,
                        flip_rot(m_rot[idx], e.flip[r_m[idx]]),
                        m_pos[idx],
                        q_m[idx],
                        e.branch[r_m[idx]],
                        idx,
                        s.obstacles,
                        m_regions,
                        s.scene_grid,
                        params,
                    )
                    use = idx[ik_ok2 & clear2]
                    pick = np.flatnonzero(ik_ok2 & clear2)
                    target = moved[use]
                    final_pos[target] = mean_pos[moved[use]]
                    final_q[target] = configs2[pick]
                    averaged[target] = True
        s.final_pos, s.final_rows, s.final_q = final_pos, final_rows, final_q
        s.averaged, s.neighbours = averaged, neighbours
        s.seconds["averaging"] = time.perf_counter() - t
        s.deadline.check("averaging")

    def _stage_rank(self, s: _PlanState) -> list[Plan]:
        """Step 6: the survivors' utility terms and plans, best first."""
        e, params, grasps, surv = s.entries, s.params, s.grasps, s.survivors
        gi = e.grasp[surv]
        q_grasp = s.final_q[:, params.approach_arm_samples - 1]
        g_rot = grasps.rotations[gi]
        # ranked on GPD's own grasp (its closing region's middle), whatever depth the pads took
        centres = s.final_pos - e.shift[surv] + params.pad_depth * g_rot[:, :, 0]
        widths = grasps.widths[gi]
        scores = grasps.scores if grasps.scores is not None else np.full(len(grasps), np.nan)
        # Only where it is weighted: 40 ms on a 40k-point cloud, a fifth of a plan's time.
        levers = None
        if params.utility.lever_arm > 0.0:
            t = time.perf_counter()
            levers = gravity_lever_arms(centres, g_rot[:, :, 1], s.cloud, params.lever_arm_voxel)
            s.seconds["lever_arm"] = time.perf_counter() - t
        terms = utility_terms(centres, g_rot[:, :, 0], widths, q_grasp, s.q_ref, scores[gi], levers)
        util = terms.utility(params.utility)
        order = np.argsort(-util, kind="stable")
        t_rot = flip_rot(e.rot[surv], e.flip[s.final_rows])
        t_pos = gripper.tool_positions(s.final_pos, g_rot, params.pad_depth)
        term_dicts = terms.term_dicts(order)
        return [
            Plan(
                grasp_index=int(gi[k]),
                position=s.final_pos[k] - e.shift[surv[k]],
                pad_depth=float(e.depth[surv[k]]),
                rotation=g_rot[k],
                averaged=bool(s.averaged[k]),
                neighbours=int(s.neighbours[k]),
                tool_position=t_pos[k],
                tool_rotation=t_rot[k],
                pregrasp=s.final_q[k, 0].copy(),
                grasp=q_grasp[k].copy(),
                lift=s.final_q[k, -1].copy(),
                width=float(widths[k]),
                score=float(scores[gi[k]]),
                utility=float(util[k]),
                terms=term_dicts[i],
            )
            for i, k in enumerate(order)
        ]


@lru_cache(maxsize=2)
def default_planner(finger_slot_offset: float = FINGER_SLOT_OFFSET) -> Planner:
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
