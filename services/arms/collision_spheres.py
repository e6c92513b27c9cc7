"""Collision spheres fitted to an arm's URDF collision geometry, and its self-collision pairs.

Every collision element of the links on the chain (and of the links fixed to them: a hand, a
flange) is sampled on its surface (meshes through trimesh, boxes, cylinders and spheres
exactly), and each link's samples get the fewest spheres, up to MAX_SPHERES, whose radius
stays under TARGET_RADIUS: k-means from a farthest-point start (deterministic), each sphere
grown to enclose the samples assigned to it. The spheres enclose the sampled surface, so they
are conservative by construction (tests check every mesh vertex lies inside them).

Self-collision pairs: two spheres of links that are neither the same rigid body, nor joined by
a moving joint of the chain (a link fixed to a body counts as that body), nor listed as never
colliding in the arm's SRDF (``disable_collisions``), nor overlapping at the home pose (parts
that touch by design), nor overlapping in nearly every configuration (ALWAYS_FRACTION of
ALWAYS_SAMPLES seeded random ones: shells that sit around one joint, such as Baxter's elbow
covers), as MoveIt's setup assistant decides which pairs to leave out.
"""

from __future__ import annotations

import itertools
import xml.etree.ElementTree as ET
from dataclasses import dataclass
from functools import cached_property
from pathlib import Path

import numpy as np

from services.arms.description import ArmDescription
from services.arms.urdf_chain import _origin
from services.common.robot_data import resolve_mesh_path

TARGET_RADIUS = 0.06  # metres: a link longer than about twice this gets more than one sphere
MAX_SPHERES = 24
SAMPLES = 3000
ALWAYS_SAMPLES = 1000
ALWAYS_FRACTION = 0.9


@dataclass(frozen=True)
class Spheres:
    """M spheres, each fixed in one chain frame (-1: the base; i: joint i's child link)."""

    frame: np.ndarray  # (M,) int
    centre: np.ndarray  # (M, 3) in that frame
    radius: np.ndarray  # (M,)
    link: tuple[str, ...]  # (M,) the URDF link each was fitted to
    pairs: np.ndarray  # (P, 2) sphere indices checked against each other

    def world(self, d: ArmDescription, q: np.ndarray) -> np.ndarray:
        """(N, M, 3) sphere centres in the base frame (one matrix product per chain frame)."""
        frames = d.chain.frames(q)  # (N, dof + 1, 4, 4)
        out = np.empty((len(frames), len(self.radius), 3))
        for f in np.unique(self.frame):
            idx = np.flatnonzero(self.frame == f)
            c = self.centre[idx]
            if f < 0:  # the base
                out[:, idx] = c
                continue
            t = frames[:, f]
            out[:, idx] = np.swapaxes(t[:, :3, :3] @ c.T, 1, 2) + t[:, None, :3, 3]
        return out

    @cached_property
    def _links(self):
        """Per link: its spheres and one sphere bounding them; per pair of links, the sphere
        pairs between them."""
        names = sorted(set(self.link))
        which = np.array([names.index(lk) for lk in self.link])
        centre = np.zeros((len(names), 3))
        radius = np.zeros(len(names))
        frame = np.zeros(len(names), dtype=int)
        for i in range(len(names)):
            idx = np.flatnonzero(which == i)
            centre[i] = self.centre[idx].mean(axis=0)
            radius[i] = (
                np.linalg.norm(self.centre[idx] - centre[i], axis=1) + self.radius[idx]
            ).max()
            frame[i] = self.frame[idx[0]]
        groups: dict[tuple[int, int], list[int]] = {}
        for k, (a, b) in enumerate(self.pairs):
            groups.setdefault((int(which[a]), int(which[b])), []).append(k)
        link_pairs = np.array(list(groups), dtype=int).reshape(-1, 2)
        members = [np.array(v) for v in groups.values()]
        bounds = Spheres(frame, centre, radius, tuple(names), link_pairs)
        return bounds, members

    def self_collision(self, d: ArmDescription, q: np.ndarray) -> np.ndarray:
        """(N,) True where any pair of spheres overlaps: links' bounding spheres first, then
        the spheres of the pairs of links whose bounds meet."""
        q = np.atleast_2d(q)
        bounds, members = self._links
        hit = np.zeros(len(q), dtype=bool)
        if not len(bounds.pairs):
            return hit
        lc = bounds.world(d, q)
        a, b = bounds.pairs[:, 0], bounds.pairs[:, 1]
        diff = lc[:, a] - lc[:, b]
        near = np.einsum("npi,npi->np", diff, diff) < (bounds.radius[a] + bounds.radius[b]) ** 2
        if not near.any():
            return hit
        c = self.world(d, q[near.any(axis=1)])
        rows = np.flatnonzero(near.any(axis=1))
        sub = near[rows]
        for k in np.flatnonzero(sub.any(axis=0)):
            r = np.flatnonzero(sub[:, k])
            pairs = self.pairs[members[k]]
            pa, pb = pairs[:, 0], pairs[:, 1]
            dd = c[r][:, pa] - c[r][:, pb]
            reach = (self.radius[pa] + self.radius[pb]) ** 2
            hit[rows[r]] |= (np.einsum("npi,npi->np", dd, dd) < reach).any(axis=1)
        return hit


def _surface(geom: ET.Element, urdf: Path, rng: np.random.Generator) -> np.ndarray:
    """(S, 3) points on one collision geometry's surface, in its element's frame."""
    mesh = geom.find("mesh")
    if mesh is not None:
        import trimesh

        from services.arms.meshes import read_mesh

        path = resolve_mesh_path(mesh.get("filename"), urdf)
        m = read_mesh(path)
        scale = np.array([float(v) for v in mesh.get("scale", "1 1 1").split()])
        pts, _ = trimesh.sample.sample_surface(m, SAMPLES, seed=int(rng.integers(2**31)))
        return np.vstack([pts, m.vertices]) * scale
    box = geom.find("box")
    if box is not None:
        half = np.array([float(v) for v in box.get("size").split()]) / 2
        u = rng.uniform(-1, 1, (SAMPLES, 3))
        axis = rng.integers(0, 3, SAMPLES)
        u[np.arange(SAMPLES), axis] = np.sign(u[np.arange(SAMPLES), axis])
        corners = np.array(list(itertools.product((-1, 1), repeat=3)))
        return np.vstack([u, corners]) * half
    cyl = geom.find("cylinder")
    if cyl is not None:
        r, length = float(cyl.get("radius")), float(cyl.get("length"))
        a = rng.uniform(0, 2 * np.pi, SAMPLES)
        z = rng.uniform(-length / 2, length / 2, SAMPLES)
        caps = rng.uniform(0, 1, SAMPLES) < 0.3
        rr = np.where(caps, r * np.sqrt(rng.uniform(0, 1, SAMPLES)), r)
        z = np.where(caps, np.sign(z) * length / 2, z)
        return np.stack([rr * np.cos(a), rr * np.sin(a), z], axis=1)
    sph = geom.find("sphere")
    if sph is not None:
        v = rng.normal(size=(SAMPLES, 3))
        return v / np.linalg.norm(v, axis=1, keepdims=True) * float(sph.get("radius"))
    return np.zeros((0, 3))


def fit_spheres(points: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """The fewest spheres (centres (k, 3), radii (k,)) enclosing ``points`` with radii under
    TARGET_RADIUS, up to MAX_SPHERES."""
    for k in range(1, MAX_SPHERES + 1):
        centres = _kmeans(points, k)
        d = np.linalg.norm(points[:, None] - centres[None], axis=2)
        label = d.argmin(axis=1)
        radii = np.array([d[label == j, j].max(initial=0.0) for j in range(k)])
        if radii.max() <= TARGET_RADIUS or k == MAX_SPHERES:
            keep = np.bincount(label, minlength=k) > 0
            return centres[keep], radii[keep] + 1e-4
    raise AssertionError("unreachable")


def _kmeans(points: np.ndarray, k: int, iterations: int = 20) -> np.ndarray:
    centres = [points[np.argmax(np.linalg.norm(points - points.mean(axis=0), axis=1))]]
    for _ in range(1, k):  # farthest-point start
        d = np.min(np.linalg.norm(points[:, None] - np.array(centres)[None], axis=2), axis=1)
        centres.append(points[np.argmax(d)])
    c = np.array(centres)
    for _ in range(iterations):
        label = np.linalg.norm(points[:, None] - c[None], axis=2).argmin(axis=1)
        for j in range(k):
            if (label == j).any():
                c[j] = points[label == j].mean(axis=0)
    return c


def _srdf_disabled(srdf: Path | None) -> set[frozenset[str]]:
    if srdf is None or not Path(srdf).is_file():
        return set()
    root = ET.parse(str(srdf)).getroot()
    return {frozenset((e.get("link1"), e.get("link2"))) for e in root.iter("disable_collisions")}


def link_frames(d: ArmDescription) -> dict[str, tuple[int, np.ndarray]]:
    """Each link rigidly attached to the chain: (chain frame, T_frame_link)."""
    root = ET.parse(str(d.urdf)).getroot()
    chain_index = {j.name: i for i, j in enumerate(d.chain.joints)}
    children: dict[str, list[ET.Element]] = {}
    for j in root.findall("joint"):
        children.setdefault(j.find("parent").get("link"), []).append(j)
    frames = {d.base_link: (-1, np.eye(4))}
    todo = [d.base_link]
    while todo:
        link = todo.pop()
        frame, t = frames[link]
        for j in children.get(link, []):
            child = j.find("child").get("link")
            if j.get("name") in chain_index:
                frames[child] = (chain_index[j.get("name")], np.eye(4))
            elif j.get("type", "fixed") == "fixed":
                frames[child] = (frame, t @ _origin(j.find("origin")))
            else:
                continue  # a joint off the chain (the fingers): not part of the arm's body
            todo.append(child)
    return frames


_BUILT: dict[tuple, Spheres] = {}


def arm_spheres(d: ArmDescription) -> Spheres:
    """The arm's spheres and self-collision pairs (fitted once per description and cached)."""
    key = (str(d.urdf), d.base_link, d.tool_link, str(d.srdf), tuple(d.home))
    if key not in _BUILT:
        _BUILT[key] = _build(d)
    return _BUILT[key]


def _build(d: ArmDescription) -> Spheres:
    rng = np.random.default_rng(0)
    frames = link_frames(d)
    root = ET.parse(str(d.urdf)).getroot()
    frame_of, centre, radius, link_of = [], [], [], []
    for link in root.findall("link"):
        name = link.get("name")
        if name not in frames:
            continue
        frame, t = frames[name]
        pts = []
        for col in link.findall("collision"):
            geom = col.find("geometry")
            local = _surface(geom, Path(d.urdf), rng)
            if len(local):
                o = t @ _origin(col.find("origin"))
                pts.append(local @ o[:3, :3].T + o[:3, 3])
        if not pts:
            continue
        c, r = fit_spheres(np.vstack(pts))
        frame_of += [frame] * len(r)
        centre.append(c)
        radius.append(r)
        link_of += [name] * len(r)
    spheres = Spheres(
        np.array(frame_of),
        np.vstack(centre),
        np.concatenate(radius),
        tuple(link_of),
        np.zeros((0, 2), int),
    )
    disabled = _srdf_disabled(d.srdf)
    home = spheres.world(d, np.array(d.home)[None])[0]
    pairs = []
    for a, b in itertools.combinations(range(len(spheres.radius)), 2):
        la, lb = spheres.link[a], spheres.link[b]
        # one rigid body, or two a joint joins (links fixed to a body count as that body)
        if abs(int(spheres.frame[a]) - int(spheres.frame[b])) <= 1:
            continue
        if frozenset((la, lb)) in disabled:
            continue
        if np.linalg.norm(home[a] - home[b]) < spheres.radius[a] + spheres.radius[b]:
            continue  # touching at home: parts that sit together by design
        pairs.append((a, b))
    pairs = np.array(pairs, int).reshape(-1, 2)
    chain = d.chain
    q = np.random.default_rng(1).uniform(chain.lower, chain.upper, (ALWAYS_SAMPLES, chain.dof))
    c = spheres.world(d, q)
    a, b = pairs[:, 0], pairs[:, 1]
    gap = np.linalg.norm(c[:, a] - c[:, b], axis=-1) - (spheres.radius[a] + spheres.radius[b])
    pairs = pairs[(gap < 0).mean(axis=0) < ALWAYS_FRACTION]
    return Spheres(spheres.frame, spheres.centre, spheres.radius, spheres.link, pairs)
