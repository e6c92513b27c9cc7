"""Gripper geometry that more than one service needs, written once (plain numbers, metres).

- ``GPD_HAND_DEPTH``: the length of GPD's fingers, from the hand base to the fingertips along
  the approach (hand_depth of the reference implementation's configuration). The detection
  service searches hands of this depth by default (detection.hand.HandGeometry.depth); the
  planner and the robot place Baxter's pads relative to where GPD's fingertips were.
- ``FINGER_SLOT_OFFSET``: Baxter's electric gripper in the wide finger slot, both finger
  joints' origins this far further out than the URDF ships them (its narrow slot): a pad gap
  of 30.0-71.7 mm between the pads' true cylinders, the paper's 3-7 cm. The robot loads its
  URDF edited so (robot.baxter_urdf), the planner models the gripper so
  (planner.collision_model, PlannerParams.finger_slot_offset). The simulated Baxter's notes
  (docs/robot.md) give 12.75 mm, measured on the pads' mesh hulls, 1 mm fatter a side.
- ``PAD_CENTRE_Z``: where Baxter's pads are centred in ``right_gripper``'s frame: the planner
  places them (planner.gripper), and Baxter's description puts its TCP there (arms).
"""

from __future__ import annotations

GPD_HAND_DEPTH = 0.06
FINGER_SLOT_OFFSET = 0.01175  # each finger, outward
PAD_CENTRE_Z = -0.015  # Baxter's pad cylinders' centre in its fingertip/tool frame (URDF)
