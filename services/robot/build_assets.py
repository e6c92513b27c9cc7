"""Precompute the objects' collision hulls into services/robot/assets/hulls/ (run once).

    python -m services.robot.build_assets [--only NAME ...]

V-HACD on the ten concave test objects takes about a minute on 2 cores; the convex ones take
a second. Each file is headed by the key of the mesh and parameters it was made from, so the
simulation uses a shipped file only while it still matches (see object_models.py).
"""

from __future__ import annotations

import argparse
import sys
import time

import numpy as np

from graspd.schema.files import write_atomic
from services.common.objects import TEST_OBJECTS, load_mesh
from services.robot.object_models import (
    DECOMPOSED,
    HULLS_DIR,
    VHACD_PARAMS,
    convex_hulls,
    mesh_key,
    write_hulls_obj,
)


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(prog="python -m services.robot.build_assets", description=__doc__)
    p.add_argument("--only", nargs="*", help="object names (default: all 27 test objects)")
    args = p.parse_args(argv)
    names = args.only or list(TEST_OBJECTS)
    for name in names:
        t0 = time.perf_counter()
        info = TEST_OBJECTS[name]
        mesh = load_mesh(info)
        vertices = np.asarray(mesh.vertices, dtype=np.float64)
        faces = np.asarray(mesh.faces, dtype=np.int32)
        key = mesh_key(vertices, faces, VHACD_PARAMS if name in DECOMPOSED else {})
        hulls = convex_hulls(info, vertices, faces)
        write_atomic(HULLS_DIR / f"{name}.obj", write_hulls_obj(hulls, key))
        print(
            f"{name}: {len(hulls)} hull(s), {sum(len(h) for h in hulls)} vertices, "
            f"{time.perf_counter() - t0:.1f} s",
            flush=True,
        )
    return 0


if __name__ == "__main__":
    sys.exit(main())
