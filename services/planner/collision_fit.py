"""Offline: fit boxes to the URDF's two collision meshes (torso, pedestal) and write an asset.

    python -m services.planner.collision_fit   # rewrites services/planner/assets/baxter_boxes.json

Every other collision element of Baxter's URDF is already a primitive (cylinders, boxes,
spheres), which collision_model.py turns into spheres directly. The torso and pedestal are
meshes, and their convex hulls are badly bloated (docs/robot.md: a self-collision check with
the torso hull always reports the upper elbow; the pedestal hull reaches x 0.18-0.27 m at
z -0.1 to -0.3 m where the real column stops at 0.16 m). So each mesh is cut into horizontal
slabs (``SLAB`` thick), each slab gets the axis-aligned box of the mesh surface inside it, and
consecutive slabs whose boxes differ by less than ``MERGE_TOL`` are merged. The boxes enclose
the mesh (conservative) but follow its outline with height.

The DAE files are read with xml.etree (COLLADA is XML; no pycollada needed) and the surface is
sampled densely (trimesh.sample) so that faces crossing a slab are represented inside it.
"""

from __future__ import annotations

import itertools
import json
from pathlib import Path

import numpy as np
import trimesh

from graspd.schema.files import write_atomic
from services.arms.meshes import read_dae
from services.planner.robot_model import default_urdf_path, parse_urdf

ASSET = Path(__file__).with_name("assets") / "baxter_boxes.json"
SLAB = 0.04  # metres
MERGE_TOL = 0.01  # metres
SAMPLES = 300_000


def slab_boxes(mesh: trimesh.Trimesh, slab: float = SLAB, merge_tol: float = MERGE_TOL):
    """Axis-aligned boxes (lo (3,), hi (3,)) covering the mesh surface slab by slab in z."""
    pts, _ = trimesh.sample.sample_surface(mesh, SAMPLES, seed=0)
    pts = np.concatenate([pts, mesh.vertices])
    z0, z1 = float(pts[:, 2].min()), float(pts[:, 2].max())
    edges = np.append(np.arange(z0, z1, slab), z1 + 1e-9)
    boxes: list[list[np.ndarray]] = []
    for a, b in itertools.pairwise(edges):
        s = pts[(pts[:, 2] >= a) & (pts[:, 2] <= b)]
        if len(s) == 0:
            continue
        lo = np.array([s[:, 0].min(), s[:, 1].min(), a])
        hi = np.array([s[:, 0].max(), s[:, 1].max(), b])
        if boxes:
            plo, phi = boxes[-1]
            same = np.all(np.abs(plo[:2] - lo[:2]) < merge_tol) and np.all(
                np.abs(phi[:2] - hi[:2]) < merge_tol
            )
            if same and abs(phi[2] - a) < 1e-6:
                boxes[-1] = [np.minimum(plo, lo), np.maximum(phi, hi)]
                continue
        boxes.append([lo, hi])
    return boxes


def fit(urdf_path: Path | None = None) -> dict:
    urdf = parse_urdf(urdf_path or default_urdf_path())
    out: dict[str, list[dict]] = {}
    for link in ("torso", "pedestal"):
        shapes = [s for s in urdf.collisions[link] if s.kind == "mesh"]
        if len(shapes) != 1 or not np.allclose(shapes[0].origin, np.eye(4)):
            raise ValueError(f"{link}: expected one mesh at the link origin")
        # Both links are fixed to ``base`` at the identity, so these boxes are base-frame boxes.
        if not np.allclose(urdf.fixed_transform("base", link), np.eye(4)):
            raise ValueError(f"{link} is not at the base origin")
        mesh = read_dae(shapes[0].mesh)
        mesh.apply_scale(shapes[0].size)
        out[link] = [
            {"lo": np.round(lo, 4).tolist(), "hi": np.round(hi, 4).tolist()}
            for lo, hi in slab_boxes(mesh)
        ]
    return {
        "source": "example-robot-data 6.0.0 baxter_description collision meshes",
        "method": f"axis-aligned box per {SLAB} m z slab, merged within {MERGE_TOL} m",
        "frame": "base",
        "boxes": out,
    }


def main() -> int:
    data = fit()
    write_atomic(ASSET, json.dumps(data, indent=1) + "\n")
    for link, boxes in data["boxes"].items():
        print(f"{link}: {len(boxes)} boxes")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
