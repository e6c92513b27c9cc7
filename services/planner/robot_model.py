"""Baxter's right arm read from the URDF that example-robot-data ships.

The URDF is parsed with xml.etree (no ROS, no pinocchio): the fixed chain from ``base`` to the
arm, the seven revolute joints right_s0 ... right_w2 (origins, axes, limits) and the fixed
chain from right_w2 to the end-effector link ``right_gripper``. Collision elements of every
link are kept as parsed (primitive shapes; the torso and pedestal meshes are approximated
elsewhere, see collision_model.py).

Frames: Baxter's ``base`` frame (x forward, y left, z up), metres and radians. A joint frame
F_j is its child link's frame: F_j = F_parent @ origin_j @ Rz(q_j) (every arm joint turns about
its own z axis in this URDF; load_arm checks it).
"""

from __future__ import annotations

import itertools
import os
import sys
import xml.etree.ElementTree as ET
from dataclasses import dataclass
from functools import lru_cache
from pathlib import Path

import numpy as np

from services.arms.urdf_chain import rpy_matrix
from services.common.robot_data import PACKAGE_PREFIX

ARM_JOINTS = (
    "right_s0",
    "right_s1",
    "right_e0",
    "right_e1",
    "right_w0",
    "right_w1",
    "right_w2",
)
END_EFFECTOR_LINK = "right_gripper"
BASE_LINK = "base"
_URDF_REL = Path("share/example-robot-data/robots/baxter_description/urdf/baxter.urdf")
# Environment override for the URDF location (a container that copies it elsewhere).
URDF_ENV = "GRASPD_BAXTER_URDF"


def default_urdf_path() -> Path:
    """The Baxter URDF of the installed example-robot-data package (cmeel prefix)."""
    env = os.environ.get(URDF_ENV)
    if env:
        return Path(env)
    for entry in sys.path:
        candidate = Path(entry) / "cmeel.prefix" / _URDF_REL
        if candidate.is_file():
            return candidate
    raise FileNotFoundError(
        f"baxter.urdf not found under any sys.path entry's cmeel.prefix/{_URDF_REL}; "
        f"install example-robot-data==6.0.0 or set {URDF_ENV}"
    )


def package_share(urdf_path: Path) -> Path:
    """The ``share`` folder that ``package://example-robot-data/`` paths resolve against."""
    return urdf_path.resolve().parents[4]


def resolve_package_path(filename: str, urdf_path: Path) -> Path:
    if filename.startswith(PACKAGE_PREFIX):
        return package_share(urdf_path) / "example-robot-data" / filename[len(PACKAGE_PREFIX) :]
    return Path(filename)


def origin_transform(xyz: np.ndarray, rpy: np.ndarray) -> np.ndarray:
    t = np.eye(4)
    t[:3, :3] = rpy_matrix(*rpy)
    t[:3, 3] = xyz
    return t


@dataclass(frozen=True)
class CollisionShape:
    """One <collision> element: kind is box / cylinder / sphere / mesh, in its link's frame."""

    link: str
    kind: str
    origin: np.ndarray  # (4, 4) T_link_shape
    size: np.ndarray  # box: (3,) edges; cylinder: (radius, length); sphere: (radius,)
    mesh: Path | None = None


@dataclass(frozen=True)
class UrdfJoint:
    name: str
    kind: str
    parent: str
    child: str
    origin: np.ndarray  # (4, 4)
    axis: np.ndarray  # (3,)
    lower: float
    upper: float


@dataclass(frozen=True)
class Urdf:
    path: Path
    joints: dict[str, UrdfJoint]
    collisions: dict[str, list[CollisionShape]]  # link -> shapes

    def parent_joint(self, link: str) -> UrdfJoint | None:
        for j in self.joints.values():
            if j.child == link:
                return j
        return None

    def chain(self, root: str, tip: str) -> list[UrdfJoint]:
        """Joints from root down to tip, in order."""
        out: list[UrdfJoint] = []
        link = tip
        while link != root:
            j = self.parent_joint(link)
            if j is None:
                raise ValueError(f"{tip} is not below {root} in {self.path}")
            out.append(j)
            link = j.parent
        return out[::-1]

    def fixed_transform(self, root: str, tip: str) -> np.ndarray:
        """T_root_tip for a chain of fixed joints only."""
        t = np.eye(4)
        for j in self.chain(root, tip):
            if j.kind != "fixed":
                raise ValueError(f"joint {j.name} between {root} and {tip} is not fixed")
            t = t @ j.origin
        return t


def _floats(text: str | None, default: str) -> np.ndarray:
    return np.array((text or default).split(), dtype=np.float64)


def parse_urdf(path: str | Path) -> Urdf:
    path = Path(path)
    root = ET.parse(path).getroot()
    joints: dict[str, UrdfJoint] = {}
    for j in root.findall("joint"):
        origin = j.find("origin")
        xyz = _floats(origin.get("xyz") if origin is not None else None, "0 0 0")
        rpy = _floats(origin.get("rpy") if origin is not None else None, "0 0 0")
        axis_el = j.find("axis")
        axis = _floats(axis_el.get("xyz") if axis_el is not None else None, "1 0 0")
        limit = j.find("limit")
        lower = float(limit.get("lower", "nan")) if limit is not None else np.nan
        upper = float(limit.get("upper", "nan")) if limit is not None else np.nan
        joints[j.get("name")] = UrdfJoint(
            j.get("name"),
            j.get("type"),
            j.find("parent").get("link"),
            j.find("child").get("link"),
            origin_transform(xyz, rpy),
            axis,
            lower,
            upper,
        )
    collisions: dict[str, list[CollisionShape]] = {}
    for link in root.findall("link"):
        name = link.get("name")
        shapes = []
        for c in link.findall("collision"):
            origin = c.find("origin")
            t = origin_transform(
                _floats(origin.get("xyz") if origin is not None else None, "0 0 0"),
                _floats(origin.get("rpy") if origin is not None else None, "0 0 0"),
            )
            geom = c.find("geometry")
            box, cyl, sph, mesh = (geom.find(k) for k in ("box", "cylinder", "sphere", "mesh"))
            if box is not None:
                shapes.append(CollisionShape(name, "box", t, _floats(box.get("size"), "")))
            elif cyl is not None:
                size = np.array([float(cyl.get("radius")), float(cyl.get("length"))])
                shapes.append(CollisionShape(name, "cylinder", t, size))
            elif sph is not None:
                shapes.append(
                    CollisionShape(name, "sphere", t, np.array([float(sph.get("radius"))]))
                )
            elif mesh is not None:
                shapes.append(
                    CollisionShape(
                        name,
                        "mesh",
                        t,
                        _floats(mesh.get("scale"), "1 1 1"),
                        resolve_package_path(mesh.get("filename"), path),
                    )
                )
        collisions[name] = shapes
    return Urdf(path, joints, collisions)


@dataclass(frozen=True)
class ArmModel:
    """The right arm as a serial chain: base -> (fixed) -> 7 revolute joints -> (fixed) -> tool.

    ``base_to_first`` is T_base_(s0 joint origin); ``origins[j]`` is joint j's origin in the
    previous joint's frame (origins[0] is the identity: base_to_first holds it); ``tool`` is
    T_(w2 frame)_(right_gripper).
    """

    urdf: Urdf
    joint_names: tuple[str, ...]
    lower: np.ndarray  # (7,) radians
    upper: np.ndarray  # (7,)
    base_to_first: np.ndarray  # (4, 4)
    origins: np.ndarray  # (7, 4, 4)
    tool: np.ndarray  # (4, 4)

    @property
    def dof(self) -> int:
        return len(self.joint_names)

    def within_limits(self, q: np.ndarray, margin: float = 0.0) -> np.ndarray:
        q = np.asarray(q)
        return np.all((q >= self.lower + margin) & (q <= self.upper - margin), axis=-1)


def load_arm(
    urdf_path: str | Path | None = None,
    joint_names: tuple[str, ...] = ARM_JOINTS,
    tip: str = END_EFFECTOR_LINK,
) -> ArmModel:
    urdf = parse_urdf(urdf_path if urdf_path is not None else default_urdf_path())
    first = urdf.joints[joint_names[0]]
    base_to_first = urdf.fixed_transform(BASE_LINK, first.parent) @ first.origin
    origins = [np.eye(4)]
    for prev, name in itertools.pairwise(joint_names):
        j = urdf.joints[name]
        if j.parent != urdf.joints[prev].child:
            raise ValueError(f"{name} does not follow {prev} in {urdf.path}")
        origins.append(j.origin)
    for name in joint_names:
        j = urdf.joints[name]
        if j.kind != "revolute" or not np.allclose(j.axis, [0.0, 0.0, 1.0]):
            raise ValueError(f"{name}: expected a revolute joint about z, got {j.kind} {j.axis}")
    tool = urdf.fixed_transform(urdf.joints[joint_names[-1]].child, tip)
    return ArmModel(
        urdf,
        tuple(joint_names),
        np.array([urdf.joints[n].lower for n in joint_names]),
        np.array([urdf.joints[n].upper for n in joint_names]),
        base_to_first,
        np.stack(origins),
        tool,
    )


@lru_cache(maxsize=4)
def right_arm(urdf_path: str | None = None) -> ArmModel:
    """The right arm of the installed URDF, parsed once per process."""
    return load_arm(urdf_path)


def joint_names() -> tuple[str, ...]:
    """Joint order of every (7,) joint vector the planner takes or returns."""
    return ARM_JOINTS


def joint_limits(urdf_path: str | None = None) -> tuple[np.ndarray, np.ndarray]:
    """(lower, upper) position limits in radians, in joint_names() order, from the URDF."""
    arm = right_arm(urdf_path)
    return arm.lower.copy(), arm.upper.copy()
