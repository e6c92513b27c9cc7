"""One IK entry point for every description: TCP poses in, every solution within limits out,
by the arm's own closed form where it has one (UR, Panda with q7 on a grid, Baxter with s0 on
a grid) and by damped least squares otherwise."""

from __future__ import annotations

import numpy as np

from services.arms.description import ArmDescription
from services.arms.numeric_ik import numeric_ik


def solve(d: ArmDescription, tcp_poses: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """(q (N, K, dof), valid (N, K)) for TCP poses (N, 4, 4) in the base frame."""
    tool = np.asarray(tcp_poses, dtype=np.float64).reshape(-1, 4, 4) @ np.linalg.inv(d.tcp)
    chain = d.chain
    if len(tool) == 0:
        return np.zeros((0, 1, chain.dof)), np.zeros((0, 1), dtype=bool)
    if d.ik == "ur":
        from services.arms.ur_ik import UrLengths, ur_ik

        q, valid = ur_ik(_cached(d, "ur", lambda: UrLengths.from_chain(chain)), tool)
        return q, valid & _within(chain, q)
    if d.ik == "panda":
        from services.arms.panda_ik import check_chain, panda_ik

        _cached(d, "panda", lambda: check_chain(chain) or True)
        grid = free_grid(chain.lower[6], chain.upper[6], d.free_joint_samples)
        return coarse_to_fine(lambda g, poses: panda_ik(chain, poses, g), tool, grid)
    if d.ik == "baxter":
        return _baxter(d, tool)
    return numeric_ik(chain, tool)


def solve_near(
    d: ArmDescription, tcp_poses: np.ndarray, q_near: np.ndarray
) -> tuple[np.ndarray, np.ndarray]:
    """(q (N, dof), found (N,)): for each TCP pose the solution nearest q_near (N, dof) on its
    branch, as a path follows it: Panda keeps q7 (its free joint), the numerical solver starts
    from q_near, UR takes the nearest of its 8."""
    q_near = np.asarray(q_near, dtype=np.float64).reshape(-1, d.chain.dof)
    n = len(q_near)
    if n == 0:
        return np.zeros((0, d.chain.dof)), np.zeros(0, dtype=bool)
    tool = np.asarray(tcp_poses, dtype=np.float64).reshape(-1, 4, 4) @ np.linalg.inv(d.tcp)
    if d.ik == "panda":
        from services.arms.panda_ik import panda_ik

        q, valid = panda_ik(d.chain, tool, q_near[:, 6:7])
    elif d.ik == "numeric":
        q, valid = numeric_ik(d.chain, tool, seeds=q_near[:, None])
    else:
        q, valid = solve(d, tcp_poses)
    dist = np.where(valid, np.abs(q - q_near[:, None]).max(axis=2), np.inf)
    k = np.argmin(dist, axis=1)
    rows = np.arange(n)
    return q[rows, k], np.isfinite(dist[rows, k])


def free_grid(lower: float, upper: float, count: int) -> np.ndarray:
    """``count`` values of a free joint, evenly inside its range (not on the limits)."""
    return np.linspace(lower, upper, count + 2)[1:-1]


def coarse_to_fine(solve_grid, poses: np.ndarray, grid: np.ndarray, coarse_every: int = 4):
    """Solve on every ``coarse_every``-th grid value first, then the rest of the grid only for
    the poses still unsolved: the same solutions for those, a quarter of the work for most."""
    n = len(poses)
    coarse = grid[::coarse_every]
    fine = np.setdiff1d(grid, coarse)
    q, valid = solve_grid(coarse, poses)
    per = q.shape[1] // len(coarse)
    out_q = np.full((n, per * len(grid), q.shape[2]), np.nan)
    out_v = np.zeros((n, per * len(grid)), dtype=bool)
    out_q[:, : q.shape[1]], out_v[:, : q.shape[1]] = q, valid
    left = np.nonzero(~valid.any(axis=1))[0]
    if len(left) and len(fine):
        q2, v2 = solve_grid(fine, poses[left])
        out_q[left, q.shape[1] :], out_v[left, q.shape[1] :] = q2, v2
    return out_q, out_v


def _within(chain, q: np.ndarray) -> np.ndarray:
    return np.all((q >= chain.lower - 1e-9) & (q <= chain.upper + 1e-9), axis=-1)


_CACHE: dict = {}


def _cached(d: ArmDescription, key: str, build):
    k = (d.name, str(d.urdf), d.base_link, d.tool_link, key)
    if k not in _CACHE:
        _CACHE[k] = build()
    return _CACHE[k]


def _baxter(d: ArmDescription, tool: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Baxter's own closed form (services/planner/ik.py), regrouped per pose. It is the one
    import of another service here, made only when Baxter's IK is asked for: Baxter's solver
    predates services/arms and the planner still runs on it."""
    from services.planner.ik import ArmIk
    from services.planner.robot_model import right_arm

    ik = _cached(d, "baxter", lambda: ArmIk(right_arm()))
    sol = ik.solve(tool[:, :3, :3], tool[:, :3, 3])
    n = len(tool)
    counts = np.bincount(sol.pose_index, minlength=n)
    k = max(1, int(counts.max(initial=0)))
    q = np.full((n, k, 7), np.nan)
    valid = np.zeros((n, k), dtype=bool)
    slot = np.arange(len(sol.pose_index)) - np.repeat(np.cumsum(counts) - counts, counts)
    q[sol.pose_index, slot] = sol.q
    valid[sol.pose_index, slot] = True
    return q, valid
