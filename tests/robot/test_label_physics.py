"""The floating hand of benchmarks/label_physics on a box whose outcomes are known: closed
across two faces it holds the box; placed inside it, it collides; over empty space, nothing
is between the fingers."""

from __future__ import annotations

import numpy as np
import pybullet as pb
import pytest
import trimesh

from benchmarks.label_physics import FloatingHand, _object_body, trial
from graspd.schema.transforms import quaternions_from_rotations
from services.detection.hand import HandGeometry
from services.robot.settings import ControlSettings, PhysicsSettings
from services.robot.world import configure_physics

PHYSICS = PhysicsSettings()


@pytest.fixture
def world():
    client = pb.connect(pb.DIRECT)
    try:
        configure_physics(client, PHYSICS)
        box = trimesh.creation.box(extents=[0.05, 0.07, 0.1])
        body = _object_body(client, [np.asarray(box.vertices)], 0.1, PHYSICS)
        yield client, FloatingHand(client, HandGeometry(), PHYSICS), body
    finally:
        pb.disconnect(client)


def _quat(approach, binormal) -> np.ndarray:
    a, b = np.asarray(approach, float), np.asarray(binormal, float)
    return quaternions_from_rotations(np.stack([a, b, np.cross(a, b)], axis=1)[None])[0]


def _run(world, position, approach, binormal) -> str:
    client, hand, body = world
    force = ControlSettings().gripper_force_n
    return trial(client, hand, body, np.asarray(position, float), _quat(approach, binormal),
                 PHYSICS, force)  # fmt: skip


def test_closing_across_two_faces_holds_the_box(world):
    # From above, the hand's base 3 cm over the top (z = 0.05), closing across the 5 cm faces.
    assert _run(world, [0, 0, 0.08], [0, 0, -1], [1, 0, 0]) == "held"


def test_a_hand_inside_the_box_collides(world):
    assert _run(world, [0, 0, 0.0], [0, 0, -1], [1, 0, 0]) == "collision"


def test_nothing_between_the_fingers_is_no_contact(world):
    assert _run(world, [0, 0.5, 0.08], [0, 0, -1], [1, 0, 0]) == "no_contact"
