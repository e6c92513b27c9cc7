"""Scenes: seeded pouring is repeatable, keeps the objects in the tray, rejects bad input."""

from __future__ import annotations

import numpy as np
import pytest

from graspd.schema.errors import InvalidArgumentError
from services.common.objects import TEST_OBJECTS
from services.robot.settings import SimSettings
from services.robot.sim import RobotSim


@pytest.fixture(scope="module")
def settings(tmp_path_factory):
    return SimSettings(cache_dir=tmp_path_factory.mktemp("robot_cache"))


@pytest.fixture(scope="module")
def sim(settings):
    with RobotSim(settings) as s:
        yield s


def poses(state):
    objs = sorted(state.objects_in_tray + state.objects_out_of_tray, key=lambda o: o.object_id)
    return (
        [o.name for o in objs],
        np.array([o.position for o in objs]),
        [o.quaternion for o in objs],
    )


def test_same_seed_same_scene_in_two_worlds_and_after_another_scene(sim, settings):
    first = sim.reset_scene(7)
    names, pos, quat = poses(first)
    assert len(names) == 10 and len(set(names)) == 10
    assert set(names) <= set(TEST_OBJECTS)
    assert len(first.objects_in_tray) == 10  # the pour keeps everything in the tray

    other = sim.reset_scene(8)
    assert poses(other)[0] != names

    again = sim.reset_scene(7)
    with RobotSim(settings) as fresh:
        elsewhere = fresh.reset_scene(7)
    for state in (again, elsewhere):
        n2, p2, q2 = poses(state)
        assert n2 == names
        assert np.max(np.linalg.norm(p2 - pos, axis=1)) < 0.001
        # Orientations too: the same rotation (q and -q are one rotation).
        dots = np.abs(np.sum(np.array(q2) * np.array(quat), axis=1))
        assert np.all(dots > 1 - 1e-4)


def test_named_objects_are_poured_and_settle_at_rest_in_the_tray(sim, settings):
    state = sim.reset_scene(3, ["061_foam_brick", "065-a_cups"])
    assert [o.name for o in state.objects_in_tray] == ["061_foam_brick", "065-a_cups"]
    floor = settings.layout.tray_floor_top_z
    for o in state.objects_in_tray:
        assert floor < o.position[2] < floor + 0.10
    assert state.removed_object_ids == [] and state.seed == 3
    np.testing.assert_allclose(state.joint_positions, sim.home, atol=0.01)


def test_empty_scene(sim):
    state = sim.reset_scene(0, [])
    assert state.objects_in_tray == [] and state.objects_out_of_tray == []


@pytest.mark.parametrize(
    ("kwargs", "field"),
    [
        ({"seed": -1}, "seed"),
        ({"seed": 1.5}, "seed"),
        ({"seed": True}, "seed"),
        ({"seed": 1, "object_names": ["061_foam_brick", "no_such_object"]}, "object_names[1]"),
        ({"seed": 1, "object_names": "061_foam_brick"}, "object_names"),
        ({"seed": 1, "object_names": ["061_foam_brick"] * 21}, "object_names"),
        ({"seed": 1, "object_names": ["002_master_chef_can"]}, "object_names[0]"),
    ],
)
def test_bad_scene_requests_name_the_field_and_leave_the_scene(sim, kwargs, field):
    sim.reset_scene(5, ["061_foam_brick", "014_lemon"])
    before = poses(sim.state())
    with pytest.raises(InvalidArgumentError) as err:
        sim.reset_scene(**kwargs)
    assert err.value.field == field
    after = poses(sim.state())
    assert after[0] == before[0]
    np.testing.assert_array_equal(after[1], before[1])
