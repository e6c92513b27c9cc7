"""Hand geometry theta: the two-finger parallel-jaw gripper GPD searches for.

Hand frame (architecture notes, GPD's convention): x = approach, y = binormal (closing
direction), z = hand axis. The origin is the centre of the hand base, the fingers reach from
x = 0 to x = depth, the inner finger faces sit at y = +-(outer_diameter / 2 - finger_width) and
the fingers span z in [-height / 2, height / 2].

Defaults are those of the reference implementation's configuration (atenpas/gpd, cfg/*.cfg):
finger_width 1 cm, hand_outer_diameter 12 cm (so at most a 10 cm opening, the paper's "gripper
that can open by at most 10 cm" of section IV-B), hand_depth 6 cm, hand_height 2 cm, init_bite
1 cm. Baxter's 3-7 cm range is a planner filter (width_m), not a change of theta here.
"""

from __future__ import annotations

from dataclasses import dataclass

from graspd.schema.errors import InvalidArgumentError
from services.common.gripper_geometry import GPD_HAND_DEPTH
from services.common.validation import positive


@dataclass(frozen=True)
class HandGeometry:
    finger_width: float = 0.01
    outer_diameter: float = 0.12
    depth: float = GPD_HAND_DEPTH
    height: float = 0.02
    init_bite: float = 0.01
    # The palm is modelled as a slab this thick behind the finger bases (x in [-t, 0]) across
    # the full outer diameter. The reference checks the fingers only; a palm keeps a hand from
    # being pushed through a surface between the fingers.
    palm_thickness: float = 0.01

    def __post_init__(self) -> None:
        for name in ("finger_width", "outer_diameter", "depth", "height", "init_bite"):
            positive(getattr(self, name), f"hand.{name}")
        if self.palm_thickness < 0:
            raise InvalidArgumentError("hand.palm_thickness", "must not be negative")
        if self.outer_diameter <= 2.0 * self.finger_width:
            raise InvalidArgumentError(
                "hand.outer_diameter",
                f"must exceed two finger widths ({2.0 * self.finger_width:.4f} m), got "
                f"{self.outer_diameter:.4f} m: the hand could not close on anything",
            )
        if self.init_bite >= self.depth:
            raise InvalidArgumentError(
                "hand.init_bite", f"must be smaller than hand.depth ({self.depth} m)"
            )

    @property
    def max_width(self) -> float:
        """Distance between the inner finger faces when fully open."""
        return self.outer_diameter - 2.0 * self.finger_width

    @property
    def inner_half_width(self) -> float:
        return 0.5 * self.outer_diameter - self.finger_width
