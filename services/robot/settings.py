"""Every number the simulated robot runs on, in one place (frozen dataclasses, SI units).

Frames: Baxter's ``base`` frame (x forward, y left, z up). The physics values are the ones
measured to hold the test objects (docs/robot.md, "Simulation settings and why": 10/10 trials
with +-1 cm and +-10 deg perturbations); change them only with a new measurement.
"""

from __future__ import annotations

import os
from dataclasses import dataclass, field
from pathlib import Path
from typing import Literal, get_args

from services.common.workcell import (
    TABLE_THICKNESS,
    TABLE_TOP_Z,
    TRAY_CENTRE_XY,
    TRAY_FLOOR_THICKNESS,
    TRAY_SIZE_XY,
    TRAY_WALL_HEIGHT,
    TRAY_WALL_THICKNESS,
)


def default_cache_dir() -> Path:
    """``$GRASPD_CACHE_DIR/robot``, else ``$XDG_CACHE_HOME/graspd/robot`` (~/.cache/...)."""
    if os.environ.get("GRASPD_CACHE_DIR"):
        return Path(os.environ["GRASPD_CACHE_DIR"]) / "robot"
    base = Path(os.environ.get("XDG_CACHE_HOME", Path.home() / ".cache"))
    return base / "graspd" / "robot"


@dataclass(frozen=True)
class PhysicsSettings:
    """Solver and contact settings (pybullet 3.2.7)."""

    time_step_s: float = 1.0 / 240.0  # 1/120 s let the fingers sink 9 mm into light objects
    solver_iterations: int = 150  # 50 iterations dropped 6 of 10 light objects
    gravity_mps2: float = 9.81
    # Bullet multiplies the two bodies' coefficients at a contact: pad 1.0 x object 0.7 = 0.7.
    finger_lateral_friction: float = 1.0
    object_lateral_friction: float = 0.7  # objects held with 0.5-1.0
    surface_lateral_friction: float = 0.6  # table, tray, bin, ground
    spinning_friction: float = 0.0  # objects and surfaces
    # Torsional friction of the finger pads, in metres: Bullet's contacts are points, which
    # resist no twist about the contact normal, so an object held off its centre of mass
    # pivots freely between the pads (a screwdriver turned 66 degrees and touched down). A
    # rubber pad pressed on an object touches it on a patch; a disc of radius a under uniform
    # pressure resists a twist of up to (2/3) mu a N. Bullet's limit is this coefficient times
    # the object's lateral friction times N (measured: a sphere on a plane starts to spin
    # between 0.8 and 1.2 of it), so the coefficient is (2/3) a: 0.0027 m for a = 4 mm, half
    # the pad's 8 mm radius. Measured on five long objects alone in the tray (banana, two
    # clamps, two screwdrivers; seeds 0-3, the best 3 plans each): 7 of 22 held against 0 of 22
    # without it; the clamps dropped either way.
    pad_spinning_friction: float = 0.0027
    rolling_friction: float = 0.0
    restitution: float = 0.0
    # Bullet's deactivation: a body at rest for 2 s sleeps (skipped by the solver) until an
    # active body touches it. A settled pile then costs almost nothing to step.
    sleeping: bool = True


@dataclass(frozen=True)
class LayoutSettings:
    """Where the table, tray and bin are; reachable top-down by the right arm (docs/robot.md)."""

    table_top_z: float = TABLE_TOP_Z
    table_center_xy: tuple[float, float] = (0.70, -0.45)
    table_size_xy: tuple[float, float] = (0.80, 1.10)  # front edge at x 0.30 (pedestal clear)
    table_thickness: float = TABLE_THICKNESS
    ground_z: float = -0.93  # a floor below the table so objects that fall off come to rest
    tray_center_xy: tuple[float, float] = TRAY_CENTRE_XY
    tray_size_xy: tuple[float, float] = TRAY_SIZE_XY  # outer size; its 40 cm side along y
    tray_floor_thickness: float = TRAY_FLOOR_THICKNESS
    tray_wall_height: float = TRAY_WALL_HEIGHT  # above the tray floor's top
    tray_wall_thickness: float = TRAY_WALL_THICKNESS
    bin_center_xy: tuple[float, float] = (0.55, -0.82)
    bin_size_xy: tuple[float, float] = (0.30, 0.30)
    bin_wall_height: float = 0.12
    bin_wall_thickness: float = 0.01

    @property
    def tray_floor_top_z(self) -> float:
        return self.table_top_z + self.tray_floor_thickness

    @property
    def tray_inner_min_xy(self) -> tuple[float, float]:
        cx, cy = self.tray_center_xy
        sx, sy = self.tray_size_xy
        t = self.tray_wall_thickness
        return (cx - sx / 2 + t, cy - sy / 2 + t)

    @property
    def tray_inner_max_xy(self) -> tuple[float, float]:
        cx, cy = self.tray_center_xy
        sx, sy = self.tray_size_xy
        t = self.tray_wall_thickness
        return (cx + sx / 2 - t, cy + sy / 2 - t)


@dataclass(frozen=True)
class PourSettings:
    """The paper's protocol: objects in a box above the tray, shaken, poured, settled."""

    num_objects: int = 10
    box_inner_size: float = 0.25  # a cubic container
    box_floor_above_tray: float = 0.10  # container floor 10 cm above the tray floor
    box_wall_thickness: float = 0.01
    drop_spacing: float = 0.03  # vertical gap between objects' bounding spheres when placed
    fill_settle_s: float = 1.0  # simulated time for the objects to fall into the box
    shake_s: float = 0.5
    shake_amplitude: float = 0.02  # metres, horizontal, circular
    shake_frequency_hz: float = 2.0
    pour_s: float = 1.0  # after the floor is removed
    settle_s: float = 0.5  # after the walls are removed
    settle_max_s: float = 1.5  # more settling while anything still moves
    rest_speed: float = 0.01  # m/s (and rad/s x 0.1 m) below which an object is at rest
    # The paper's manual step after the pour (services/robot/righting.py): a box or cylinder
    # whose every side that fits the pads (with righting_margin to spare) points more than
    # righting_max_tilt_deg from horizontal is turned over and put back on the pile, up to
    # righting_tries times; dropped righting_clearance above what lies under it.
    righting: bool = True
    righting_tries: int = 2
    righting_margin: float = 0.002
    righting_max_tilt_deg: float = 45.0
    righting_clearance: float = 0.005


@dataclass(frozen=True)
class ControlSettings:
    """Arm and gripper control; success criteria of a grasp."""

    arm_position_gain: float = 0.2
    arm_velocity_gain: float = 1.0
    joint_speed_fraction: float = 1.0  # of the URDF velocity limits, for free-space moves
    # The arm's links held up against their weight at every step, as Baxter's controller does
    # (Baxter.compensate_gravity): without it s1 saturates and the hand sags off its path.
    gravity_compensation: bool = True
    approach_speed: float = 0.10  # m/s, Cartesian cap for pre-grasp -> grasp and the lift
    lift_speed: float = 0.15
    settle_tolerance_rad: float = 0.002  # joint error at which a move counts as arrived
    settle_max_s: float = 0.5
    gripper_force_n: float = 10.0  # 20 N let fingers sink into light objects
    gripper_speed: float = 0.05  # m/s per finger
    gripper_close_s: float = 1.0
    gripper_open_s: float = 0.4
    hold_s: float = 1.0
    # A contact force above this between the robot and an object, the tray, the table or the
    # bin before the fingers close counts as a collision. 16 N is the real Baxter's "squish"
    # threshold (Rethink SDK wiki, Collision Avoidance and Detection: the arm stops when it
    # presses harder than 16 N along a Cartesian axis), so the simulated arm stops where the
    # real one would. Measured on the benchmark's scenes: a pad brushing the grasped object
    # while descending peaks at 1.7-3.8 N and the grasp still holds it (2 N aborted such
    # grasps); fingers pushing into a neighbour, the tray or an object's top reach 30-130 N.
    collision_force_n: float = 16.0
    release_s: float = 0.8  # after opening over the bin, for the object to fall in
    # Transit moves (transit.py: up, across, down) between home and a pre-grasp, and back
    # with the object: the across leg this high above the tray floor, home's own height (12 cm
    # above the bin's rim, 18 cm above the tray's), at most this fast at the gripper.
    transit_height: float = 0.23
    # Lower across legs tried, in turn, before the plain joint-space fallback: a hand tilted
    # back toward the robot (approach +x) meets the elbow's limit (e1 2.62 rad) on its way up
    # to 0.23 m and reaches only 0.17-0.21 m (two active-scene pre-grasps whose joint-space
    # fallback hit the bin's wall); at 0.17 m the fingertips still pass 6 cm over the rim.
    transit_lower_by: tuple[float, ...] = (0.02, 0.04, 0.06)
    transit_speed: float = 0.5
    # A transit path is driven in legs, coming to rest wherever it turns by more than this.
    corner_deg: float = 30.0
    max_accel: float = 2.0  # m/s^2 at the gripper on a transit leg


@dataclass(frozen=True)
class CameraSettings:
    """An Asus Xtion-like depth sensor: 640 x 480, 58 deg horizontal field of view."""

    width: int = 640
    height: int = 480
    hfov_deg: float = 58.0
    min_depth: float = 0.35
    max_depth: float = 3.5


# What the sensors see of an object; the robot service's --sensor-surface flag takes the same names.
SensorSurface = Literal["visual", "collision"]
SENSOR_SURFACES: tuple[str, ...] = get_args(SensorSurface)


@dataclass(frozen=True)
class SensorSettings:
    """The two static sensors at the waist and the wrist sensor's active trajectory."""

    camera: CameraSettings = field(default_factory=CameraSettings)
    # Static sensors at the robot's waist, one each side of the tray, looking at its centre.
    static_positions: tuple[tuple[float, float, float], ...] = (
        (0.20, 0.00, 0.05),
        (0.20, -0.70, 0.05),
    )
    look_at_height: float = 0.03  # above the tray floor: the target of every sensor
    crop_margin: float = 0.005  # inside the tray's walls
    crop_height: float = 0.30  # above the tray floor
    # Active: a straight 46 cm line along y, parallel to the tray's long side, ``standoff_x``
    # behind the tray centre and ``height`` above the target: every frame 42-48 cm from it.
    # (Lines 15 cm behind or beyond the centre left pybullet's IK 1-4 cm off the tilted poses.)
    active_length: float = 0.46
    active_standoff_x: float = 0.0
    active_height: float = 0.42
    active_frames: int = 12
    tsdf_voxel_size: float = 0.003
    tsdf_trunc_voxels: float = 4.0
    tsdf_block_resolution: int = 8
    tsdf_block_count: int = 8_000  # a 10-object tray uses ~2,300 blocks of 8^3 x 3 mm; 33 MB
    tsdf_weight_threshold: float = 2.0  # frames a voxel must be seen in to be extracted
    visibility_tolerance: float = 0.01  # a point is seen by a frame within this of its depth
    # What the sensors see of an object: "visual", the YCB mesh, or "collision", the convex
    # parts that pybullet makes the fingers meet. The two differ where V-HACD fills a
    # concavity: 1-5% of a lone clamp's noise-free mesh cloud lies more than 3 mm inside its
    # parts. Seeing the parts was meant to stop GPD planning on a surface the pads never
    # reach (the large clamp was 30 of the active benchmark's 39 drops), but on seed 1 it
    # lowered grasp success from 75% to 69% passive and from 78% to 68% active (clearance
    # 77% -> 79%, 83% -> 82%; results/clutter/*_collision_surface, docs/clutter.md): grasps
    # that closed with no object between both pads rose from 5 to 13 and from 17 to 57, in one
    # replayed round 13 times on the large clamp, the fingers closing to their 30 mm stop with
    # one pad touching it. So the sensors see the mesh, as real ones see the object.
    surface: SensorSurface = "visual"

    def __post_init__(self) -> None:
        if self.surface not in SENSOR_SURFACES:
            raise ValueError(
                f"sensors.surface must be one of {SENSOR_SURFACES}, got {self.surface!r}"
            )


@dataclass(frozen=True)
class SimSettings:
    physics: PhysicsSettings = field(default_factory=PhysicsSettings)
    layout: LayoutSettings = field(default_factory=LayoutSettings)
    pour: PourSettings = field(default_factory=PourSettings)
    control: ControlSettings = field(default_factory=ControlSettings)
    sensors: SensorSettings = field(default_factory=SensorSettings)
    cache_dir: Path = field(default_factory=default_cache_dir)
