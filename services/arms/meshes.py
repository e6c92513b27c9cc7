"""Collision meshes from URDFs: COLLADA (DAE) read with xml.etree, no pycollada needed; STL and
the rest through trimesh."""

from __future__ import annotations

import xml.etree.ElementTree as ET
from pathlib import Path

import numpy as np
import trimesh


def read_dae(path: Path) -> trimesh.Trimesh:
    """Triangles of every <triangles>/<polylist> (all triangles) of a COLLADA file, in metres."""
    root = ET.parse(path).getroot()
    ns = root.tag.split("}")[0] + "}" if root.tag.startswith("{") else ""
    unit = root.find(f"{ns}asset/{ns}unit")
    scale = float(unit.get("meter", "1")) if unit is not None else 1.0
    positions = [a for a in root.iter(f"{ns}float_array") if "positions" in a.get("id", "")]
    if len(positions) != 1:
        raise ValueError(f"{path}: expected one positions array, found {len(positions)}")
    vertices = np.array(positions[0].text.split(), dtype=np.float64).reshape(-1, 3) * scale
    faces = []
    for tag in ("triangles", "polylist"):
        for prim in root.iter(f"{ns}{tag}"):
            inputs = prim.findall(f"{ns}input")
            stride = max(int(i.get("offset")) for i in inputs) + 1
            offset = next(int(i.get("offset")) for i in inputs if i.get("semantic") == "VERTEX")
            vcount = prim.find(f"{ns}vcount")
            if vcount is not None and set(vcount.text.split()) != {"3"}:
                raise ValueError(f"{path}: only triangles are supported")
            idx = np.array(prim.find(f"{ns}p").text.split(), dtype=np.int64).reshape(-1, stride)
            faces.append(idx[:, offset].reshape(-1, 3))
    return trimesh.Trimesh(vertices, np.concatenate(faces), process=False)


def read_mesh(path: Path) -> trimesh.Trimesh:
    """A collision mesh file (DAE, STL, OBJ, ...) as one triangle mesh."""
    if Path(path).suffix.lower() == ".dae":
        return read_dae(Path(path))
    return trimesh.load(str(path), force="mesh")
