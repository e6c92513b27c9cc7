"""Grasp planning for any arm with a description (services/arms/description.py): the paper's
steps as Baxter's planner takes them (services/planner/planning.py), on the arm's own IK,
gripper and collision spheres, with the same reasons, plans and utility.

Per grasp (GPD's frame: position = the hand base, rotation columns approach a, closing b, axis
c), the TCP goes to the middle of GPD's fingers, ``pad_depth`` along a, z along a and y along b:

1. width: outside the gripper's range (or the request's, where it is narrower): WIDTH;
2. IK at the grasp: none, NO_IK; every solution within ``joint_limit_margin`` of a limit,
   JOINT_LIMITS;
3. the approach: the TCP backed off along a to the pre-grasp (``approach_arm_samples`` poses)
   and raised by ``lift_distance``, each solved nearest the previous configuration with no
   joint moving more than ``max_joint_step`` between samples: else NO_APPROACH;
4. the open gripper (two fingers at the grasp's width plus 1 cm a side, or the gripper's
   maximum, and the palm), swept from the grasp to the pre-grasp, must hold no obstacle point
   (the cloud's mean point per ``voxel_size`` cell): else GRIPPER_COLLISION (the cloud is the
   only obstacle model: the table is in it);
5. the arm's spheres (all but the wrist's last link, which the gripper model stands for) must
   clear the cloud, and the arm itself, at every sample: else ARM_COLLISION;
6. averaging: a plan moves to the mean of its similar plans where the moved grasp still solves
   near its configuration and is clear; utility as Baxter's (height, width, approach angle,
   joint travel, score) and plans best first.

Of a grasp's IK solutions, the ``max_solutions_per_grasp`` nearest the reference
configuration are tried in that order; the first that passes is planned.
"""

from __future__ import annotations

import time

import numpy as np
from scipy.spatial import cKDTree

from services.arms.collision_spheres import arm_spheres
from services.arms.description import ArmDescription
from services.planner.averaging import averaged_positions
from services.planner.inputs import GraspBatch
from services.planner.params import PlannerParams
from services.planner.planning import Plan, PlanResult, PruneReason, pruned_counts
from services.planner.utility import utility_terms

FINGER_THICKNESS = 0.01  # m, along the closing direction
PALM_THICKNESS = 0.02  # m, along the approach
OPEN_MARGIN = 0.01  # m each side: the fingers open this much wider than the grasp


def voxel_means(points: np.ndarray, size: float) -> np.ndarray:
    """The mean point of each occupied cell of a ``size`` grid: the obstacle model."""
    if len(points) == 0:
        return points
    cells = np.floor(points / size).astype(np.int64)
    cells -= cells.min(axis=0)
    span = cells.max(axis=0) + 1
    keys = (cells[:, 0] * span[1] + cells[:, 1]) * span[2] + cells[:, 2]  # one int per cell
    _, inverse, counts = np.unique(keys, return_inverse=True, return_counts=True)
    sums = np.stack([np.bincount(inverse, weights=points[:, k]) for k in range(3)], axis=1)
    return sums / counts[:, None]


def tcp_rotations(rotations: np.ndarray) -> np.ndarray:
    """GPD hand rotations (approach, closing, axis) -> TCP rotations (x = -axis, y = closing,
    z = approach)."""
    r = np.asarray(rotations)
    return np.stack([-r[:, :, 2], r[:, :, 1], r[:, :, 0]], axis=2)


def _poses(rot: np.ndarray, pos: np.ndarray) -> np.ndarray:
    t = np.zeros((len(pos), 4, 4))
    t[:, :3, :3], t[:, :3, 3], t[:, 3, 3] = rot, pos, 1.0
    return t


class ArmPlanner:
    def __init__(self, description: ArmDescription) -> None:
        self.d = description
        self.chain = description.chain
        self.spheres = arm_spheres(description)
        last = self.chain.dof - 1
        self.body = np.flatnonzero(self.spheres.frame < last)  # the wrist's last link: gripper

    # -- the parts ------------------------------------------------------------------------

    def _nearest(self, poses: np.ndarray, q_from: np.ndarray, max_step: float):
        """For each pose, the IK solution nearest q_from (N, dof) on its branch, and whether
        it is within max_step on every joint."""
        from services.arms.solvers import solve_near

        q, found = solve_near(self.d, poses, q_from)
        near = found & (np.abs(q - q_from).max(axis=1, initial=0.0) <= max_step)
        return q, near

    def _gripper_clear(self, tcp: np.ndarray, widths: np.ndarray, cloud, params) -> np.ndarray:
        """(N,) no obstacle point in the open gripper swept from the grasp to the pre-grasp."""
        g = self.d.gripper
        open_half = 0.5 * np.minimum(g.max_width_m, widths + 2 * OPEN_MARGIN)
        tip = 0.5 * g.pad_length_m
        back = tip - g.finger_depth_m
        swept_from = back - PALM_THICKNESS - params.pregrasp_distance
        half_x = 0.5 * g.pad_height_m
        palm_x = 0.5 * max(g.pad_height_m, 0.03)
        ok = np.ones(len(tcp), dtype=bool)
        if len(cloud) == 0:
            return ok
        # each grasp against the obstacle points in its swept gripper's bounding sphere only
        mid = 0.5 * (tip + swept_from)
        radius = np.sqrt(
            (0.5 * g.max_width_m + FINGER_THICKNESS) ** 2 + palm_x**2 + (tip - mid) ** 2
        )
        centres = tcp[:, :3, 3] + mid * tcp[:, :3, 2]
        near = cKDTree(cloud).query_ball_point(centres, radius, return_sorted=False)
        counts = np.array([len(v) for v in near])
        if counts.sum() == 0:
            return ok
        owner = np.repeat(np.arange(len(tcp)), counts)
        pts = cloud[np.concatenate([np.asarray(v, dtype=np.int64) for v in near])]
        t = tcp[owner]
        p = np.einsum("mj,mjk->mk", pts - t[:, :3, 3], t[:, :3, :3])
        x, y, z = np.abs(p[:, 0]), np.abs(p[:, 1]), p[:, 2]
        oh = open_half[owner]
        swept = (z >= swept_from) & (z <= tip)
        fingers = (x <= half_x) & (y >= oh) & (y <= oh + FINGER_THICKNESS)
        palm = (x <= palm_x) & (y <= oh + FINGER_THICKNESS) & (z <= back)
        hit = swept & (fingers | palm)
        ok[np.unique(owner[hit])] = False
        return ok

    def _arm_clear(self, q: np.ndarray, tree, params) -> np.ndarray:
        """(N,) the arm's body spheres clear the cloud, and the arm clears itself."""
        ok = ~self.spheres.self_collision(self.d, q)
        if tree is None or not len(self.body):
            return ok
        c = self.spheres.world(self.d, q)[:, self.body]  # (N, B, 3)
        r = self.spheres.radius[self.body] + params.collision_margin
        dist, _ = tree.query(c.reshape(-1, 3), distance_upper_bound=float(r.max()))
        hit = (dist.reshape(c.shape[:2]) <= r).any(axis=1)
        return ok & ~hit

    # -- the plan ---------------------------------------------------------------------------

    def plan(
        self,
        grasps: GraspBatch,
        cloud: np.ndarray,
        q_now: np.ndarray,
        params: PlannerParams,
        min_width: float | None = None,
        max_width: float | None = None,
    ) -> PlanResult:
        t0 = time.perf_counter()
        seconds: dict[str, float] = {}
        chain, g = self.chain, self.d.gripper
        n = len(grasps)
        reasons = np.full(n, PruneReason.PLANNED, dtype=np.int8)
        lo = g.min_width_m if min_width is None else max(g.min_width_m, min_width)
        hi = g.max_width_m if max_width is None else min(g.max_width_m, max_width)
        widths = np.asarray(grasps.widths, dtype=np.float64)
        alive = (widths >= lo) & (widths <= hi)
        reasons[~alive] = PruneReason.WIDTH
        rot = tcp_rotations(grasps.rotations)
        approach = grasps.rotations[:, :, 0]
        tcp_pos = grasps.positions + params.pad_depth * approach
        q_ref = np.asarray(params.nominal_joints if params.nominal_joints else q_now, float)
        pts = np.asarray(cloud, dtype=np.float64).reshape(-1, 3)
        pts = pts[np.isfinite(pts).all(axis=1)]
        obstacles = voxel_means(pts, params.voxel_size)
        tree = cKDTree(obstacles) if len(obstacles) else None
        t = time.perf_counter()
        idx = np.flatnonzero(alive)
        sol, valid = self.d.solve(_poses(rot[idx], tcp_pos[idx]))
        reasons[idx[~valid.any(axis=1)]] = PruneReason.NO_IK
        margin = params.joint_limit_margin
        inside = (
            np.all((sol >= chain.lower + margin) & (sol <= chain.upper - margin), axis=2) & valid
        )
        reasons[idx[valid.any(axis=1) & ~inside.any(axis=1)]] = PruneReason.JOINT_LIMITS
        seconds["ik"] = time.perf_counter() - t
        # the solutions to try, nearest the reference first
        dist = np.where(inside, np.linalg.norm(sol - q_ref, axis=2), np.inf)
        k = min(params.max_solutions_per_grasp, dist.shape[1])
        part = np.argpartition(dist, k - 1, axis=1)[:, :k] if k < dist.shape[1] else None
        if part is None:
            order = np.argsort(dist, axis=1, kind="stable")
        else:  # the k nearest, in order (cheaper than sorting every solution)
            near = np.take_along_axis(dist, part, axis=1)
            order = np.take_along_axis(part, np.argsort(near, axis=1, kind="stable"), axis=1)
        chosen = np.full((n, params.approach_arm_samples + 1, chain.dof), np.nan)
        done = np.zeros(n, dtype=bool)
        last_reason = reasons.copy()
        t = time.perf_counter()
        gripper_ok = np.zeros(n, dtype=bool)
        solvable = idx[inside.any(axis=1)]  # the others are pruned already
        gripper_ok[solvable] = self._gripper_clear(
            _poses(rot[solvable], tcp_pos[solvable]), widths[solvable], obstacles, params
        )
        seconds["collision_gripper"] = time.perf_counter() - t
        t = time.perf_counter()
        for attempt in range(order.shape[1]):
            rows = np.flatnonzero(
                ~done[idx] & np.isfinite(dist[np.arange(len(idx)), order[:, attempt]])
            )
            if len(rows) == 0:
                break
            gi = idx[rows]
            q_grasp = sol[rows, order[rows, attempt]]
            configs, ok = self._follow(q_grasp, rot[gi], tcp_pos[gi], approach[gi], params)
            last_reason[gi[~ok]] = PruneReason.NO_APPROACH
            ok &= gripper_ok[gi]
            last_reason[gi[~gripper_ok[gi]]] = PruneReason.GRIPPER_COLLISION
            check = np.flatnonzero(ok)
            if len(check):
                flat = configs[check].reshape(-1, chain.dof)
                clear = self._arm_clear(flat, tree, params).reshape(len(check), -1).all(axis=1)
                last_reason[gi[check[~clear]]] = PruneReason.ARM_COLLISION
                ok[check] = clear
            chosen[gi[ok]] = configs[ok]
            done[gi[ok]] = True
        seconds["approach_and_arm"] = time.perf_counter() - t
        pending = (reasons == PruneReason.PLANNED) & ~done
        reasons[pending] = last_reason[pending]
        reasons[done] = PruneReason.PLANNED
        surv = np.flatnonzero(done)
        t = time.perf_counter()
        final_pos = grasps.positions[surv].copy()
        averaged = np.zeros(len(surv), dtype=bool)
        neighbours = np.ones(len(surv), dtype=np.int64)
        if params.average and len(surv) > 1:
            mean_pos, neighbours = averaged_positions(
                final_pos, grasps.rotations[surv], params.average_distance, params.average_angle
            )
            moved = np.flatnonzero(neighbours > 1)
            if len(moved):
                gi = surv[moved]
                m_tcp = mean_pos[moved] + params.pad_depth * approach[gi]
                q_m, ok = self._nearest(
                    _poses(rot[gi], m_tcp), chosen[gi, -2], params.max_joint_step
                )
                configs, ok2 = self._follow(q_m, rot[gi], m_tcp, approach[gi], params)
                ok &= ok2
                k = np.flatnonzero(ok)
                ok[k] = self._gripper_clear(
                    _poses(rot[gi[k]], m_tcp[k]), widths[gi[k]], obstacles, params
                )
                k = np.flatnonzero(ok)
                if len(k):
                    flat = configs[k].reshape(-1, chain.dof)
                    ok[k] = self._arm_clear(flat, tree, params).reshape(len(k), -1).all(axis=1)
                use = moved[ok]
                final_pos[use] = mean_pos[use]
                chosen[surv[use]] = configs[ok]
                averaged[use] = True
        seconds["averaging"] = time.perf_counter() - t
        plans = self._rank(grasps, surv, final_pos, chosen, averaged, neighbours, q_ref, params)
        seconds["total"] = time.perf_counter() - t0
        return PlanResult(plans, pruned_counts(reasons), n, seconds, reasons)

    def _follow(self, q_grasp, rot, tcp_pos, approach, params):
        """Configurations (N, samples + 1, dof): pre-grasp ... grasp, then the lift; ok where
        each step stays within max_joint_step of the one before."""
        samples = params.approach_arm_samples
        n = len(q_grasp)
        configs = np.empty((n, samples + 1, self.chain.dof))
        ok = np.ones(n, dtype=bool)
        configs[:, samples - 1] = q_grasp
        q_prev = q_grasp
        for s in range(samples - 2, -1, -1):  # back from the grasp to the pre-grasp
            back = params.pregrasp_distance * (samples - 1 - s) / max(samples - 1, 1)
            q_s, within = self._nearest(
                _poses(rot, tcp_pos - back * approach), q_prev, params.max_joint_step
            )
            configs[:, s] = q_s
            ok &= within
            q_prev = q_s
        lift = tcp_pos + np.array([0.0, 0.0, params.lift_distance])
        q_l, within = self._nearest(_poses(rot, lift), q_grasp, 2 * params.max_joint_step)
        configs[:, samples] = q_l
        return configs, ok & within

    def _rank(
        self, grasps, surv, final_pos, chosen, averaged, neighbours, q_ref, params
    ) -> list[Plan]:
        if len(surv) == 0:
            return []
        samples = params.approach_arm_samples
        g_rot = grasps.rotations[surv]
        centres = final_pos + params.pad_depth * g_rot[:, :, 0]
        widths = grasps.widths[surv]
        scores = grasps.scores[surv] if grasps.scores is not None else np.full(len(surv), np.nan)
        q_grasp = chosen[surv, samples - 1]
        terms = utility_terms(centres, g_rot[:, :, 0], widths, q_grasp, q_ref, scores)
        util = terms.utility(params.utility)
        tool = self.d.tcp_poses(q_grasp) @ np.linalg.inv(self.d.tcp)
        order = np.argsort(-util, kind="stable")
        term_dicts = terms.term_dicts(order)
        return [
            Plan(
                grasp_index=int(surv[k]),
                position=final_pos[k],
                pad_depth=params.pad_depth,
                rotation=g_rot[k],
                averaged=bool(averaged[k]),
                neighbours=int(neighbours[k]),
                tool_position=tool[k, :3, 3],
                tool_rotation=tool[k, :3, :3],
                pregrasp=chosen[surv[k], 0].copy(),
                grasp=q_grasp[k].copy(),
                lift=chosen[surv[k], samples].copy(),
                width=float(widths[k]),
                score=float(scores[k]),
                utility=float(util[k]),
                terms=term_dicts[i],
            )
            for i, k in enumerate(order)
        ]
