"""The robot's sphere models placed and tested: is a gripper or arm pose clear?

Clearance holds the models (collision_model.py) of one arm and gripper, built once, and
answers for a batch of poses at a time, each against the cloud (collision.VoxelObstacles, a
grasp's closing region left out), the table and tray boxes (collision.StaticObstacles) and,
for the arm, the robot's body and itself:

- gripper_clear: the open gripper at the grasp and every approach_step back to the pre-grasp
  (gripper_sweep.py: one distance-grid lookup per cloud voxel near the swept gripper; the
  same answer as gripper_clear_spheres, which tests every sphere at every sample);
- closing_clear: the fingers closing from open to the grasp's width, against the table/tray;
- arm_clear, configs_clear: arm configurations (and, at a lift, the gripper against the
  table/tray); self-collision tests only the sphere pairs of rigid blocks whose bounding
  spheres meet (self_hits).
"""

from __future__ import annotations

import numpy as np

from services.common.gripper_geometry import FINGER_SLOT_OFFSET
from services.planner.collision import (
    ClosingRegions,
    StaticObstacles,
    spheres_hit_boxes,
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
from services.planner.kinematics import joint_frames
from services.planner.params import PlannerParams
from services.planner.robot_model import ArmModel


class Clearance:
    """The sphere models of one arm and its gripper, and the clearance tests on them."""

    def __init__(self, arm: ArmModel, finger_slot_offset: float = FINGER_SLOT_OFFSET) -> None:
        self.arm = arm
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

    # -- placement of sphere sets -------------------------------------------------------------

    def frames(self, q: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """(C, 7) configurations -> frames F0..F6 and the tool: (C, 8, 3, 3), (C, 8, 3)."""
        rots, poss = joint_frames(self.arm, q)
        t = self.arm.tool
        rots = np.concatenate([rots, (rots[:, 6] @ t[:3, :3])[:, None]], axis=1)
        poss = np.concatenate([poss, (poss[:, 6] + rots[:, 6] @ t[:3, 3])[:, None]], axis=1)
        return rots, poss

    @staticmethod
    def place_in(spheres: SphereSet, rots: np.ndarray, poss: np.ndarray) -> np.ndarray:
        """Frames from ``frames`` -> (C, S, 3) sphere centres in the base frame."""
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
        back = approach_samples(params)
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

    def gripper_clear(self, rot, pos, obstacles, region_lo, region_hi, scene_lo, scene_hi, params):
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

    def closing_clear(self, rot, pos, closed_gap, scene_lo, scene_hi, params) -> np.ndarray:
        """(G,) True where the fingers, closing from open to ``closed_gap`` (m, the grasp's
        width), stay clear of the scene boxes. gripper_clear tests the open fingers only, and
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

    def gripper_clear_spheres(
        self, rot, pos, obstacles, region_lo, region_hi, scene_lo, scene_hi, params
    ):
        """The reference for gripper_clear: every gripper sphere at every approach sample
        through VoxelObstacles.hits (what the planner did before gripper_sweep.py)."""
        g = len(pos)
        back = approach_samples(params)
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

    def arm_clear(self, q, owner, obstacles, regions, scene, params, lift):
        """(C,) True where configuration c is clear: arm links vs cloud, scene, body and self;
        at a lift also the gripper against the scene (not the cloud: it carries the object)."""
        c_count = len(q)
        margin = params.collision_margin
        rots, poss = self.frames(q)
        ss = self.place_in(self.self_set, rots, poss)  # (C, S, 3); the arm links come first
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
            gs = self.place_in(self.gripper, rots[li], poss[li])
            gh = scene.hits(gs.reshape(-1, 3), np.tile(self.gripper.radii + margin, len(li)))
            bad[li] |= gh.reshape(len(li), -1).any(axis=1)
        # the body and self
        sb = ss[:, self.body_rows].reshape(-1, 3)
        rb = np.tile(self.self_set.radii[self.body_rows] + margin, c_count)
        body_hit = self.body_grid.hits(sb, rb)
        bad |= body_hit.reshape(c_count, -1).any(axis=1)
        bad |= self.self_hits(ss, rots, poss)
        return ~bad

    def configs_clear(self, configs, owner, obstacles, regions, scene, params):
        """(R,) True where all of a row's configurations (R, A + 1, 7) are clear (the last, the
        lift, as arm_clear's ``lift``)."""
        r, k = configs.shape[:2]
        lift = np.tile(np.arange(k) == k - 1, r)
        ok = self.arm_clear(
            configs.reshape(-1, 7), np.repeat(owner, k), obstacles, regions, scene, params, lift
        )
        return ok.reshape(r, k).all(axis=1)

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

    def self_hits(self, ss: np.ndarray, rots: np.ndarray, poss: np.ndarray) -> np.ndarray:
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


def approach_samples(params: PlannerParams) -> np.ndarray:
    """Distances back from the grasp (m) at which the gripper is tested: 0 = at the grasp, then
    every approach_step (or a little less) to pregrasp_distance."""
    steps = int(np.ceil(params.pregrasp_distance / params.approach_step - 1e-9))
    return np.linspace(0.0, params.pregrasp_distance, steps + 1)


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
