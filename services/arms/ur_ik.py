"""Universal Robots' closed-form inverse kinematics: up to 8 solutions per pose, in IKFast's
spirit (no iteration), vectorized over poses.

The UR arms are 6R with joints 2-4 parallel and a wrist whose last three axes do not meet;
the standard solution (Hawkins, "Analytic inverse kinematics for the Universal Robots UR-5/
UR-10 arms", 2013) works in the arm's DH frames: the shoulder pan from the wrist centre's
offset (2 branches), the wrist's middle joint from the tool's position across it (2), the last
joint from the tool's orientation, and the three parallel joints as a planar 2-link arm (2).
The DH lengths come from the URDF's joint origins, and the chain's own forward kinematics is
checked against the DH model when a solver is built, so a URDF that is not a UR refuses here
rather than returning wrong angles. ROS-Industrial's ``base_link`` is the DH base turned by pi
about z; ``tool0`` is the DH frame 6; the joint angles are the same.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from graspd.schema.errors import InvalidArgumentError
from services.arms.urdf_chain import Chain

ALPHA = (np.pi / 2, 0.0, 0.0, np.pi / 2, -np.pi / 2, 0.0)
BASE_TURN = np.diag([-1.0, -1.0, 1.0, 1.0])  # base_link -> the DH base (and back)


@dataclass(frozen=True)
class UrLengths:
    d1: float
    a2: float
    a3: float
    d4: float
    d5: float
    d6: float

    @classmethod
    def from_chain(cls, chain: Chain) -> UrLengths:
        """The DH lengths from a UR chain (base_link -> tool0) of ur_description's layout."""
        if chain.dof != 6:
            raise InvalidArgumentError("ik", f"the UR closed form needs 6 joints, got {chain.dof}")
        o = [j.origin[:3, 3] for j in chain.joints]
        lengths = cls(
            d1=o[0][2],
            a2=-o[2][2],
            a3=-o[3][2],
            d4=o[1][1] + o[2][1] + o[4][1],
            d5=o[5][2],
            d6=float(np.linalg.norm(chain.tip[:3, 3])),
        )
        lengths.check(chain)
        return lengths

    def dh(self) -> tuple[tuple[float, ...], tuple[float, ...]]:
        return (0.0, self.a2, self.a3, 0.0, 0.0, 0.0), (
            self.d1,
            0.0,
            0.0,
            self.d4,
            self.d5,
            self.d6,
        )

    def forward(self, q: np.ndarray) -> np.ndarray:
        """(N, 4, 4) DH frame 6 in the DH base."""
        a, d = self.dh()
        q = np.atleast_2d(q)
        t = np.broadcast_to(np.eye(4), (len(q), 4, 4))
        for i in range(6):
            t = t @ _dh(q[:, i], a[i], d[i], ALPHA[i])
        return t

    def check(self, chain: Chain, tol: float = 1e-9) -> None:
        q = np.random.default_rng(0).uniform(-np.pi, np.pi, (16, 6))
        err = np.abs(chain.forward(q) - BASE_TURN @ self.forward(q)).max()
        if err > tol:
            raise InvalidArgumentError(
                "ik",
                f"the chain is not a UR arm of ur_description's layout (DH mismatch {err:.2g})",
            )


def _dh(theta: np.ndarray, a: float, d: float, alpha: float) -> np.ndarray:
    n = len(theta)
    ct, st = np.cos(theta), np.sin(theta)
    ca, sa = np.cos(alpha), np.sin(alpha)
    m = np.zeros((n, 4, 4))
    m[:, 0, 0], m[:, 0, 1], m[:, 0, 2], m[:, 0, 3] = ct, -st * ca, st * sa, a * ct
    m[:, 1, 0], m[:, 1, 1], m[:, 1, 2], m[:, 1, 3] = st, ct * ca, -ct * sa, a * st
    m[:, 2, 1], m[:, 2, 2], m[:, 2, 3] = sa, ca, d
    m[:, 3, 3] = 1.0
    return m


def _rigid_inverse(t: np.ndarray) -> np.ndarray:
    """Inverse of rigid transforms (..., 4, 4): a transpose, not a general inverse."""
    out = np.zeros_like(t)
    rt = np.swapaxes(t[..., :3, :3], -1, -2)
    out[..., :3, :3] = rt
    out[..., :3, 3] = -np.einsum("...ij,...j->...i", rt, t[..., :3, 3])
    out[..., 3, 3] = 1.0
    return out


def ur_ik(
    lengths: UrLengths, poses: np.ndarray, singular_q6: float = 0.0
) -> tuple[np.ndarray, np.ndarray]:
    """(q (N, 8, 6), valid (N, 8)) for tool0 poses (N, 4, 4) in base_link. Branch k: shoulder
    k // 4, wrist (k // 2) % 2, elbow k % 2. Angles wrapped into [-pi, pi]; where the wrist is
    singular (sin q5 = 0) q6 is ``singular_q6``. Unreachable branches are invalid (NaN)."""
    L = lengths
    t = BASE_TURN @ np.asarray(poses, dtype=np.float64)
    n = len(t)
    q = np.full((n, 8, 6), np.nan)
    r = t[:, :3, :3]
    p = t[:, :3, 3]
    p05 = p - L.d6 * r[:, :, 2]
    rho = np.hypot(p05[:, 0], p05[:, 1])
    with np.errstate(invalid="ignore", divide="ignore"):
        psi = np.arctan2(p05[:, 1], p05[:, 0])
        phi = np.arccos(np.clip(L.d4 / rho, -1.0, 1.0))
        reach1 = rho >= abs(L.d4) - 1e-12
        for s in range(2):
            q1 = psi + (phi if s == 0 else -phi) + np.pi / 2
            s1, c1 = np.sin(q1), np.cos(q1)
            c5 = (p[:, 0] * s1 - p[:, 1] * c1 - L.d4) / L.d6
            reach5 = reach1 & (np.abs(c5) <= 1.0 + 1e-9)
            for w in range(2):
                q5 = np.arccos(np.clip(c5, -1.0, 1.0)) * (1 if w == 0 else -1)
                s5 = np.sin(q5)
                singular = np.abs(s5) < 1e-10
                safe = np.where(singular, 1.0, s5)
                q6 = np.arctan2(
                    -(r[:, 0, 1] * s1 - r[:, 1, 1] * c1) / safe,
                    (r[:, 0, 0] * s1 - r[:, 1, 0] * c1) / safe,
                )
                q6 = np.where(singular, singular_q6, q6)
                a, d = L.dh()
                t01 = _dh(q1, a[0], d[0], ALPHA[0])
                t45 = _dh(q5, a[4], d[4], ALPHA[4])
                t56 = _dh(q6, a[5], d[5], ALPHA[5])
                t14 = _rigid_inverse(t01) @ t @ _rigid_inverse(t45 @ t56)
                x, y = t14[:, 0, 3], t14[:, 1, 3]
                c3 = (x * x + y * y - L.a2 * L.a2 - L.a3 * L.a3) / (2 * L.a2 * L.a3)
                reach = reach5 & (np.abs(c3) <= 1.0 + 1e-9)
                for e in range(2):
                    q3 = np.arccos(np.clip(c3, -1.0, 1.0)) * (1 if e == 0 else -1)
                    q2 = np.arctan2(y, x) - np.arctan2(L.a3 * np.sin(q3), L.a2 + L.a3 * np.cos(q3))
                    q234 = np.arctan2(t14[:, 1, 0], t14[:, 0, 0])
                    q4 = q234 - q2 - q3
                    k = 4 * s + 2 * w + e
                    sol = np.stack([q1, q2, q3, q4, q5, q6], axis=1)
                    sol = (sol + np.pi) % (2 * np.pi) - np.pi
                    q[:, k] = np.where(reach[:, None], sol, np.nan)
    return q, np.isfinite(q).all(axis=2)
