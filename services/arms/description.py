"""A robot description: what the planner and the simulated robot need to know about an arm, in
one place, from its URDF plus a few facts a URDF does not hold (which chain, where the tool's
centre is, the gripper, a home pose, where its tray goes).

Presets: ``baxter`` (the paper's robot, the default: its right arm), ``panda`` (Franka Emika
Panda with its hand) and ``ur5`` (UR5 with a parallel gripper mounted at tool0: the URDF has
none; graspd builds one from primitives with Robotiq 2F-85's opening range, 0-85 mm). A user's
own arm is a JSON file with the same fields (``load_description``); every field is checked and
a bad one is an InvalidArgumentError naming it.

Frames: the TCP is the point midway between the fingers' pads, z along the approach, y along
the closing direction (GPD's binormal), in the tool link's frame.
"""

from __future__ import annotations

import json
import math
from dataclasses import dataclass
from functools import cached_property
from pathlib import Path

import numpy as np

from graspd.schema.errors import InvalidArgumentError
from services.arms.urdf_chain import Chain, load_chain

MAX_GRIPPER_M = 0.2
IK_KINDS = ("ur", "panda", "baxter", "numeric")


def share() -> Path:
    """example-robot-data's installed share folder (its robots/ hold the URDFs)."""
    from services.common.robot_data import example_robot_data_share

    return example_robot_data_share()


@dataclass(frozen=True)
class Gripper:
    """A two-finger parallel gripper: its opening range between the pads, the pads' size, the
    fingers' length along the approach, and the force it closes with."""

    name: str
    min_width_m: float
    max_width_m: float
    pad_length_m: float  # along the approach
    pad_height_m: float  # along the hand axis
    finger_depth_m: float  # from the palm to the fingertips, along the approach
    force_n: float


@dataclass(frozen=True)
class ArmDescription:
    name: str
    urdf: Path
    base_link: str
    tool_link: str
    tcp: np.ndarray  # (4, 4) tool link -> TCP
    gripper: Gripper
    home: tuple[float, ...]
    ik: str  # "ur", "panda", "baxter" (closed forms) or "numeric" (any chain)
    # The tray's centre in the base frame, where the arm reaches it top-down, and the height of
    # the table top (m).
    tray_center: tuple[float, float, float]
    srdf: Path | None = None
    free_joint_samples: int = 32  # Panda: q7's grid

    @cached_property
    def chain(self) -> Chain:
        return load_chain(self.urdf, self.base_link, self.tool_link, field="robot.urdf")

    def tcp_poses(self, q: np.ndarray) -> np.ndarray:
        """(N, 4, 4) TCP poses in the base frame."""
        return self.chain.forward(q) @ self.tcp

    def solve(self, tcp_poses: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """(q (N, K, dof), valid (N, K)): every IK solution within limits of TCP poses."""
        from services.arms.solvers import solve

        return solve(self, tcp_poses)

    def summary(self) -> dict:
        """The description as JSON (what GetState and the records report)."""
        g = self.gripper
        return {
            "name": self.name,
            "urdf": str(self.urdf),
            "base_link": self.base_link,
            "tool_link": self.tool_link,
            "joints": self.chain.names,
            "tcp": np.round(self.tcp, 6).tolist(),
            "gripper": {
                "name": g.name,
                "min_width_m": g.min_width_m,
                "max_width_m": g.max_width_m,
                "force_n": g.force_n,
            },
            "ik": self.ik,
        }


def _tz(z: float) -> np.ndarray:
    t = np.eye(4)
    t[2, 3] = z
    return t


def _preset(name: str) -> ArmDescription:
    robots = share() / "robots"
    if name == "baxter":
        from services.common.gripper_geometry import PAD_CENTRE_Z

        return ArmDescription(
            name="baxter",
            urdf=robots / "baxter_description/urdf/baxter.urdf",
            base_link="base",
            tool_link="right_gripper",
            tcp=_tz(PAD_CENTRE_Z),
            gripper=Gripper(
                "Baxter electric gripper, wide slot", 0.03, 0.07, 0.037, 0.02, 0.06, 35.0
            ),
            home=(0.0, -0.55, 0.0, 0.75, 0.0, 1.26, 0.0),
            ik="baxter",
            tray_center=(0.75, -0.35, -0.05),
        )
    if name == "panda":
        return ArmDescription(
            name="panda",
            urdf=robots / "panda_description/urdf/panda.urdf",
            base_link="panda_link0",
            tool_link="panda_hand_tcp",  # the URDF's own TCP, 10.34 cm past the hand's flange
            tcp=np.eye(4),
            # Franka Hand: 80 mm stroke, 70 N continuous force; its fingertip pads
            gripper=Gripper("Franka Hand", 0.0, 0.08, 0.018, 0.02, 0.045, 70.0),
            home=(0.0, -0.785398, 0.0, -2.35619, 0.0, 1.5707, 0.785398),  # panda.srdf "default"
            ik="panda",
            tray_center=(0.5, 0.0, 0.0),
            srdf=robots / "panda_description/srdf/panda.srdf",
        )
    if name == "ur5":
        return ArmDescription(
            name="ur5",
            urdf=robots / "ur_description/urdf/ur5_robot.urdf",
            base_link="base_link",
            tool_link="tool0",
            # a 2F-85-like gripper from primitives: its pads' centre 15 cm from the flange
            tcp=_tz(0.15),
            gripper=Gripper(
                "parallel gripper (Robotiq 2F-85's range)", 0.0, 0.085, 0.022, 0.022, 0.05, 100.0
            ),
            home=(0.0, -1.5708, 1.5708, -1.5708, -1.5708, 0.0),
            ik="ur",
            tray_center=(0.5, 0.0, 0.0),
            srdf=robots / "ur_description/srdf/ur5.srdf",
        )
    raise InvalidArgumentError("robot.preset", f"unknown preset {name!r}: one of {PRESETS}")


PRESETS = ("baxter", "panda", "ur5")


def preset(name: str) -> ArmDescription:
    """A preset by name, checked (its URDF read, its home pose within limits)."""
    return check(_preset(name))


def _floats(value, count: int, where: str) -> tuple[float, ...]:
    try:
        out = tuple(float(v) for v in value)
    except (TypeError, ValueError):
        raise InvalidArgumentError(where, f"must be {count} numbers, got {value!r}") from None
    if len(out) != count:
        raise InvalidArgumentError(where, f"must be {count} numbers, got {len(out)}")
    if not all(math.isfinite(v) for v in out):
        raise InvalidArgumentError(where, f"must be finite, got {list(out)}")
    return out


def _matrix(value, where: str) -> np.ndarray:
    """A 4 x 4 rigid transform from 16 numbers (row-major) or a 3-vector (a translation)."""
    flat = np.asarray(value, dtype=object).ravel().tolist() if value is not None else []
    if len(flat) == 3:
        t = np.eye(4)
        t[:3, 3] = _floats(flat, 3, where)
        return t
    m = np.array(_floats(flat, 16, where)).reshape(4, 4)
    r = m[:3, :3]
    if (
        np.abs(r @ r.T - np.eye(3)).max() > 1e-6
        or np.linalg.det(r) < 0
        or np.abs(m[3] - (0, 0, 0, 1)).max() > 1e-9
    ):
        raise InvalidArgumentError(where, "must be a rigid transform (rotation and translation)")
    return m


def check(d: ArmDescription) -> ArmDescription:
    """Every field that can be wrong, named: the URDF and its links, the TCP, the gripper's
    range, the home pose, the IK kind."""
    if not Path(d.urdf).is_file():
        raise InvalidArgumentError("robot.urdf", f"no such file: {d.urdf}")
    if d.ik not in IK_KINDS:
        raise InvalidArgumentError("robot.ik", f"must be one of {IK_KINDS}, got {d.ik!r}")
    tcp = np.asarray(d.tcp, dtype=np.float64)
    if tcp.shape != (4, 4) or not np.isfinite(tcp).all():
        raise InvalidArgumentError("robot.tcp", "must be a finite 4 x 4 transform")
    g = d.gripper
    for name in ("min_width_m", "max_width_m"):
        v = getattr(g, name)
        if not (math.isfinite(v) and 0.0 <= v <= MAX_GRIPPER_M):
            raise InvalidArgumentError(
                f"robot.gripper.{name}", f"must lie in 0-{MAX_GRIPPER_M} m, got {v}"
            )
    if g.min_width_m >= g.max_width_m:
        raise InvalidArgumentError(
            "robot.gripper.max_width_m",
            f"must exceed min_width_m ({g.min_width_m}), got {g.max_width_m}",
        )
    chain = d.chain  # reads the URDF: its links named in the error
    home = np.asarray(d.home, dtype=np.float64)
    if home.shape != (chain.dof,):
        raise InvalidArgumentError(
            "robot.home", f"must hold {chain.dof} joint values ({chain.names}), got {len(home)}"
        )
    if np.any(home < chain.lower - 1e-9) or np.any(home > chain.upper + 1e-9):
        raise InvalidArgumentError("robot.home", "lies outside the joint limits")
    return d


def load_description(source: str | Path | dict) -> ArmDescription:
    """A description from a JSON file (or its dict): {"preset": NAME} alone, a preset with some
    fields replaced, or every field for an arm of one's own::

        {"name": "my_arm", "urdf": "my_arm.urdf", "base_link": "base", "tool_link": "flange",
         "tcp": [0, 0, 0.12], "home": [0, 0, 0, 0, 0, 0], "ik": "numeric",
         "tray_center": [0.5, 0, 0],
         "gripper": {"min_width_m": 0, "max_width_m": 0.085, "force_n": 100}}

    ``tcp`` is a translation (3 numbers) or a row-major 4 x 4 transform; a relative ``urdf`` is
    read from the file's folder."""
    folder = Path(".")
    if isinstance(source, (str, Path)):
        path = Path(source)
        try:
            data = json.loads(path.read_text())
        except FileNotFoundError:
            raise InvalidArgumentError("robot", f"no such file: {path}") from None
        except (OSError, json.JSONDecodeError, UnicodeDecodeError) as exc:
            raise InvalidArgumentError(
                "robot", f"{path} is not a JSON description: {exc}"
            ) from None
        folder = path.parent
    else:
        data = dict(source)
    if not isinstance(data, dict):
        raise InvalidArgumentError("robot", "must be a JSON object")
    known = {f.name for f in ArmDescription.__dataclass_fields__.values()} | {"preset"}
    unknown = sorted(set(data) - known)
    if unknown:
        raise InvalidArgumentError(
            f"robot.{unknown[0]}", f"is not a field (fields: {sorted(known)})"
        )
    if "preset" in data:
        base = _preset(str(data["preset"]))
        fields = {k: getattr(base, k) for k in ArmDescription.__dataclass_fields__}
    else:
        missing = [k for k in ("name", "urdf", "base_link", "tool_link", "home") if k not in data]
        if missing:
            raise InvalidArgumentError(f"robot.{missing[0]}", "is required without a preset")
        fields = {"tcp": np.eye(4), "ik": "numeric", "tray_center": (0.5, 0.0, 0.0), "srdf": None}
        fields["gripper"] = Gripper("parallel gripper", 0.0, 0.085, 0.02, 0.02, 0.05, 100.0)
    for key, value in data.items():
        if key == "preset":
            continue
        if key in ("urdf", "srdf"):
            p = Path(value)
            fields[key] = p if p.is_absolute() else folder / p
        elif key == "tcp":
            fields[key] = _matrix(value, "robot.tcp")
        elif key == "home":
            if not isinstance(value, list):
                raise InvalidArgumentError("robot.home", "must be a list of joint values")
            fields[key] = _floats(value, len(value), "robot.home")
        elif key == "tray_center":
            fields[key] = _floats(value, 3, "robot.tray_center")
        elif key == "gripper":
            if not isinstance(value, dict):
                raise InvalidArgumentError("robot.gripper", "must be an object")
            g = {k: getattr(fields["gripper"], k) for k in Gripper.__dataclass_fields__}
            for k, v in value.items():
                if k not in g:
                    raise InvalidArgumentError(
                        f"robot.gripper.{k}", f"is not a field ({sorted(g)})"
                    )
                g[k] = v if k == "name" else _floats([v], 1, f"robot.gripper.{k}")[0]
            fields[key] = Gripper(**g)
        elif key == "free_joint_samples":
            fields[key] = int(value)
        else:
            fields[key] = str(value)
    fields.setdefault("name", "custom")
    return check(ArmDescription(**fields))
