"""Training labels: does a frictionless antipodal grasp exist on the full mesh (section III-D)?

A frictionless antipodal grasp: at both contacts the surface normal is anti-parallel to the
direction its finger closes, and the contacts lie on one line along the closing direction. The
paper softens this for imperfect meshes by letting every vertex move by up to 1 mm and asking
whether an antipodal grasp exists under some perturbation. Here that becomes:

- contact regions: as the fingers close along the binormal, the left finger first meets the
  mesh points with the smallest y in the closing region, the right the largest; any point
  within 2 x 1 mm of that extreme may become the contact after perturbation;
- normals: moving a vertex by 1 mm tilts the faces around it; at the mesh scales here (faces of
  a few mm) we allow a contact normal within 15 degrees of the closing direction;
- co-linearity: a left and a right contact whose (approach, axis) coordinates lie in the same
  or neighbouring cells of a 2 x 1 mm grid: every pair within 2 mm of each other matches, and
  so may pairs up to 4 mm apart along each axis (the grid's price for being vectorized; the
  labels of the shipped datasets were made this way).

``contact_band_m`` and ``colinearity_m`` set the two 2 mm figures apart from the perturbation
(benchmarks/label_sensitivity.py measures how the labels and the classifier's errors move with
them); by default both are twice ``perturbation_m``.

The mesh is represented by dense surface samples (one per 1.5 x 1.5 mm, finer than the 2 mm
contact band) with their
face normals, and every candidate of a batch is evaluated at once.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from graspd.schema.errors import InvalidArgumentError
from services.common.validation import positive, positive_int
from services.detection.grasps import Grasps
from services.detection.hand import HandGeometry
from services.detection.images import points_in_closing_regions
from services.detection.neighbors import NeighborIndex


@dataclass(frozen=True)
class AntipodalParams:
    perturbation_m: float = 0.001
    normal_tolerance_deg: float = 15.0
    sample_spacing_m: float = 0.0015
    max_samples: int = 120_000
    contact_band_m: float | None = None  # default: 2 x perturbation_m
    colinearity_m: float | None = None  # grid cell; default: 2 x perturbation_m

    def __post_init__(self) -> None:
        for name in ("perturbation_m", "normal_tolerance_deg", "sample_spacing_m"):
            positive(getattr(self, name), name)
        positive_int(self.max_samples, "max_samples")
        for name in ("contact_band_m", "colinearity_m"):
            if getattr(self, name) is not None:
                positive(getattr(self, name), name)
        if self.normal_tolerance_deg >= 90.0:
            raise InvalidArgumentError(
                "normal_tolerance_deg", f"must be below 90, got {self.normal_tolerance_deg}"
            )

    @property
    def band(self) -> float:
        return 2.0 * self.perturbation_m if self.contact_band_m is None else self.contact_band_m

    @property
    def cell(self) -> float:
        return 2.0 * self.perturbation_m if self.colinearity_m is None else self.colinearity_m


@dataclass(frozen=True)
class MeshSurface:
    points: np.ndarray  # (S, 3)
    normals: np.ndarray  # (S, 3) outward face normals
    index: NeighborIndex
    density: float = 0.0  # samples per square metre of the mesh's surface

    @classmethod
    def from_trimesh(cls, mesh, params: AntipodalParams, seed: int = 0) -> MeshSurface:
        import trimesh

        count = int(min(params.max_samples, max(2000, mesh.area / params.sample_spacing_m**2)))
        points, faces = trimesh.sample.sample_surface_even(mesh, count, seed=seed)
        if len(points) < count // 2:  # even sampling can return few points on odd meshes
            points, faces = trimesh.sample.sample_surface(mesh, count, seed=seed)
        normals = np.asarray(mesh.face_normals)[faces]
        density = len(points) / float(mesh.area)
        return cls(np.asarray(points), normals, NeighborIndex(np.asarray(points)), density)


def _closing_sides(grasps: Grasps, surface: MeshSurface, hand: HandGeometry):
    """The mesh samples in each candidate's closing region: (candidate of each, its hand-frame
    coordinates, each candidate's lowest and highest y (where the left and the right finger
    first touch), the normal's component along the closing direction); None when empty."""
    n = len(grasps)
    if n == 0:
        return None
    region = points_in_closing_regions(grasps, surface.points, surface.index, hand)
    if len(region.candidate) == 0:
        return None
    c = region.candidate
    local = region.local.astype(np.float64)
    lo = np.full(n, np.inf)
    hi = np.full(n, -np.inf)
    np.minimum.at(lo, c, local[:, 1])
    np.maximum.at(hi, c, local[:, 1])
    rot = np.take(grasps.rotations, c, axis=0)
    n_y = np.einsum("pi,pi->p", rot[:, :, 1], np.take(surface.normals, region.point, axis=0))
    return c, local, lo, hi, n_y


def antipodal_labels(
    grasps: Grasps,
    surface: MeshSurface,
    hand: HandGeometry,
    params: AntipodalParams | None = None,
) -> np.ndarray:
    """(N,) bool: True where the candidate's fingers would close on an antipodal pair."""
    params = params or AntipodalParams()
    n = len(grasps)
    labels = np.zeros(n, dtype=bool)
    sides = _closing_sides(grasps, surface, hand)
    if sides is None:
        return labels
    c, local, lo, hi, n_y = sides
    y = local[:, 1]
    band = params.band
    cos_tol = np.cos(np.radians(params.normal_tolerance_deg))
    # Outward normals face the finger that touches them: -y on the left, +y on the right.
    left = (y <= lo[c] + band) & (n_y <= -cos_tol)
    right = (y >= hi[c] - band) & (n_y >= cos_tol)
    if not left.any() or not right.any():
        return labels
    cell = params.cell
    # In float32, as the stored datasets' labels were computed (cell boundaries are exact there).
    ij = np.floor(local[:, [0, 2]].astype(np.float32) / cell).astype(np.int64)
    span = int(np.ceil(max(hand.depth, hand.height) / cell)) + 4

    def keys(cand: np.ndarray, a: np.ndarray, b: np.ndarray) -> np.ndarray:
        return (cand * span + (a + 2)) * span + (b + span // 2)

    left_keys = np.unique(keys(c[left], ij[left, 0], ij[left, 1]))
    # A right contact matches a left one in the same or a neighbouring cell (within 2 mm).
    rc, ra, rb = c[right], ij[right, 0], ij[right, 1]
    shifted = [keys(rc, ra + da, rb + db) for da in (-1, 0, 1) for db in (-1, 0, 1)]
    right_keys = np.unique(np.concatenate(shifted))
    both = np.intersect1d(left_keys, right_keys, assume_unique=True)
    labels[np.unique(both // (span * span))] = True
    return labels


LABELS = ("reference", "pairwise")


@dataclass(frozen=True)
class ReferenceParams:
    """The reference implementation's "full antipodal" test (atenpas/gpd; docs/training.md,
    "The labels"): on each finger's side, the closing-region points within ``extremal_m`` of
    the extreme point that finger meets, whose outward normal lies within ``friction_cone_deg``
    of the direction facing that finger, are viable; the grasp is positive when both sides
    have viable points and at least ``min_viable`` of each side's lie where the two sides
    overlap in the approach and hand-axis directions.

    The reference counts points of a cloud voxelized at ``voxel_m``; here the mesh is sampled
    densely, so ``min_viable`` is counted as surface area: min_viable x voxel_m^2 of viable
    surface, in samples at the surface's density (54 samples at 1 mm spacing).
    """

    friction_cone_deg: float = 20.0  # cfg/generate_data.cfg: friction_coeff
    min_viable: int = 6  # cfg/generate_data.cfg: min_viable
    extremal_m: float = 0.003  # candidate/hand_set.cpp: the extremal threshold of the label
    voxel_m: float = 0.003  # cfg/generate_data.cfg: voxel_size, at which min_viable counts
    # 1 mm samples: with three samplings voting (dataset.py), two labellings agree on 99.7% of
    # the candidates (docs/training.md, "The labels"); 1.5 mm leaves 99.66%.
    sample_spacing_m: float = 0.001
    max_samples: int = 300_000

    def __post_init__(self) -> None:
        for name in ("friction_cone_deg", "extremal_m", "voxel_m", "sample_spacing_m"):
            positive(getattr(self, name), name)
        positive_int(self.min_viable, "min_viable")
        positive_int(self.max_samples, "max_samples")
        if self.friction_cone_deg >= 90.0:
            raise InvalidArgumentError(
                "friction_cone_deg", f"must be below 90, got {self.friction_cone_deg}"
            )

    def min_samples(self, density: float) -> int:
        """min_viable as a sample count at ``density`` samples per square metre."""
        return max(1, int(np.ceil(self.min_viable * self.voxel_m**2 * density - 1e-9)))


def reference_labels(
    grasps: Grasps,
    surface: MeshSurface,
    hand: HandGeometry,
    params: ReferenceParams | None = None,
) -> np.ndarray:
    """(N,) bool: the reference's full-antipodal label of each candidate on the mesh."""
    params = params or ReferenceParams()
    n = len(grasps)
    labels = np.zeros(n, dtype=bool)
    sides = _closing_sides(grasps, surface, hand)
    if sides is None:
        return labels
    c, local, lo, hi, n_y = sides
    y = local[:, 1]
    cos_cone = np.cos(np.radians(params.friction_cone_deg))
    # Outward normals face the finger that meets them: -y on the left, +y on the right.
    left = (y < lo[c] + params.extremal_m) & (n_y < -cos_cone)
    right = (y > hi[c] - params.extremal_m) & (n_y > cos_cone)
    if not left.any() or not right.any():
        return labels

    def extent(mask: np.ndarray, axis: int) -> tuple[np.ndarray, np.ndarray]:
        low, high = np.full(n, np.inf), np.full(n, -np.inf)
        np.minimum.at(low, c[mask], local[mask, axis])
        np.maximum.at(high, c[mask], local[mask, axis])
        return low, high

    inside = np.ones(len(c), dtype=bool)
    for axis in (0, 2):  # approach, hand axis: where both sides' viable points overlap
        l_lo, l_hi = extent(left, axis)
        r_lo, r_hi = extent(right, axis)
        bottom, top = np.maximum(l_lo, r_lo), np.minimum(l_hi, r_hi)
        inside &= (local[:, axis] >= bottom[c]) & (local[:, axis] <= top[c])
    need = params.min_samples(surface.density) if surface.density > 0 else params.min_viable
    n_left = np.bincount(c[left & inside], minlength=n)
    n_right = np.bincount(c[right & inside], minlength=n)
    return (n_left >= need) & (n_right >= need)


def label_candidates(
    grasps: Grasps,
    surface: MeshSurface,
    hand: HandGeometry,
    label: str,
    params: AntipodalParams | ReferenceParams | None = None,
) -> np.ndarray:
    """The label ``label`` ("reference" or "pairwise") of each candidate."""
    if label == "reference":
        return reference_labels(grasps, surface, hand, params)  # type: ignore[arg-type]
    if label == "pairwise":
        return antipodal_labels(grasps, surface, hand, params)  # type: ignore[arg-type]
    raise InvalidArgumentError("label", f"must be one of {LABELS}, got {label!r}")
