"""Collision spheres fitted to the URDF's collision meshes: they enclose every mesh vertex, the
home pose is free of self-collision, and a share of random joint vectors is not (Panda, UR5)."""

from __future__ import annotations

import xml.etree.ElementTree as ET

import numpy as np
import pytest

from services.arms.collision_spheres import TARGET_RADIUS, arm_spheres, link_frames
from services.arms.description import preset
from services.arms.urdf_chain import _origin
from services.common.robot_data import resolve_mesh_path


@pytest.mark.parametrize("name", ["panda", "ur5"])
def test_spheres_enclose_every_collision_mesh_vertex(name):
    import trimesh

    d = preset(name)
    s = arm_spheres(d)
    frames = link_frames(d)
    root = ET.parse(str(d.urdf)).getroot()
    checked = 0
    for link in root.findall("link"):
        if link.get("name") not in frames:
            continue
        _, t = frames[link.get("name")]
        mine = np.array([lk == link.get("name") for lk in s.link])
        for col in link.findall("collision"):
            mesh = col.find("geometry/mesh")
            if mesh is None:
                continue
            v = trimesh.load(
                str(resolve_mesh_path(mesh.get("filename"), d.urdf)), force="mesh"
            ).vertices
            o = t @ _origin(col.find("origin"))
            v = v @ o[:3, :3].T + o[:3, 3]
            dist = np.linalg.norm(v[:, None] - s.centre[mine][None], axis=2) - s.radius[mine]
            assert dist.min(axis=1).max() <= 1e-6, link.get("name")
            checked += 1
    assert checked >= 7
    assert s.radius.max() <= TARGET_RADIUS + 0.01


@pytest.mark.parametrize("name", ["panda", "ur5"])
def test_home_is_free_and_some_random_poses_collide(name):
    d = preset(name)
    s = arm_spheres(d)
    assert not s.self_collision(d, np.array(d.home)[None])[0]
    q = np.random.default_rng(11).uniform(d.chain.lower, d.chain.upper, (500, d.chain.dof))
    hit = s.self_collision(d, q)
    assert 0.02 < hit.mean() < 0.6, hit.mean()
    # folding the arm onto itself collides: the elbow closed as far as it goes
    folded = np.array(d.home, dtype=float)
    k = 3 if name == "panda" else 2  # Panda's q4, UR5's elbow
    folded[k] = d.chain.lower[k] if name == "panda" else np.pi * 0.97
    assert s.self_collision(d, folded[None])[0]
