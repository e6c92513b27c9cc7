"""Procedural object families for training: revolved bottles and cans with rims and caps, cups,
mugs with handles, bowls (hollow shells), boxes of random aspect, capsules, cones, tori, and L-
and T-shapes, each drawn from its own seeded stream (family, index).

Sizes: the extent a gripper closes across spans the detector's 1.5-8.5 cm aperture range; the
other extents stay within 20 cm. Every mesh is watertight (revolved closed profiles, primitives,
and manifold3d's booleans for handles and the L/T unions).
"""

from __future__ import annotations

import hashlib

import numpy as np

FAMILIES = (
    "bottle", "can", "cup", "mug", "bowl", "box", "capsule", "cone", "torus", "lshape", "tshape",
)  # fmt: skip
CLOSE_MIN_M, CLOSE_MAX_M, LONG_MAX_M = 0.015, 0.085, 0.20


def _rng(family: str, index: int) -> np.random.Generator:
    digest = hashlib.sha256(f"{family}/{index}".encode()).digest()
    return np.random.default_rng(int.from_bytes(digest[:8], "little"))


def _revolve(profile: list[tuple[float, float]]):
    """A solid of revolution about z from a (radius, z) polyline that starts and ends on the
    axis, so the surface closes."""
    import trimesh

    return trimesh.creation.revolve(np.asarray(profile, dtype=np.float64), sections=64)


def family_mesh(family: str, index: int):
    import trimesh

    r = _rng(family, index)
    radius = r.uniform(CLOSE_MIN_M, CLOSE_MAX_M) / 2  # a closing extent of 1.5-8.5 cm
    if family == "bottle":
        h = r.uniform(0.08, 0.20)
        neck = radius * r.uniform(0.3, 0.5)
        cap = neck * r.uniform(1.05, 1.3)
        body, shoulder = h * r.uniform(0.55, 0.7), h * r.uniform(0.1, 0.15)
        top = h - r.uniform(0.01, 0.02)
        profile = [(0, 0), (radius, 0), (radius, body), (neck, body + shoulder),
                   (neck, top), (cap, top), (cap, h), (0, h)]  # fmt: skip
        return _revolve(profile)
    if family == "can":
        h, rim = r.uniform(0.05, 0.18), r.uniform(0.001, 0.003)  # the rims stand 1-3 mm proud
        wall = radius - rim
        profile = [(0, 0), (radius, 0), (radius, 0.004), (wall, 0.007), (wall, h - 0.007),
                   (radius, h - 0.004), (radius, h), (0, h)]  # fmt: skip
        return _revolve(profile)
    if family in ("cup", "mug"):
        h, t = r.uniform(0.06, 0.14), r.uniform(0.003, 0.006)
        top = radius
        bottom = radius * (r.uniform(0.7, 0.95) if family == "cup" else 1.0)
        profile = [(0, 0), (bottom, 0), (top, h), (top - t, h), (bottom - t, t), (0, t)]
        cup = _revolve(profile)
        if family == "cup":
            return cup
        tube = r.uniform(0.004, 0.007)
        handle = trimesh.creation.torus(h * 0.3, tube, major_sections=48, minor_sections=16)
        handle.apply_transform(trimesh.transformations.rotation_matrix(np.pi / 2, [1, 0, 0]))
        handle.apply_translation([top + h * 0.3 - tube, 0, h / 2])
        cavity = trimesh.creation.cylinder(radius=top - t, height=h, sections=64)
        cavity.apply_translation([0, 0, h / 2 + t])
        solid = trimesh.boolean.union([cup, handle], engine="manifold")
        return trimesh.boolean.difference([solid, cavity], engine="manifold")
    if family == "bowl":
        h, t = r.uniform(0.03, 0.08), r.uniform(0.003, 0.006)
        ang = np.linspace(0, np.pi / 2, 12)
        outer = [(radius * np.sin(a) + 1e-4, h - h * np.cos(a)) for a in ang]
        inner = [((radius - t) * np.sin(a), h - (h - t) * np.cos(a)) for a in ang[::-1]]
        return _revolve([(0, 0), *outer[1:], *inner[:-1], (0, t)])
    if family == "box":
        extents = [2 * radius, r.uniform(2 * radius, LONG_MAX_M), r.uniform(0.02, LONG_MAX_M)]
        return trimesh.creation.box(extents=r.permutation(extents))
    if family == "capsule":
        return trimesh.creation.capsule(
            height=r.uniform(0.0, LONG_MAX_M - 2 * radius), radius=radius
        )
    if family == "cone":
        return trimesh.creation.cone(radius=radius, height=r.uniform(0.03, LONG_MAX_M), sections=64)
    if family == "torus":
        tube = r.uniform(CLOSE_MIN_M, 0.04) / 2
        return trimesh.creation.torus(
            radius + tube * r.uniform(0.5, 2.0), tube, major_sections=64, minor_sections=24
        )
    if family in ("lshape", "tshape"):
        t = 2 * radius  # the bars' thickness: what the fingers close across
        a, b, w = r.uniform(0.06, LONG_MAX_M), r.uniform(0.04, 0.15), r.uniform(t, 0.08)
        bar = trimesh.creation.box(extents=[a, t, w])
        stem = trimesh.creation.box(extents=[t, b, w])
        if family == "lshape":
            stem.apply_translation([-a / 2 + t / 2, b / 2 - t / 2, 0])
        else:
            stem.apply_translation([0, b / 2 - t / 2, 0])
        return trimesh.boolean.union([bar, stem], engine="manifold")
    raise ValueError(f"unknown family {family!r}")


def rescale_random_urdf(mesh, index: int):
    """pybullet_data's random_urdfs blob ``index`` scaled in its oriented box: the closing
    extent (the smallest) to 1.5-8.5 cm, the others by the same factor, capped at 20 cm along
    the box's axes (a blob's diagonal can still reach a little beyond)."""
    if len(mesh.faces) == 0:
        raise ValueError("empty or unreadable mesh")
    r = _rng("random_urdf", index)
    to_box = np.linalg.inv(mesh.bounding_box_oriented.primitive.transform)
    mesh = mesh.copy()
    mesh.apply_transform(to_box)
    extents = mesh.bounding_box.extents
    factor = r.uniform(CLOSE_MIN_M, CLOSE_MAX_M) / float(np.min(extents))
    scale = np.minimum(extents * factor, LONG_MAX_M) / extents
    mesh.apply_transform(np.diag([*scale, 1.0]))
    return mesh
