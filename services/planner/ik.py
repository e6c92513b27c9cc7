"""Inverse kinematics of Baxter's right arm in the spirit of IKFast: closed form per free value.

What is solved, and how (semi-analytic; no seed, no iteration over a random start):

- The redundancy is resolved as IKFast does, by a free joint sampled on a grid: right_s0, at
  ``IkParams.free_samples`` values evenly over its limits (cell centres).
- With s0 fixed the remaining six joints are solved in closed form from Baxter's geometry
  (checked on the URDF at load time by ``ArmGeometry``): the s1 and e0 axes meet at the s1
  origin S, the w0 axis passes through the e1 origin, the w2 axis passes through the w1
  origin, and the tool lies on the w2 axis. Hence, for the wrist point Q on the w0 axis level
  with the w1 origin, |Q - S| depends on e1 alone (one "a cos + b sin = k" equation, two
  roots); s1 then e0 place Q (Paden-Kahan subproblem 2: two roots, then one); and w0, w1, w2
  are the Euler angles of the remaining rotation (two roots). Up to 2 x 2 x 2 = 8 branches per
  free value. The 0.069 m s0-s1 and e0-e1 offsets are exact in these equations.
- The one offset the closed form does not absorb is the 0.010 m between the w0 and w1 axes
  (the wrist is not spherical): Q = P1 - R_w0 a with P1 the w1 origin (known from the target)
  and a the 1 cm offset, which turns with the arm. The first solve takes Q = P1 (spherical-
  wrist approximation); ``IkParams.offset_iterations`` fixed-point passes then re-solve each
  branch in closed form with Q corrected by the previous pass's R_w0 a. Each pass shrinks the
  error about 30-fold (1 cm * the forearm's turn per cm, about 1/37), so three passes leave
  well under a micrometre away from singularities.
- Every returned solution is checked against the joint limits and its remaining position
  residual (``IkParams.position_tolerance``); a branch that fails either is dropped.

All poses x free values x branches are evaluated as flat numpy arrays; branches that leave
the joint limits are compacted away stage by stage (after e1, after s1/e0, after the wrist),
so the later stages only see the survivors.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from graspd.schema.errors import InvalidArgumentError
from services.common.validation import positive, positive_int
from services.planner.robot_model import ArmModel

# "a cos + b sin = k" with |k| / hypot(a, b) up to 1 + tol still has a (clipped) root. Passes
# that still carry the w0-w1 offset error take the lenient bound: near full stretch the
# approximate Q can lie just out of reach while the true one does not. The last pass is exact.
_LENIENT = 0.1
_EXACT = 1e-9
# How much a ratio can still fall per metre the wrist point Q has yet to move (|u| / r is
# about 6 per metre for Baxter's elbow equation; 50 leaves room).
_RATIO_PER_METRE = 50.0


@dataclass(frozen=True)
class IkParams:
    # Free-joint (right_s0) grid: 26 values over its 3.40 rad range, one every 0.131 rad (7.5
    # degrees). On 10,000 random reachable poses (benchmarks/planner.py) this solves 99.57% in
    # 45 ms per 1,000 poses; 32 values: 99.68% in 56-64 ms; 48: 99.8%, 1.5x the time of 32;
    # 24: 99.4%. 26 is the fewest that keeps the 99.5% with the 50 ms target.
    free_samples: int = 26
    # Fixed-point passes for the 1 cm w0-w1 offset (see the module docstring): at least this
    # many for every branch, at most max_offset_iterations for the slow ones near full stretch.
    offset_iterations: int = 2
    max_offset_iterations: int = 12
    # A solution is returned only if its position residual is this small (the orientation is
    # met exactly by construction; tests and the benchmark check both with forward kinematics).
    position_tolerance: float = 1e-4  # metres
    # Branches within this much outside a limit survive the first (approximate) solve, since
    # the offset passes still move them; the final check uses the limits exactly.
    limit_slack: float = 0.05  # radians

    def __post_init__(self) -> None:
        positive_int(self.free_samples, "ik.free_samples")
        positive_int(self.offset_iterations, "ik.offset_iterations")
        positive_int(self.max_offset_iterations, "ik.max_offset_iterations")
        if self.max_offset_iterations < self.offset_iterations:
            raise InvalidArgumentError(
                "ik.max_offset_iterations", "must be at least ik.offset_iterations"
            )
        positive(self.position_tolerance, "ik.position_tolerance")
        if not np.isfinite(self.limit_slack) or self.limit_slack < 0:
            raise InvalidArgumentError("ik.limit_slack", "must be a non-negative number")


@dataclass(frozen=True)
class IkSolutions:
    """All solutions of a batch of poses, flat: row m solves pose ``pose_index[m]``.

    Rows are sorted by pose, then free value, then branch. The free value is q[:, 0] (s0) and
    ``branch`` (0..7) the root choice, 4 * e1 root + 2 * s1 root + wrist root: together they
    name one arm configuration, which solve_fixed_free follows along a path. ``residual`` is
    the distance (m) between where the solution puts the w1 origin and where the target needs
    it, which is the whole position error: the closed form meets the orientation exactly.
    """

    q: np.ndarray  # (M, 7) radians
    pose_index: np.ndarray  # (M,) int64
    branch: np.ndarray  # (M,) int8
    residual: np.ndarray  # (M,) metres
    num_poses: int

    def __len__(self) -> int:
        return len(self.q)

    def counts(self) -> np.ndarray:
        """(num_poses,) number of solutions per pose."""
        return np.bincount(self.pose_index, minlength=self.num_poses)


@dataclass(frozen=True)
class ArmGeometry:
    """Constants of the closed form, derived from the URDF chain (see the module docstring)."""

    arm: ArmModel
    # F0 (s0 frame before its rotation) in the base frame
    r_first: np.ndarray
    p_first: np.ndarray
    o_rot: np.ndarray  # (7, 3, 3) joint origin rotations
    o_pos: np.ndarray  # (7, 3)
    d2: float  # e0 origin along the e0 axis (s1 frame)
    b4: np.ndarray  # (3,) Q in the e1 frame (before e1 turns)
    a5: np.ndarray  # (3,) w1 origin offset perpendicular to the w0 axis (w0 frame)
    d5: float  # w1 origin along the w0 axis
    reach: float  # distance P1 -> tool along the tool's w2 axis
    tool_rot: np.ndarray  # (3, 3)
    tool_axis: np.ndarray  # (3,) w2 axis in the tool frame

    @classmethod
    def from_arm(cls, arm: ArmModel, tol: float = 1e-9) -> ArmGeometry:
        o_rot, o_pos = arm.origins[:, :3, :3], arm.origins[:, :3, 3]

        def along_axis(j: int) -> float:
            # joint j's origin lies on joint j's own axis: t = d * (R e_z)
            axis = o_rot[j][:, 2]
            d = float(o_pos[j] @ axis)
            if np.linalg.norm(o_pos[j] - d * axis) > tol:
                raise ValueError(
                    f"{arm.joint_names[j]}: origin is off its axis; closed form needs it"
                )
            return d

        d2 = along_axis(2)  # s1 and e0 axes meet
        along_axis(4)  # w0 axis passes through the e1 origin
        d6 = along_axis(6)  # w2 axis passes through the w1 origin
        t = arm.tool
        tool_axis = t[:3, :3].T @ np.array([0.0, 0.0, 1.0])
        if np.linalg.norm(t[:3, 3] - t[:3, 3][2] * np.array([0.0, 0.0, 1.0])) > tol:
            raise ValueError("tool is off the w2 axis; closed form needs it on")
        d5 = float(o_pos[5][2])
        a5 = o_pos[5] - np.array([0.0, 0.0, d5])
        b4 = o_pos[4] + d5 * o_rot[4][:, 2]
        return cls(
            arm,
            arm.base_to_first[:3, :3].copy(),
            arm.base_to_first[:3, 3].copy(),
            o_rot.copy(),
            o_pos.copy(),
            d2,
            b4,
            a5,
            d5,
            d6 + float(t[2, 3]),
            t[:3, :3].copy(),
            tool_axis,
        )


# -- vector algebra on "structure of arrays" triples (x, y, z), each (M,) -------------------
# Every quantity below is a 3-vector per candidate row, kept as three contiguous arrays: the
# chain rotations are then a few fused elementwise operations instead of batched 3 x 3
# matrix products, which numpy runs several times slower for millions of tiny matrices.

Vec = tuple[np.ndarray, np.ndarray, np.ndarray]


def _rz(v: Vec, c: np.ndarray, s: np.ndarray) -> Vec:
    """Rz(q) v."""
    return (c * v[0] - s * v[1], s * v[0] + c * v[1], v[2])


def _rz_t(v: Vec, c: np.ndarray, s: np.ndarray) -> Vec:
    """Rz(q)^T v."""
    return (c * v[0] + s * v[1], c * v[1] - s * v[0], v[2])


def _mat(m: np.ndarray, v: Vec) -> Vec:
    """Constant 3 x 3 matrix times v. Baxter's joint origins turn by multiples of 90 degrees,
    so most entries are 0 or +-1 (to 1e-11: the URDF writes 1.57079632679): those are skipped
    or added without a multiplication, which is most of this module's arithmetic saved."""
    out = []
    for row in _mat_plan(m):
        acc = None
        for j, c in row:
            if c == 1.0:
                term = v[j]
            elif c == -1.0:
                term = -v[j]
            else:
                term = c * v[j]
            acc = term if acc is None else acc + term
        out.append(np.zeros_like(v[0]) if acc is None else acc)
    return tuple(out)  # type: ignore[return-value]


_MAT_PLANS: dict[bytes, tuple] = {}


def _mat_plan(m: np.ndarray) -> tuple:
    """Per row of m, the (column, coefficient) terms _mat computes: entries within 1e-10 of 0
    left out, entries within 1e-15 of +-1 as exactly +-1. Worked out once per matrix (the
    same few joint-origin rotations every call) instead of per call."""
    key = np.ascontiguousarray(m, dtype=np.float64).tobytes()
    plan = _MAT_PLANS.get(key)
    if plan is None:
        rows = []
        for i in range(3):
            row = []
            for j in range(3):
                c = float(m[i, j])
                if abs(c) < 1e-10:
                    continue
                if abs(abs(c) - 1.0) < 1e-15:
                    c = 1.0 if c > 0 else -1.0
                row.append((j, c))
            rows.append(tuple(row))
        plan = _MAT_PLANS[key] = tuple(rows)
    return plan


def _mat_t(m: np.ndarray, v: Vec) -> Vec:
    return _mat(m.T, v)


def _take(v: Vec, idx: np.ndarray) -> Vec:
    return (v[0][idx], v[1][idx], v[2][idx])


def _roots(alpha, beta, k, sign):
    """(cos, sin) of theta with alpha cos + beta sin = k; ``sign`` (+1/-1) picks the root.

    Angles travel as (cos, sin) pairs through the passes (one sqrt here instead of atan2,
    arccos, cos and sin: the transcendental functions were most of the solver's time); angles
    are taken once at the end. Returns (c, s, ratio = |k| / hypot(alpha, beta)): a root exists
    where ratio <= 1 and k is clipped into range otherwise. A touching pair (ratio 1) gives one
    root: the -1 copy gets ratio inf, so a double root is returned once.
    """
    r2 = alpha * alpha + beta * beta
    r = np.sqrt(r2)
    ratio = np.abs(k) / r
    kc = np.minimum(np.maximum(k, -r), r)
    d = np.sqrt(np.maximum(r2 - kc * kc, 0.0)) * sign
    inv = 1.0 / r2
    c = (alpha * kc - beta * d) * inv
    s = (beta * kc + alpha * d) * inv
    if np.ndim(sign):
        ratio = np.where((sign < 0) & (ratio >= 1.0 - 1e-12), np.inf, ratio)
    return c, s, ratio


def _angle_between(ax, ay, bx, by):
    """(cos, sin) of angle(a) - angle(b) for planar vectors."""
    c = ax * bx + ay * by
    s = ay * bx - ax * by
    inv = 1.0 / np.maximum(np.sqrt(c * c + s * s), 1e-300)
    return c * inv, s * inv


def _in_range(q: np.ndarray, lo: float, hi: float, slack: float) -> np.ndarray:
    return (q >= lo - slack) & (q <= hi + slack)


def _angle(cs) -> np.ndarray:
    return np.arctan2(cs[1], cs[0])


class ArmIk:
    """IK solver for one arm model; build once (it derives the closed-form constants)."""

    def __init__(self, arm: ArmModel, params: IkParams | None = None) -> None:
        self.arm = arm
        self.geo = g = ArmGeometry.from_arm(arm)
        self.params = params or IkParams()
        # Constants of the three "alpha cos + beta sin = k" equations.
        self._a3 = g.o_pos[3] + np.array([0.0, 0.0, g.d2])
        c3 = g.o_rot[3].T @ self._a3
        b = g.b4
        self._ab3 = (c3[0] * b[0] + c3[1] * b[1], c3[1] * b[0] - c3[0] * b[1])
        self._k3_const = 0.5 * (self._a3 @ self._a3 + b @ b) + c3[2] * b[2]
        self._gaxis = g.o_rot[2][:, 2]
        c5 = g.o_rot[5].T @ np.array([0.0, 0.0, 1.0])
        h = g.o_rot[6][:, 2]
        self._h = h
        self._ab5 = (c5[0] * h[0] + c5[1] * h[1], c5[1] * h[0] - c5[0] * h[1])
        self._k5_const = c5[2] * h[2]

    def free_values(self) -> np.ndarray:
        """The s0 grid: free_samples cell centres over right_s0's limits."""
        lo, hi = self.arm.lower[0], self.arm.upper[0]
        n = self.params.free_samples
        return lo + (np.arange(n) + 0.5) * (hi - lo) / n

    def _shoulders(self, q0: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """R1b = rotation of F1 before s1 turns, and S = the s1 origin, for (K,) s0 values."""
        g = self.geo
        c, s = np.cos(q0), np.sin(q0)
        rz = np.zeros((len(q0), 3, 3))
        rz[:, 0, 0], rz[:, 0, 1], rz[:, 1, 0], rz[:, 1, 1], rz[:, 2, 2] = c, -s, s, c, 1.0
        r0 = g.r_first @ rz
        return r0 @ g.o_rot[1], g.p_first + r0 @ g.o_pos[1]

    def _targets(self, rotations, positions):
        """Per pose: P1 (w1 origin), zt (w2 axis) and xt (tool x as seen from the w2 frame)."""
        g = self.geo
        zt = rotations @ g.tool_axis
        xt = rotations @ (g.tool_rot.T @ np.array([1.0, 0.0, 0.0]))
        return positions - g.reach * zt, zt, xt

    @staticmethod
    def _to_f1(vectors: np.ndarray, r1b: np.ndarray, shift: np.ndarray | None) -> np.ndarray:
        """(N, 3) world vectors -> (N, G, 3) in each grid value's F1b frame (one BLAS call)."""
        out = (vectors @ r1b.transpose(1, 0, 2).reshape(3, -1)).reshape(len(vectors), -1, 3)
        if shift is not None:
            out -= np.einsum("gk,gki->gi", shift, r1b)
        return out

    # -- the closed form, vectorized over rows; angles as (cos, sin) --------------------------

    def _elbow(self, u: Vec, sign3):
        k3 = 0.5 * (u[0] * u[0] + u[1] * u[1] + u[2] * u[2]) - self._k3_const
        c, s, ratio = _roots(self._ab3[0], self._ab3[1], k3, sign3)
        return (c, s), ratio

    def _shoulder(self, u: Vec, cs3, sign1):
        """s1 and e0 placing Q, given e1."""
        g = self.geo
        b = g.b4
        c3, s3 = cs3
        m = _mat(g.o_rot[3], (c3 * b[0] - s3 * b[1], s3 * b[0] + c3 * b[1], np.full_like(c3, b[2])))
        vp = (m[0] + self._a3[0], m[1] + self._a3[1], m[2] + self._a3[2])
        gx, gy, gz = self._gaxis
        c1, s1, ratio = _roots(
            u[0] * gx + u[1] * gy, u[1] * gx - u[0] * gy, vp[2] - u[2] * gz, sign1
        )
        w = _mat_t(g.o_rot[2], _rz_t(u, c1, s1))
        return (c1, s1), _angle_between(w[0], w[1], vp[0], vp[1]), ratio

    def _to_f4(self, v: Vec, cs1, cs2, cs3) -> Vec:
        """F1b-frame vector -> the w0 frame before w0 turns: O4^T Rz3^T O3^T Rz2^T O2^T Rz1^T v."""
        g = self.geo
        v = _mat_t(g.o_rot[2], _rz_t(v, *cs1))
        v = _mat_t(g.o_rot[3], _rz_t(v, *cs2))
        return _mat_t(g.o_rot[4], _rz_t(v, *cs3))

    def _wrist(self, n: Vec, sign5):
        """w0 and w1 from N e_z = n, N = the rotation left for the wrist (w2: _last_joint)."""
        g = self.geo
        h = self._h
        c5, s5, ratio = _roots(self._ab5[0], self._ab5[1], n[2] - self._k5_const, sign5)
        m = _mat(g.o_rot[5], (c5 * h[0] - s5 * h[1], s5 * h[0] + c5 * h[1], np.full_like(c5, h[2])))
        return _angle_between(n[0], n[1], m[0], m[1]), (c5, s5), ratio

    def _last_joint(self, xt: Vec, cs1, cs2, cs3, cs4, cs5):
        """w2 from N e_x; nothing upstream depends on it, so only final passes compute it."""
        g = self.geo
        nx = self._to_f4(xt, cs1, cs2, cs3)
        col = _mat_t(g.o_rot[6], _rz_t(_mat_t(g.o_rot[5], _rz_t(nx, *cs4)), *cs5))
        return _angle_between(col[0], col[1], 1.0, 0.0)

    def _offset_f1(self, cs1, cs2, cs3, cs4) -> Vec:
        """The w1 origin's 1 cm offset from the w0 axis, R_w0 a5, in the F1b frame."""
        g = self.geo
        a = g.a5
        c4, s4 = cs4
        v = (c4 * a[0] - s4 * a[1], s4 * a[0] + c4 * a[1], np.full_like(c4, a[2]))
        v = _rz(_mat(g.o_rot[4], v), *cs3)
        v = _rz(_mat(g.o_rot[3], v), *cs2)
        return _rz(_mat(g.o_rot[2], v), *cs1)

    def _pass(self, u: Vec, zt: Vec, signs):
        """One closed-form pass for fixed branches: ((cos, sin) of q1..q5, worst ratio)."""
        sign3, sign1, sign5 = signs
        cs3, r3 = self._elbow(u, sign3)
        cs1, cs2, r1 = self._shoulder(u, cs3, sign1)
        cs4, cs5, r5 = self._wrist(self._to_f4(zt, cs1, cs2, cs3), sign5)
        return [cs1, cs2, cs3, cs4, cs5], np.maximum(np.maximum(r3, r1), r5)

    def _refine(self, u0: Vec, zt: Vec, xt: Vec, signs, cs):
        """Offset passes (module docstring). At least ``offset_iterations`` passes, then a row
        stops once its residual is within tolerance; rows still off after
        ``max_offset_iterations`` (slow convergence near full stretch) are dropped, as are rows
        out of reach by more than the offset still to correct could explain.
        Returns q1..q6 (radians, (M, 6)), ok (M,) and the position residual (M,) in metres."""
        m = len(u0[0])
        out_c = np.zeros((6, m))
        out_s = np.zeros((6, m))
        ok_out = np.zeros(m, dtype=bool)
        res_out = np.full(m, np.inf)
        off = self._offset_f1(*cs[:4])
        tol = self.params.position_tolerance
        # The first passes run on every row without bookkeeping; nearly all still move.
        for _ in range(self.params.offset_iterations - 1):
            cs, _ = self._pass((u0[0] - off[0], u0[1] - off[1], u0[2] - off[2]), zt, signs)
            off = self._offset_f1(*cs[:4])
        active = np.arange(m)
        for i in range(self.params.offset_iterations - 1, self.params.max_offset_iterations):
            u = (u0[0] - off[0], u0[1] - off[1], u0[2] - off[2])
            cs, ratio = self._pass(u, zt, signs)
            new = self._offset_f1(*cs[:4])
            residual = np.sqrt(
                (new[0] - off[0]) ** 2 + (new[1] - off[1]) ** 2 + (new[2] - off[2]) ** 2
            )
            ok = (ratio <= 1.0 + _EXACT) & (residual <= tol)
            done = ratio > 1.0 + np.minimum(_LENIENT, _EXACT + _RATIO_PER_METRE * residual)
            if i + 1 >= self.params.offset_iterations:
                done |= ok
            if i + 1 == self.params.max_offset_iterations:
                done[:] = True
            idx = active[done]
            fin = [(c[done], sn[done]) for c, sn in cs]
            fin.append(self._last_joint(_take(xt, done), *fin))
            for j in range(6):
                out_c[j, idx] = fin[j][0]
                out_s[j, idx] = fin[j][1]
            ok_out[idx] = ok[done]
            res_out[idx] = residual[done]
            if done.all():
                break
            rest = np.flatnonzero(~done)
            active = active[rest]
            u0, zt, xt, off = (_take(v, rest) for v in (u0, zt, xt, new))
            signs = tuple(sg[rest] for sg in signs)
            cs = [(c[rest], sn[rest]) for c, sn in cs]
        return np.arctan2(out_s, out_c).T, ok_out, res_out

    # -- public entry points ------------------------------------------------------------------

    def solve(self, rotations: np.ndarray, positions: np.ndarray) -> IkSolutions:
        """All solutions within limits for (N, 3, 3) tool rotations and (N, 3) positions.

        Tool = the ``right_gripper`` link in the base frame. Deterministic: same input, same
        rows in the same order.
        """
        with np.errstate(divide="ignore", invalid="ignore"):
            return self._solve(rotations, positions)

    def _solve(self, rotations: np.ndarray, positions: np.ndarray) -> IkSolutions:
        r_all = np.asarray(rotations, dtype=np.float64).reshape(-1, 3, 3)
        p_all = np.asarray(positions, dtype=np.float64).reshape(-1, 3)
        n = len(p_all)
        free = self.free_values()
        gn = len(free)
        lo, hi, slack = self.arm.lower, self.arm.upper, self.params.limit_slack
        r1b, s = self._shoulders(free)
        p1, zt, xt = self._targets(r_all, p_all)
        # (N, G, 3) in each free value's F1b frame, flattened to rows (pose-major).
        u_all = self._to_f1(p1, r1b, s).reshape(-1, 3).T
        zt_all = self._to_f1(zt, r1b, None).reshape(-1, 3).T
        xt_all = self._to_f1(xt, r1b, None).reshape(-1, 3).T

        # Stage 1: e1, two roots, on the spherical-wrist first pass (Q = P1).
        row = np.repeat(np.arange(n * gn), 2)
        sign3 = np.tile([1.0, -1.0], n * gn)
        u = tuple(np.repeat(u_all[i], 2) for i in range(3))
        cs3, ratio = self._elbow(u, sign3)
        keep = np.flatnonzero(
            (ratio <= 1.0 + _LENIENT) & _in_range(_angle(cs3), lo[3], hi[3], slack)
        )
        row, sign3 = row[keep], sign3[keep]
        cs3 = (cs3[0][keep], cs3[1][keep])

        # Stage 2: s1 (two roots) and e0.
        row = np.repeat(row, 2)
        sign3 = np.repeat(sign3, 2)
        sign1 = np.tile([1.0, -1.0], len(row) // 2)
        cs3 = (np.repeat(cs3[0], 2), np.repeat(cs3[1], 2))
        u = _take(u_all, row)
        cs1, cs2, ratio = self._shoulder(u, cs3, sign1)
        ok = (ratio <= 1.0 + _LENIENT) & _in_range(_angle(cs1), lo[1], hi[1], slack)
        ok &= _in_range(_angle(cs2), lo[2], hi[2], slack)
        keep = np.flatnonzero(ok)
        row, sign3, sign1 = row[keep], sign3[keep], sign1[keep]
        cs = [(c[keep], sn[keep]) for c, sn in (cs1, cs2, cs3)]

        # Stage 3: the wrist, two roots.
        row = np.repeat(row, 2)
        sign3, sign1 = np.repeat(sign3, 2), np.repeat(sign1, 2)
        sign5 = np.tile([1.0, -1.0], len(row) // 2)
        cs = [(np.repeat(c, 2), np.repeat(sn, 2)) for c, sn in cs]
        ztr = _take(zt_all, row)
        cs4, cs5, ratio = self._wrist(self._to_f4(ztr, *cs), sign5)
        ok = ratio <= 1.0 + _LENIENT
        for j, csj in ((4, cs4), (5, cs5)):
            ok &= _in_range(_angle(csj), lo[j], hi[j], slack)
        keep = np.flatnonzero(ok)
        row = row[keep]
        signs = (sign3[keep], sign1[keep], sign5[keep])
        cs = [(c[keep], sn[keep]) for c, sn in (*cs, cs4)]

        # Offset passes, then the exact checks.
        angles, ok, residual = self._refine(
            _take(u_all, row), _take(ztr, keep), _take(xt_all, row), signs, cs
        )
        pose, gi = row // gn, row % gn
        q = np.concatenate([free[gi][:, None], angles], axis=1)
        branch = (
            4 * (signs[0] < 0).astype(np.int8)
            + 2 * (signs[1] < 0).astype(np.int8)
            + (signs[2] < 0).astype(np.int8)
        )
        good = ok & self.arm.within_limits(q)
        return IkSolutions(q[good], pose[good], branch[good], residual[good], n)

    def solve_fixed_free(
        self,
        rotations: np.ndarray,
        positions: np.ndarray,
        free_value: np.ndarray,
        branch: np.ndarray,
    ) -> tuple[np.ndarray, np.ndarray]:
        """One solution per pose for a given s0 and branch (to follow one arm configuration
        along a path). Returns (q (N, 7), ok (N,)): ok is False where that branch has no
        solution within the limits and the tolerance."""
        r_t = np.asarray(rotations, dtype=np.float64).reshape(-1, 3, 3)
        p_t = np.asarray(positions, dtype=np.float64).reshape(-1, 3)
        q0 = np.asarray(free_value, dtype=np.float64).reshape(-1)
        br = np.asarray(branch).reshape(-1).astype(np.int64)
        signs = tuple(np.where((br >> bit) & 1, -1.0, 1.0) for bit in (2, 1, 0))
        r1b, s = self._shoulders(q0)
        p1, zt, xt = self._targets(r_t, p_t)
        u0, ztf, xtf = (tuple(np.einsum("mki,mk->im", r1b, v)) for v in (p1 - s, zt, xt))
        cs, _ = self._pass(u0, ztf, signs)
        angles, ok, _ = self._refine(u0, ztf, xtf, signs, cs[:4])
        q = np.concatenate([q0[:, None], angles], axis=1)
        return q, ok & self.arm.within_limits(q)
