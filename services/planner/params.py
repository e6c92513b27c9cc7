"""Planner parameters, with their sources and units. All lengths in metres, angles in radians."""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from graspd.schema.errors import InvalidArgumentError
from services.common.gripper_geometry import FINGER_SLOT_OFFSET
from services.common.validation import positive, positive_int
from services.common.workcell import (
    TABLE_THICKNESS,
    TABLE_TOP_Z,
    TRAY_CENTRE_XY,
    TRAY_FLOOR_THICKNESS,
    TRAY_SIZE_XY,
    TRAY_WALL_HEIGHT,
    TRAY_WALL_THICKNESS,
)
from services.planner.ik import IkParams


def _non_negative(value: float, name: str) -> float:
    v = float(value)
    if not np.isfinite(v) or v < 0.0:
        raise InvalidArgumentError(name, f"must be a non-negative finite number, got {value!r}")
    return v


@dataclass(frozen=True)
class Box:
    """An axis-aligned box in the base frame: centre (x, y, z) and full size (dx, dy, dz)."""

    centre: tuple[float, float, float]
    size: tuple[float, float, float]

    @property
    def lo(self) -> np.ndarray:
        return np.asarray(self.centre, float) - 0.5 * np.asarray(self.size, float)

    @property
    def hi(self) -> np.ndarray:
        return np.asarray(self.centre, float) + 0.5 * np.asarray(self.size, float)


@dataclass(frozen=True)
class SceneParams:
    """Table and tray (the placement of docs/robot.md). The tray's 40 cm side runs along y."""

    table_top_z: float = TABLE_TOP_Z
    # The table's extent only matters near the arm; its front edge stays at x >= 0.30
    # (docs/robot.md: the pedestal's hull reaches x 0.27 below the table top).
    table_x: tuple[float, float] = (0.30, 1.30)
    table_y: tuple[float, float] = (-0.90, 0.90)
    table_thickness: float = TABLE_THICKNESS
    tray_centre_xy: tuple[float, float] = TRAY_CENTRE_XY
    tray_size_xy: tuple[float, float] = TRAY_SIZE_XY
    tray_floor: float = TRAY_FLOOR_THICKNESS
    # above the table top: walls on the floor (to 1 nm: 0.06, not the sum 0.060000000000000005)
    tray_wall_height: float = round(TRAY_FLOOR_THICKNESS + TRAY_WALL_HEIGHT, 9)
    tray_wall_thickness: float = TRAY_WALL_THICKNESS
    include_tray: bool = True
    # Cloud points within this of a box (the tray floor under the objects, its walls) are the
    # box itself: dropped from the cloud obstacles, which model the rest (7x the sensors'
    # axial noise of 1.2-1.5 mm over the tray).
    surface_points_band: float = 0.01

    def boxes(self) -> list[tuple[str, Box]]:
        top = self.table_top_z
        out = [
            (
                "table",
                Box(
                    (
                        0.5 * sum(self.table_x),
                        0.5 * sum(self.table_y),
                        top - 0.5 * self.table_thickness,
                    ),
                    (
                        self.table_x[1] - self.table_x[0],
                        self.table_y[1] - self.table_y[0],
                        self.table_thickness,
                    ),
                ),
            )
        ]
        if not self.include_tray:
            return out
        cx, cy = self.tray_centre_xy
        sx, sy = self.tray_size_xy
        t, h = self.tray_wall_thickness, self.tray_wall_height
        out.append(
            ("tray_floor", Box((cx, cy, top + 0.5 * self.tray_floor), (sx, sy, self.tray_floor)))
        )
        wz = top + 0.5 * h
        out += [
            ("tray_wall_x-", Box((cx - 0.5 * sx + 0.5 * t, cy, wz), (t, sy, h))),
            ("tray_wall_x+", Box((cx + 0.5 * sx - 0.5 * t, cy, wz), (t, sy, h))),
            ("tray_wall_y-", Box((cx, cy - 0.5 * sy + 0.5 * t, wz), (sx, t, h))),
            ("tray_wall_y+", Box((cx, cy + 0.5 * sy - 0.5 * t, wz), (sx, t, h))),
        ]
        return out

    def __post_init__(self) -> None:
        for name in ("table_thickness", "tray_floor", "tray_wall_height", "tray_wall_thickness"):
            positive(getattr(self, name), f"scene.{name}")
        _non_negative(self.surface_points_band, "scene.surface_points_band")
        for name in ("table_x", "table_y"):
            a, b = getattr(self, name)
            if not (np.isfinite(a) and np.isfinite(b) and a < b):
                raise InvalidArgumentError(f"scene.{name}", f"must be (low, high), got {(a, b)}")
        for v in self.tray_size_xy:
            positive(v, "scene.tray_size_xy")


@dataclass(frozen=True)
class UtilityWeights:
    """utility = height * z + ... (see utility.py): each weight is per unit of its term.

    Defaults make 10 cm of height, a top-down instead of a 36-degree tilt (0.63 rad), 2 cm of
    width off the preferred, 6 rad of joint travel and 0.2 of the detector's score roughly
    equal (1.0 each): the paper found grasping the highest object from the top works best,
    and shorter travel is a tie-breaker. The score term is not the paper's: on 31 poured
    scenes (benchmarks.planner_variants, seeds 20-51, best 2 plans executed) the best plans
    held 44 of 62 without it and 47, 50, 49 and 48 of 62 at weights 2, 5, 10 and 20; the
    dropped ones had scored lower (clutter records: 0.69 mean against 0.77 for the held).
    """

    height: float = 10.0  # per metre of grasp height (base z)
    width: float = 50.0  # per metre of |width - preferred_width|
    approach: float = 1.6  # per radian between the approach and straight down
    cspace: float = 0.17  # per radian of joint-space distance
    score: float = 5.0  # per unit of the detector's score (0-1)
    lever_arm: float = 0.0  # per metre of gravity lever arm about the closing axis (balance.py)
    preferred_width: float = 0.05  # the middle of the 3-7 cm range

    def __post_init__(self) -> None:
        for name in (
            "height",
            "width",
            "approach",
            "cspace",
            "score",
            "lever_arm",
            "preferred_width",
        ):
            _non_negative(getattr(self, name), f"utility.{name}")


@dataclass(frozen=True)
class PlannerParams:
    # Grasp -> gripper (gripper.py): pads centred this far along the approach from GPD's hand
    # base (the middle of GPD's 6 cm closing region), or, with fit_pads, on the cloud points
    # between the fingers, from pad_depth down to where GPD's fingertips were.
    pad_depth: float = 0.03
    fit_pads: bool = True
    # Depths tried for fitted pads, from the fitted one to pad_depth (2 or less: those two); the
    # first clear one is kept. 3: the middle one keeps the pads of a grasp on a low object
    # (its tips at the tray floor) as deep as the floor's clearance allows.
    pad_depth_steps: int = 3
    pregrasp_distance: float = 0.10
    lift_distance: float = 0.15
    # Paper (section V-D): grasps needing a width outside 3-7 cm are pruned.
    min_width: float = 0.03
    max_width: float = 0.07
    # The same minimum for what lies where Baxter's pads will be (gripper.pad_spans): an entry
    # (grasp at one pad depth) whose pads would span less of the cloud than min_width -
    # pad_width_tolerance would close on nothing or on a sliver, and is pruned ("width"). The
    # tolerance because a cloud's span falls short of the surface's by up to its point spacing.
    # Measured on lone clamps: the pads spanned 1.9-2.4 cm where GPD measured 5.5-6.5 cm, and
    # closed on nothing or slipped; every banana grasp that held spanned 3.3 cm or more.
    check_pad_width: bool = True
    pad_width_tolerance: float = 0.004
    # And an entry whose object is wider past the pads' ends (out to GPD's fingertips) than
    # within them by more than max_taper (gripper.taper_past_pads) is pruned for width: its
    # pads would close on a tapering top (a ball's cap) and squeeze the object out. Measured on
    # the 5 mm cell means the pad fit uses: the racquetball of passive scene 1003, its pads
    # ending 1.45 cm above its centre (8 mm of true taper), measured 2.7 mm: the cells on a
    # curved cap lie inside it and the capture misses its flanks.
    check_taper: bool = True
    max_taper: float = 0.002
    # Paper: "prune grasps that are very close to the joint limits". 0.05 rad (2.9 degrees)
    # on every joint of the grasp configuration.
    joint_limit_margin: float = 0.05
    # The obstacle model: cubes of this size on the cloud voxelized at it. The paper's are 2 cm;
    # 2 cm cubes centred on 2 cm cells reach up to 2 cm past the surface they stand for and
    # pruned most grasps next to a neighbour. Measured with benchmarks.planner_variants on
    # drawn passive scenes, the best plans executed: seeds 0-3 (2 each), 26 plans and 5 of 8
    # held with 2 cm, 63 and 7 of 8 with 1 cm; seeds 10-15 (3 each), 22 and 9 of 13 against 65
    # and 15 of 18. One scene of the six had no plan with 2 cm and 7 with 1 cm.
    voxel_size: float = 0.01
    # The grid the cloud is split into segments on for the lever-arm term (balance.py).
    lever_arm_voxel: float = 0.01
    # Added to every robot sphere against the cloud, the scene boxes and the body.
    collision_margin: float = 0.0
    # The fingers closing from open to the grasp's width, checked against the table and tray
    # (clearance.Clearance.closing_clear); the open fingers are checked either way.
    check_closing: bool = True
    # Wide finger slot: both finger origins 11.75 mm further out, which gives the 30.0-71.7 mm
    # pad gap of docs/robot.md with the pads as true cylinders, as the robot service loads
    # them (services/common/gripper_geometry.py).
    finger_slot_offset: float = FINGER_SLOT_OFFSET
    # Straight approach from the pre-grasp: the gripper is tested every approach_step along it,
    # the arm at approach_arm_samples evenly spaced poses (pre-grasp ... grasp).
    approach_step: float = 0.01
    approach_arm_samples: int = 3
    # A joint may move at most this much between consecutive approach samples (a jump means
    # the branch went through a singularity, not a straight line).
    max_joint_step: float = 0.5
    # Per grasp, the IK solutions nearest the reference configuration first: this many are
    # followed to the pre-grasp and lift (an IK solve per sample, cheap), and of those that
    # make it this many are tested for collisions.
    max_follow_solutions: int = 16
    max_solutions_per_grasp: int = 4
    # Averaging (paper: "the average position of all other grasps that are similar in
    # position and orientation"): neighbours within this distance of the grasp position and
    # this angle between approach vectors and between hand axes (either sign: the gripper is
    # symmetric).
    average_distance: float = 0.02
    average_angle: float = float(np.deg2rad(20.0))
    average: bool = True
    # The c-space distance of the utility is measured from this configuration (paper: a fixed
    # nominal one); None: from the current joint state.
    nominal_joints: tuple[float, ...] | None = None
    scene: SceneParams = field(default_factory=SceneParams)
    utility: UtilityWeights = field(default_factory=UtilityWeights)
    ik: IkParams = field(default_factory=IkParams)

    def __post_init__(self) -> None:
        for name in (
            "pad_depth",
            "pregrasp_distance",
            "lift_distance",
            "joint_limit_margin",
            "collision_margin",
            "finger_slot_offset",
            "average_distance",
            "average_angle",
            "pad_width_tolerance",
            "max_taper",
        ):
            _non_negative(getattr(self, name), name)
        for name in (
            "min_width",
            "max_width",
            "voxel_size",
            "lever_arm_voxel",
            "approach_step",
            "max_joint_step",
        ):
            positive(getattr(self, name), name)
        if self.min_width > self.max_width:
            raise InvalidArgumentError("min_width", "must not exceed max_width")
        positive_int(self.approach_arm_samples, "approach_arm_samples")
        positive_int(self.pad_depth_steps, "pad_depth_steps")
        positive_int(self.max_solutions_per_grasp, "max_solutions_per_grasp")
        positive_int(self.max_follow_solutions, "max_follow_solutions")
        if self.nominal_joints is not None and len(self.nominal_joints) != 7:
            raise InvalidArgumentError("nominal_joints", "must hold 7 joint positions")
