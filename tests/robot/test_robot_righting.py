"""Righting after the pour (paper, section V-A): objects that landed with no side the hand can
close on from above are turned over, put back on the pile, and then offer one."""

from __future__ import annotations

import numpy as np
import pybullet as pb
import pytest

from graspd.schema.transforms import quaternions_from_rotations
from services.robot.object_models import ObjectModel
from services.robot.righting import (
    aligning_rotation,
    graspable_from_above,
    right_objects,
    sides,
    turned_over,
)
from services.robot.scene import body_transform, settle
from services.robot.settings import SimSettings
from services.robot.sim import RobotSim


def box_model(extents) -> ObjectModel:
    half = np.asarray(extents) / 2.0
    corners = np.array([[sx, sy, sz] for sx in (-1, 1) for sy in (-1, 1) for sz in (-1, 1)])
    return ObjectModel(
        "box", 0.1, corners * half, np.zeros((0, 3), np.int32), (corners * half,), (1, 1, 1)
    )


def rot_x(deg: float) -> np.ndarray:
    a = np.radians(deg)
    return np.array([[1, 0, 0], [0, np.cos(a), -np.sin(a)], [0, np.sin(a), np.cos(a)]])


PUDDING = (0.113, 0.090, 0.038)  # x, y, z in the model frame: the 38 mm side along z


def test_a_box_whose_only_fitting_side_points_up_is_not_graspable_from_above():
    s = sides(box_model(PUDDING), margin=0.002)
    assert s.fits.sum() == 1 and np.isclose(s.extents[s.fits][0], 0.038, atol=1e-6)
    assert not graspable_from_above(np.eye(3), s, 45.0)  # lying flat
    assert not graspable_from_above(rot_x(30), s, 45.0)  # leaning 30 degrees: still 60 up
    assert graspable_from_above(rot_x(60), s, 45.0)
    assert graspable_from_above(rot_x(90), s, 45.0)  # on its long edge


def test_turning_over_stands_it_on_its_broadest_face_that_leaves_the_fitting_side_flat():
    s = sides(box_model(PUDDING), margin=0.002)
    for start in (np.eye(3), rot_x(20), rot_x(180)):
        new = turned_over(start, s)
        assert graspable_from_above(new, s, 0.1)  # the 38 mm side exactly horizontal
        up = np.abs(new @ s.axes)[2]
        # it stands 90 mm tall on the 38 x 113 face, not 113 on the 38 x 90 one
        assert np.isclose(s.extents[np.argmax(up)], 0.090, atol=1e-6) and up.max() > 0.999
        assert np.allclose(new @ new.T, np.eye(3), atol=1e-9)


def test_sides_that_all_fit_or_none_need_no_turning():
    cube = sides(box_model((0.05, 0.05, 0.05)), margin=0.002)
    assert turned_over(np.eye(3), cube) is None and graspable_from_above(rot_x(33), cube, 45.0)
    gelatin = sides(box_model((0.0894, 0.0727, 0.0298)), margin=0.002)  # no side fits at all
    assert not gelatin.fits.any() and turned_over(np.eye(3), gelatin) is None


@pytest.mark.parametrize("a", [(0, 0, -1.0), (1.0, 0, 0), (0.6, 0, 0.8), (0, 0, 1.0)])
def test_the_aligning_rotation_is_a_proper_rotation_onto_the_target(a):
    a = np.asarray(a)
    r = aligning_rotation(a, np.array([0.0, 0.0, 1.0]))
    assert np.allclose(r @ a, [0, 0, 1], atol=1e-9)
    assert np.allclose(r @ r.T, np.eye(3), atol=1e-9) and np.isclose(np.linalg.det(r), 1.0)


@pytest.fixture(scope="module")
def sim(tmp_path_factory):
    with RobotSim(SimSettings(cache_dir=tmp_path_factory.mktemp("robot_cache"))) as s:
        yield s


def _lay_flat(sim, obj) -> None:
    """Put the object on the tray floor with its fitting side pointing straight up."""
    s = sides(obj.model, 0.002)
    fit = int(np.flatnonzero(s.fits)[0])
    r = aligning_rotation(s.axes[:, fit], np.array([0.0, 0.0, 1.0]))
    lay = sim.settings.layout
    z = lay.tray_floor_top_z - (obj.model.hull_points @ r.T)[:, 2].min() + 0.002
    xy = np.asarray(lay.tray_center_xy)
    q = quaternions_from_rotations(r[None])[0]
    pb.resetBasePositionAndOrientation(
        obj.body, [*xy.tolist(), float(z)], q.tolist(), physicsClientId=sim.client
    )
    settle(sim.client, [obj.body], sim.settings.pour, sim.settings.physics)


@pytest.mark.parametrize("name", ["008_pudding_box", "010_potted_meat_can"])
def test_a_box_lying_flat_in_the_tray_is_turned_and_stays_graspable(sim, name):
    sim.reset_scene(0, [name], right=False)
    assert sim.righted == []
    obj = sim.objects[0]
    _lay_flat(sim, obj)
    s = sides(obj.model, 0.002)
    limit = sim.settings.pour.righting_max_tilt_deg
    assert not graspable_from_above(body_transform(sim.client, obj.body)[:3, :3], s, limit)
    turned = right_objects(
        sim.client, sim.objects, sim.settings.layout, sim.settings.pour, sim.settings.physics
    )
    assert turned == [0]
    pose = body_transform(sim.client, obj.body)
    assert graspable_from_above(pose[:3, :3], s, limit)
    assert sim.state().objects_in_tray[0].name == name  # still in the tray, at rest on it
    assert pose[2, 3] < sim.settings.layout.tray_floor_top_z + 0.06


def _deepest_overlap_m(sim) -> float:
    """The deepest interpenetration between any two objects (0 when none touch)."""
    bodies = [o.body for o in sim.objects]
    depth = 0.0
    for i, a in enumerate(bodies):
        for b in bodies[i + 1 :]:
            for c in pb.getClosestPoints(a, b, 0.0, physicsClientId=sim.client):
                depth = max(depth, -c[8])
    return depth


def test_a_righted_scene_replays_and_holds_on_any_machine(sim):
    """Which objects a pour lays flat depends on the CPU's float rounding, so this checks what
    holds on any machine: the same seed and righting give the same scene twice on this one,
    righting only names objects that are in it, everything stays in the tray, nothing overlaps,
    and keeping the poured poses turns nothing."""
    kept = sim.reset_scene(1007, right=False)
    assert sim.righted == []
    first = sim.reset_scene(1007, right=True)
    turned = list(sim.righted)
    assert set(turned) <= {o.object_id for o in sim.objects}
    assert len(first.objects_in_tray) == len(kept.objects_in_tray) == 10
    assert _deepest_overlap_m(sim) < 0.005
    again = sim.reset_scene(1007, right=True)
    assert sim.righted == turned

    def pos(st):
        return {o.object_id: o.position for o in st.objects_in_tray + st.objects_out_of_tray}

    a, b = pos(first), pos(again)
    assert a.keys() == b.keys() and all(np.allclose(a[i], b[i], atol=1e-6) for i in a)
