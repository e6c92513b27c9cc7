"""What the sensors see of an object: its visual mesh (the default) or its collision parts."""

from __future__ import annotations

import numpy as np
import pytest
from scipy.spatial import ConvexHull

from services.robot.__main__ import main as robot_main
from services.robot.api import RobotSettings
from services.robot.object_models import hull_triangles
from services.robot.scene import body_transform
from services.robot.settings import SensorSettings, SimSettings
from services.robot.sim import RobotSim

CLAMP = "051_large_clamp"  # V-HACD fills the gaps of its jaws and handle


def signed_volume(vertices: np.ndarray, faces: np.ndarray) -> float:
    a, b, c = (vertices[faces[:, i]] for i in range(3))
    return float(np.einsum("ij,ij->i", a, np.cross(b, c)).sum() / 6.0)


def test_hull_triangles_wind_every_part_outward():
    rng = np.random.default_rng(0)
    cube = np.array([[x, y, z] for x in (0, 1) for y in (0, 2) for z in (0, 3)], dtype=float)
    inner = rng.uniform(0.2, 0.8, size=(20, 3)) * [1, 2, 3]
    shifted = cube + np.array([0.5, 0.0, 0.0])
    vertices, faces = hull_triangles([np.vstack([cube, inner]), shifted])
    assert faces.dtype == np.int32 and vertices.shape == (16, 3)  # the parts' corners
    first = faces[faces.max(axis=1) < 8]
    second = faces[faces.min(axis=1) >= 8]
    assert len(first) + len(second) == len(faces)
    # Outward winding: each closed part's signed volume is its volume, never negative.
    assert signed_volume(vertices, first) == pytest.approx(6.0)
    assert signed_volume(vertices, second) == pytest.approx(6.0)
    centre = cube.mean(axis=0)
    a, b, c = (vertices[first[:, i]] for i in range(3))
    normals = np.cross(b - a, c - a)
    assert np.all(np.einsum("ij,ij->i", normals, (a + b + c) / 3 - centre) > 0)


def test_the_sensors_see_the_mesh_unless_asked():
    assert SensorSettings().surface == "visual"
    assert RobotSettings().sensor_surface == "visual"


def test_an_unknown_surface_is_refused_with_the_field_named(capsys, monkeypatch):
    with pytest.raises(ValueError, match=r"sensors\.surface"):
        SensorSettings(surface="mesh")
    assert robot_main(["--sensor-surface", "mesh"]) == 2
    assert "--sensor-surface: Input should be 'visual' or 'collision'" in capsys.readouterr().err
    monkeypatch.setenv("GRASPD_ROBOT_SENSOR_SURFACE", "mesh")
    assert robot_main([]) == 2  # from the environment: refused before anything starts
    assert "--sensor-surface" in capsys.readouterr().err


def depth_inside_parts(sim: RobotSim) -> np.ndarray:
    """For each point of a noise-free passive cloud of the scene's one object: how deep it
    lies inside the object's deepest-containing collision part (negative: outside all)."""
    obj = sim.objects[0]
    cloud = sim.capture("passive", noise=False).points
    t = body_transform(sim.client, obj.body)
    local = (cloud - t[:3, 3]) @ t[:3, :3]
    depth = np.full(len(local), -np.inf)
    for part in obj.model.hulls:
        eq = ConvexHull(part).equations
        depth = np.maximum(depth, -(local @ eq[:, :3].T + eq[:, 3]).max(axis=1))
    return depth


@pytest.mark.parametrize("surface", ["collision", "visual"])
def test_the_sensors_see_the_surface_asked_for(surface, tmp_path):
    settings = SimSettings(cache_dir=tmp_path, sensors=SensorSettings(surface=surface))
    with RobotSim(settings) as sim:
        sim.reset_scene(0, [CLAMP])
        depth = depth_inside_parts(sim)
    on_object = depth[depth > -0.005]  # the rest is tray and table
    assert len(on_object) > 1_000
    deep = float(np.mean(on_object > 0.003))
    if surface == "collision":
        # On the parts' union: no point inside any part.
        assert on_object.max() < 0.001
    else:
        # The mesh lies inside the parts where V-HACD filled it (measured: 3.1% at seed 0).
        assert deep > 0.01
