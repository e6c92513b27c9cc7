"""Franka Panda's closed-form inverse kinematics with the last joint free, in IKFast's spirit
(as Baxter's s0 is free in services/planner/ik.py): for each value of q7 on a grid, up to 8
solutions, no iteration, vectorized over poses and grid values.

The geometry (URDF frames of example-robot-data's panda.urdf; checked against the chain when a
solver is built): joints 1-3 meet at the shoulder O2 (0, 0, 0.333); the points O2, O3, O4 and
O5 lie in one plane, the arm plane, whose normal is joint 4's axis; joint 6's origin O6 is O5.
Given the tool pose and q7, link 6's pose is known: O5 = O6, and joint 6's axis is -y5.

1. |O2 O5| depends on q4 alone (the triangle O2-O4-O5 in the arm plane): two roots.
2. The arm plane turns about the line O2 O5 by an angle psi; joint 5's axis z5 lies in the plane
   at a fixed angle to O2 O5 (given q4) and must be perpendicular to y5: a cos psi + b sin psi
   = c, two roots. The plane and q4 then give link 3's and link 5's orientations.
3. q1, q2 from joint 3's axis (two branches, q2 of either sign), q3, q5, q6 from the relative
   rotations.

Every candidate is checked by forward kinematics and kept only within the joint limits.
"""

from __future__ import annotations

import numpy as np

from graspd.schema.errors import InvalidArgumentError
from services.arms.urdf_chain import Chain, rpy_matrix

D3, A3, D5, A7 = 0.316, 0.0825, 0.384, 0.088  # the URDF's offsets (checked in check_chain)
SHOULDER_Z = 0.333


def _rx(angle: float) -> np.ndarray:
    return rpy_matrix(angle, 0.0, 0.0)


RX_P = _rx(np.pi / 2)  # joint 7's origin rotation


def _rz(q: np.ndarray) -> np.ndarray:
    c, s = np.cos(q), np.sin(q)
    m = np.zeros((*q.shape, 3, 3))
    m[..., 0, 0], m[..., 0, 1], m[..., 1, 0], m[..., 1, 1], m[..., 2, 2] = c, -s, s, c, 1.0
    return m


def _dot(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    return np.einsum("...i,...i", a, b)


def check_chain(chain: Chain) -> None:
    """Refuse a chain that is not the Panda's layout (its offsets and axes)."""
    want = [
        ((0, 0, SHOULDER_Z), (0, 0, 0)),
        ((0, 0, 0), (-np.pi / 2, 0, 0)),
        ((0, -D3, 0), (np.pi / 2, 0, 0)),
        ((A3, 0, 0), (np.pi / 2, 0, 0)),
        ((-A3, D5, 0), (-np.pi / 2, 0, 0)),
        ((0, 0, 0), (np.pi / 2, 0, 0)),
        ((A7, 0, 0), (np.pi / 2, 0, 0)),
    ]
    if chain.dof != 7:
        raise InvalidArgumentError("ik", f"the Panda closed form needs 7 joints, got {chain.dof}")
    for j, (xyz, rpy) in zip(chain.joints, want, strict=True):
        t = np.eye(4)
        t[:3, :3], t[:3, 3] = rpy_matrix(*rpy), xyz
        if np.abs(j.origin - t).max() > 1e-6 or np.abs(j.axis - (0, 0, 1)).max() > 1e-9:
            raise InvalidArgumentError("ik", f"joint {j.name} is not the Panda's: no closed form")


def panda_ik(chain: Chain, poses: np.ndarray, q7: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """(q (N, G * 8, 7), valid) for tip poses (N, 4, 4) of ``chain`` (panda_link0 -> its tip),
    one block of 8 candidates per q7 value: q7 (G,) for every pose, or (N, G) per pose (a
    path that keeps each pose's q7)."""
    poses = np.asarray(poses, dtype=np.float64)
    n = len(poses)
    q7 = np.asarray(q7, dtype=np.float64)
    if q7.ndim == 1:  # one grid for every pose
        q7 = np.broadcast_to(q7, (n, len(q7)))
    g = q7.shape[1]
    # link 7's pose, then link 6's for each q7: (n, g, 4, 4); link 7 -> 6 is rigid, so its
    # inverse is a transpose
    l7 = poses @ np.linalg.inv(chain.tip)
    inv_j7 = np.zeros((n, g, 4, 4))
    r67_t = np.swapaxes(RX_P @ _rz(q7), -1, -2)
    inv_j7[..., :3, :3] = r67_t
    inv_j7[..., :3, 3] = -r67_t @ np.array([A7, 0.0, 0.0])
    inv_j7[..., 3, 3] = 1.0
    l6 = l7[:, None] @ inv_j7
    r6, o5 = l6[..., :3, :3], l6[..., :3, 3]
    x6, y5 = r6[..., :, 0], -r6[..., :, 2]
    v = o5 - np.array([0.0, 0.0, SHOULDER_Z])
    dist = np.linalg.norm(v, axis=-1)
    u = v / np.maximum(dist, 1e-12)[..., None]
    # |O2 O5|^2 = k0 + kc cos q4 + ks sin q4 (in-plane coordinates along x3, z3)
    # O2O5 = (A3 - A3 c4 - D5 s4, D3 - A3 s4 + D5 c4)
    k0 = 2 * A3**2 + D3**2 + D5**2
    kc = -2 * A3**2 + 2 * D3 * D5
    ks = -2 * A3 * D5 - 2 * A3 * D3
    amp = np.hypot(kc, ks)
    base = np.arctan2(ks, kc)
    cos_d = (dist**2 - k0) / amp
    # a fixed direction not along u, for the plane's angle psi
    ref = np.where(np.abs(u[..., 2:3]) < 0.9, np.array([0.0, 0.0, 1.0]), np.array([1.0, 0.0, 0.0]))
    n0 = np.cross(u, ref)
    n0 /= np.linalg.norm(n0, axis=-1, keepdims=True)
    n1 = np.cross(u, n0)
    out = np.full((n, g, 8, 7), np.nan)
    lower, upper = chain.lower, chain.upper
    with np.errstate(invalid="ignore", divide="ignore"):
        for a in range(2):
            q4 = base + (1 if a == 0 else -1) * np.arccos(np.clip(cos_d, -1, 1))
            q4 = (q4 + np.pi) % (2 * np.pi) - np.pi
            ok4 = np.abs(cos_d) <= 1.0
            c4, s4 = np.cos(q4), np.sin(q4)
            vx, vz = A3 - A3 * c4 - D5 * s4, D3 - A3 * s4 + D5 * c4
            tv = np.arctan2(vz, vx)
            ct, st = np.cos(tv), np.sin(tv)
            p = -s4 * ct + c4 * st  # z5 = p u + r m
            r = s4 * st + c4 * ct
            aa, bb, cc = -_dot(n1, y5), _dot(n0, y5), -p * _dot(u, y5) / r
            amp2 = np.hypot(aa, bb)
            for b in range(2):
                psi = np.arctan2(bb, aa) + (1 if b == 0 else -1) * np.arccos(
                    np.clip(cc / amp2, -1, 1)
                )
                okp = ok4 & (np.abs(cc) <= amp2)
                cps, sps = np.cos(psi)[..., None], np.sin(psi)[..., None]
                nrm = cps * n0 + sps * n1
                m = -cps * n1 + sps * n0
                x3 = ct[..., None] * u - st[..., None] * m
                z3 = st[..., None] * u + ct[..., None] * m
                z5 = p[..., None] * u + r[..., None] * m
                x5 = np.cross(y5, z5)
                x4 = c4[..., None] * x3 + s4[..., None] * z3
                # link 5 -> 6 and link 4 -> 5 about z: q = atan2(row 1, row 0) of the relative
                # rotation, each row a dot product (the joint origins' Rx(+-pi/2) columns are axes)
                q5 = np.arctan2(-_dot(nrm, x5), _dot(x4, x5))
                q6 = np.arctan2(_dot(z5, x6), _dot(x5, x6))
                for c in range(2):
                    q2 = np.arccos(np.clip(z3[..., 2], -1, 1)) * (1 if c == 0 else -1)
                    q1 = np.arctan2(z3[..., 1], z3[..., 0]) + (0.0 if c == 0 else np.pi)
                    q1 = (q1 + np.pi) % (2 * np.pi) - np.pi
                    c1, s1, c2, s2 = np.cos(q1), np.sin(q1), np.cos(q2), np.sin(q2)
                    x2 = np.stack([c1 * c2, s1 * c2, -s2], axis=-1)
                    z2 = np.stack([-s1, c1, np.zeros_like(c1)], axis=-1)
                    q3 = np.arctan2(_dot(z2, x3), _dot(x2, x3))
                    sol = np.stack([q1, q2, q3, q4, q5, q6, np.broadcast_to(q7, q1.shape)], -1)
                    out[:, :, 4 * a + 2 * b + c] = np.where(okp[..., None], sol, np.nan)
    out = out.reshape(n, g * 8, 7)
    # q6's range runs past pi (-0.0175 .. 3.7525): its angle may need 2 pi added
    q6 = out[..., 5]
    out[..., 5] = np.where(q6 < lower[5], q6 + 2 * np.pi, q6)
    valid = np.all((out >= lower - 1e-9) & (out <= upper + 1e-9), axis=-1)  # NaN: False
    # the closed form is exact where a branch exists; forward kinematics confirms it (on the
    # candidates within limits only: the check costs more than the solution)
    pose_of, cand = np.nonzero(valid)
    if len(pose_of):
        err = chain.forward(out[pose_of, cand])[:, :3, :] - poses[pose_of, :3, :]
        valid[pose_of, cand] = np.abs(err).reshape(len(err), -1).max(axis=1) < 1e-6
    return out, valid
