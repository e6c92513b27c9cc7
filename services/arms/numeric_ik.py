"""Inverse kinematics for any chain: damped least squares, vectorized over poses and seeds, so
that a user's arm works with no code of its own.

Each pose starts from ``seeds`` joint vectors (a fixed grid over the joint ranges, the same for
every pose, so a run replays exactly), and every start takes Levenberg-style steps
dq = J^T (J J^T + lambda^2 I)^-1 e on the 6-vector error e (position; orientation as the
rotation vector of R_target R^T), clipped to the joint limits, until it is within tolerance or
out of iterations. Starts that converge are kept (at most ``max_solutions`` distinct ones per
pose, best first). Deterministic: no random numbers at solve time.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from services.arms.urdf_chain import Chain


@dataclass(frozen=True)
class NumericIkParams:
    seeds: int = 16
    iterations: int = 80
    damping: float = 0.05
    max_step_rad: float = 0.4
    position_tol_m: float = 1e-4
    rotation_tol_rad: float = 1e-3
    max_solutions: int = 4
    grid_seed: int = 0  # the seed grid's quasi-random sequence: fixed, not drawn at solve time


def rotation_vectors(r: np.ndarray) -> np.ndarray:
    """(N, 3) axis * angle of rotation matrices (N, 3, 3)."""
    cos = np.clip((np.trace(r, axis1=1, axis2=2) - 1.0) / 2.0, -1.0, 1.0)
    angle = np.arccos(cos)
    w = np.stack([r[:, 2, 1] - r[:, 1, 2], r[:, 0, 2] - r[:, 2, 0], r[:, 1, 0] - r[:, 0, 1]], 1)
    s = np.sin(angle)
    small = s < 1e-6
    out = np.where(small[:, None], 0.5 * w, w * (angle / np.where(small, 1.0, 2.0 * s))[:, None])
    # near pi the antisymmetric part vanishes: take the axis from the symmetric part
    near_pi = angle > np.pi - 1e-3
    if near_pi.any():
        rs = r[near_pi]
        b = (rs + np.transpose(rs, (0, 2, 1))) / 2.0 - np.eye(3) * (
            (np.trace(rs, axis1=1, axis2=2)[:, None, None] - 1) / 2
        )
        col = np.argmax(np.linalg.norm(b, axis=1), axis=1)
        axis = b[np.arange(len(b)), :, col]
        axis /= np.linalg.norm(axis, axis=1, keepdims=True)
        sign = np.sign(np.einsum("ni,ni->n", axis, w[near_pi]))
        sign[sign == 0] = 1.0
        out[near_pi] = axis * (sign * angle[near_pi])[:, None]
    return out


def seed_grid(chain: Chain, count: int, grid_seed: int = 0) -> np.ndarray:
    """(count, dof) starts spread over the joint ranges (a Halton sequence; the first is the
    middle of every range)."""
    lo, hi = chain.lower, chain.upper
    primes = [2, 3, 5, 7, 11, 13, 17, 19, 23, 29, 31, 37][: chain.dof]
    u = np.empty((count, chain.dof))
    for k, b in enumerate(primes):
        for i in range(count):
            f, x, n = 1.0, 0.0, i + grid_seed
            while n > 0:
                f /= b
                x += f * (n % b)
                n //= b
            u[i, k] = x
    u[0] = 0.5
    return lo + u * (hi - lo)


def pose_error(current: np.ndarray, target: np.ndarray) -> np.ndarray:
    """(N, 6): target position minus current, and the rotation vector from current to target."""
    dp = target[:, :3, 3] - current[:, :3, 3]
    dr = rotation_vectors(target[:, :3, :3] @ np.transpose(current[:, :3, :3], (0, 2, 1)))
    return np.concatenate([dp, dr], axis=1)


def numeric_ik(
    chain: Chain,
    poses: np.ndarray,
    params: NumericIkParams | None = None,
    seeds: np.ndarray | None = None,
) -> tuple[np.ndarray, np.ndarray]:
    """(q (N, max_solutions, dof), valid (N, max_solutions)) for tip poses (N, 4, 4), from
    ``seeds`` (S, dof) for every pose (default: the grid) or (N, S, dof) per pose."""
    p = params or NumericIkParams()
    poses = np.asarray(poses, dtype=np.float64)
    n, dof = len(poses), chain.dof
    starts = seed_grid(chain, p.seeds, p.grid_seed) if seeds is None else np.asarray(seeds)
    if starts.ndim == 3:  # (n, s, dof): starts of each pose's own (a path's previous point)
        s = starts.shape[1]
        q = starts.reshape(n * s, dof).astype(np.float64)
    else:
        s = len(starts)
        q = np.tile(starts, (n, 1))  # (n * s, dof), pose-major
    target = np.repeat(poses, s, axis=0)
    lo, hi = chain.lower, chain.upper
    active = np.ones(n * s, dtype=bool)
    lam2 = p.damping**2
    for _ in range(p.iterations):
        idx = np.nonzero(active)[0]
        if len(idx) == 0:
            break
        tip, jac = chain.jacobian(q[idx])
        e = pose_error(tip, target[idx])
        done = (np.linalg.norm(e[:, :3], axis=1) < p.position_tol_m) & (
            np.linalg.norm(e[:, 3:], axis=1) < p.rotation_tol_rad
        )
        active[idx[done]] = False
        idx, jac, e = idx[~done], jac[~done], e[~done]
        if len(idx) == 0:
            break
        jjt = jac @ np.transpose(jac, (0, 2, 1)) + lam2 * np.eye(6)
        dq = np.einsum("nji,nj->ni", jac, np.linalg.solve(jjt, e[:, :, None])[:, :, 0])
        big = np.abs(dq).max(axis=1, keepdims=True)
        dq *= np.minimum(1.0, p.max_step_rad / np.maximum(big, 1e-12))
        q[idx] = np.clip(q[idx] + dq, lo, hi)
    tip = chain.forward(q)
    e = pose_error(tip, target)
    pos, rot = np.linalg.norm(e[:, :3], axis=1), np.linalg.norm(e[:, 3:], axis=1)
    ok = (pos < p.position_tol_m * 2) & (rot < p.rotation_tol_rad * 2)
    cost = np.where(ok, pos + 0.1 * rot, np.inf).reshape(n, s)
    q = q.reshape(n, s, dof)
    order = np.argsort(cost, axis=1, kind="stable")
    out = np.full((n, p.max_solutions, dof), np.nan)
    valid = np.zeros((n, p.max_solutions), dtype=bool)
    for i in range(n):  # distinct solutions only (starts that met in one place count once)
        kept: list[np.ndarray] = []
        for j in order[i]:
            if not np.isfinite(cost[i, j]) or len(kept) == p.max_solutions:
                break
            if all(np.abs(q[i, j] - k).max() > 1e-3 for k in kept):
                kept.append(q[i, j])
        for k, sol in enumerate(kept):
            out[i, k], valid[i, k] = sol, True
    return out, valid
