"""A serial chain read from a URDF (xml.etree: no ROS, no pinocchio), with batched forward
kinematics in numpy.

The chain runs from ``base_link`` to ``tip_link`` through the joints the URDF names; fixed
joints between moving ones fold into the next moving joint's origin, and those after the last
into the tip's. A revolute or continuous joint turns about its axis, a prismatic one slides
along it (URDF semantics: child frame = parent frame @ origin @ motion(q)). Frames in metres,
angles in radians.
"""

from __future__ import annotations

import math
import xml.etree.ElementTree as ET
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from graspd.schema.errors import InvalidArgumentError

MOVING = ("revolute", "continuous", "prismatic")


def rpy_matrix(roll: float, pitch: float, yaw: float) -> np.ndarray:
    """URDF's fixed-axis roll-pitch-yaw: Rz(yaw) @ Ry(pitch) @ Rx(roll)."""
    cr, sr, cp, sp = math.cos(roll), math.sin(roll), math.cos(pitch), math.sin(pitch)
    cy, sy = math.cos(yaw), math.sin(yaw)
    return np.array(
        [
            [cy * cp, cy * sp * sr - sy * cr, cy * sp * cr + sy * sr],
            [sy * cp, sy * sp * sr + cy * cr, sy * sp * cr - cy * sr],
            [-sp, cp * sr, cp * cr],
        ]
    )


def _origin(el: ET.Element | None) -> np.ndarray:
    t = np.eye(4)
    if el is None:
        return t
    xyz = [float(v) for v in el.get("xyz", "0 0 0").split()]
    rpy = [float(v) for v in el.get("rpy", "0 0 0").split()]
    t[:3, :3] = rpy_matrix(*rpy)
    t[:3, 3] = xyz
    return t


@dataclass(frozen=True)
class ChainJoint:
    name: str
    kind: str  # revolute, continuous or prismatic
    origin: np.ndarray  # (4, 4): the previous moving joint's child frame -> this joint at q=0
    axis: np.ndarray  # (3,) unit, in this joint's frame
    lower: float
    upper: float
    velocity: float  # rad/s (m/s for prismatic); inf when the URDF gives none
    child: str  # the child link's name


@dataclass(frozen=True)
class Chain:
    """base_link -> joints -> tip_link. ``tip``: the last moving joint's child frame -> tip."""

    base_link: str
    tip_link: str
    joints: tuple[ChainJoint, ...]
    tip: np.ndarray

    @property
    def dof(self) -> int:
        return len(self.joints)

    @property
    def names(self) -> list[str]:
        return [j.name for j in self.joints]

    @property
    def lower(self) -> np.ndarray:
        return np.array([j.lower for j in self.joints])

    @property
    def upper(self) -> np.ndarray:
        return np.array([j.upper for j in self.joints])

    @property
    def velocity(self) -> np.ndarray:
        return np.array([j.velocity for j in self.joints])

    def frames(self, q: np.ndarray) -> np.ndarray:
        """(N, dof + 1, 4, 4): each moving joint's child frame, then the tip, in the base frame,
        for joint vectors q (N, dof)."""
        q = np.atleast_2d(np.asarray(q, dtype=np.float64))
        if q.shape[1] != self.dof:
            raise ValueError(f"q has {q.shape[1]} joints, the chain {self.dof}")
        n = len(q)
        out = np.empty((n, self.dof + 1, 4, 4))
        t = np.broadcast_to(np.eye(4), (n, 4, 4))
        for i, j in enumerate(self.joints):
            t = t @ j.origin
            t = t @ _motion(j, q[:, i])
            out[:, i] = t
        out[:, -1] = t @ self.tip
        return out

    def forward(self, q: np.ndarray) -> np.ndarray:
        """(N, 4, 4) tip poses in the base frame (as frames(q)[:, -1], without keeping the
        link frames)."""
        q = np.atleast_2d(np.asarray(q, dtype=np.float64))
        t = np.broadcast_to(np.eye(4), (len(q), 4, 4))
        for i, j in enumerate(self.joints):
            t = (t @ j.origin) @ _motion(j, q[:, i])
        return t @ self.tip

    def jacobian(self, q: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """(tip poses (N, 4, 4), geometric Jacobians (N, 6, dof): linear rows, then angular),
        in the base frame, about the tip's origin."""
        f = self.frames(q)
        tip = f[:, -1]
        n = len(f)
        jac = np.zeros((n, 6, self.dof))
        for i, j in enumerate(self.joints):
            # the joint's axis is fixed in its child frame (motion about it leaves it alone)
            axis = f[:, i, :3, :3] @ j.axis
            if j.kind == "prismatic":
                jac[:, :3, i] = axis
            else:
                jac[:, :3, i] = np.cross(axis, tip[:, :3, 3] - f[:, i, :3, 3])
                jac[:, 3:, i] = axis
        return tip, jac


def _motion(j: ChainJoint, q: np.ndarray) -> np.ndarray:
    n = len(q)
    m = np.zeros((n, 4, 4))
    m[:, 0, 0] = m[:, 1, 1] = m[:, 2, 2] = m[:, 3, 3] = 1.0
    if j.kind == "prismatic":
        m[:, :3, 3] = q[:, None] * j.axis
        return m
    if j.axis[0] == 0.0 and j.axis[1] == 0.0:  # about z (most URDFs): no Rodrigues needed
        c, s = np.cos(q), np.sin(q) * np.sign(j.axis[2])
        m[:, 0, 0], m[:, 0, 1], m[:, 1, 0], m[:, 1, 1] = c, -s, s, c
        return m
    k = np.array(
        [[0.0, -j.axis[2], j.axis[1]], [j.axis[2], 0.0, -j.axis[0]], [-j.axis[1], j.axis[0], 0.0]]
    )
    s, c = np.sin(q)[:, None, None], np.cos(q)[:, None, None]
    m[:, :3, :3] = np.eye(3) + s * k + (1.0 - c) * (k @ k)
    return m


def load_chain(urdf: str | Path, base_link: str, tip_link: str, field: str = "urdf") -> Chain:
    """The chain of ``urdf`` from base_link to tip_link; an unreadable file or a link it does
    not hold is an InvalidArgumentError naming ``field`` or the link's field."""
    try:
        root = ET.parse(str(urdf)).getroot()
    except (OSError, ET.ParseError) as exc:
        raise InvalidArgumentError(field, f"cannot read the URDF {urdf}: {exc}") from None
    links = {el.get("name") for el in root.findall("link")}
    for name, which in ((base_link, "base_link"), (tip_link, "tip_link")):
        if name not in links:
            raise InvalidArgumentError(
                which, f"{urdf} has no link {name!r} (it has {len(links)} links)"
            )
    by_child = {el.find("child").get("link"): el for el in root.findall("joint")}
    path: list[ET.Element] = []
    link = tip_link
    while link != base_link:
        joint = by_child.get(link)
        if joint is None:
            raise InvalidArgumentError(
                "tip_link", f"{tip_link!r} does not descend from {base_link!r} in {urdf}"
            )
        path.append(joint)
        link = joint.find("parent").get("link")
    path.reverse()
    joints: list[ChainJoint] = []
    pending = np.eye(4)
    for el in path:
        origin = pending @ _origin(el.find("origin"))
        kind = el.get("type", "fixed")
        if kind not in MOVING:
            pending = origin
            continue
        axis = np.array(
            [
                float(v)
                for v in (
                    el.find("axis").get("xyz") if el.find("axis") is not None else "1 0 0"
                ).split()
            ]
        )
        axis = axis / np.linalg.norm(axis)
        lim = el.find("limit")
        lower, upper = -math.pi, math.pi
        if kind == "continuous":
            lower, upper = -2 * math.pi, 2 * math.pi
        elif lim is not None:
            lower, upper = float(lim.get("lower", lower)), float(lim.get("upper", upper))
        velocity = float(lim.get("velocity", "inf")) if lim is not None else math.inf
        joints.append(
            ChainJoint(
                el.get("name"),
                kind,
                origin,
                axis,
                lower,
                upper,
                velocity,
                el.find("child").get("link"),
            )
        )
        pending = np.eye(4)
    if not joints:
        raise InvalidArgumentError(
            "tip_link", f"no moving joint between {base_link!r} and {tip_link!r}"
        )
    return Chain(base_link, tip_link, tuple(joints), pending)
