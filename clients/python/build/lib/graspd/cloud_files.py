"""Point-cloud files read with numpy alone: PCD (ascii, binary), PLY (ascii, binary), XYZ
text and NPY, so that ``graspd detect SCAN --server ADDR`` needs no open3d.

A PCD in binary_compressed form is read through open3d when it is installed (the detection
extra has it); the error says so when it is not.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from graspd.schema.errors import InvalidArgumentError

_PCD_TYPES = {
    ("F", 4): "f4",
    ("F", 8): "f8",
    ("I", 1): "i1",
    ("I", 2): "i2",
    ("I", 4): "i4",
    ("I", 8): "i8",
    ("U", 1): "u1",
    ("U", 2): "u2",
    ("U", 4): "u4",
    ("U", 8): "u8",
}
_PLY_TYPES = {
    "char": "i1",
    "int8": "i1",
    "uchar": "u1",
    "uint8": "u1",
    "short": "i2",
    "int16": "i2",
    "ushort": "u2",
    "uint16": "u2",
    "int": "i4",
    "int32": "i4",
    "uint": "u4",
    "uint32": "u4",
    "float": "f4",
    "float32": "f4",
    "double": "f8",
    "float64": "f8",
}
FIELD = "cloud"


def read_points(path: str | Path) -> np.ndarray:
    """(N, 3) float64 points of a PCD, PLY, XYZ or NPY file (NaN points kept, as sent)."""
    p = Path(path)
    if not p.is_file():
        raise InvalidArgumentError(FIELD, f"no such file: {p}")
    suffix = p.suffix.lower()
    if suffix == ".npy":
        points = _read_npy(p)
    elif suffix == ".pcd":
        points = _read_pcd(p)
    elif suffix == ".ply":
        points = _read_ply(p)
    elif suffix in (".xyz", ".txt", ".pts"):
        points = _xyz(np.loadtxt(p, ndmin=2, usecols=(0, 1, 2)), p)
    else:
        raise InvalidArgumentError(FIELD, f"{p}: unknown format {suffix!r} (PCD, PLY, XYZ, NPY)")
    if len(points) == 0:
        raise InvalidArgumentError(FIELD, f"{p} holds no points")
    return points


def _xyz(a: np.ndarray, p: Path) -> np.ndarray:
    if a.ndim != 2 or a.shape[1] < 3:
        raise InvalidArgumentError(FIELD, f"{p}: expected N x 3 coordinates, got {a.shape}")
    return np.ascontiguousarray(a[:, :3], dtype=np.float64)


def _read_npy(p: Path) -> np.ndarray:
    a = np.load(p, allow_pickle=False)
    if a.ndim == 3 and a.shape[2] == 3:  # an organized cloud, H x W x 3
        a = a.reshape(-1, 3)
    return _xyz(a, p)


def _header(f, first: bytes, end_key: bytes) -> tuple[list[bytes], int]:
    lines = [first]
    while not lines[-1].startswith(end_key):
        line = f.readline()
        if not line:
            raise InvalidArgumentError(FIELD, f"header has no {end_key.decode()!r} line")
        lines.append(line.strip())
    return lines, f.tell()


def _read_pcd(p: Path) -> np.ndarray:
    with open(p, "rb") as f:
        lines, offset = _header(f, f.readline().strip(), b"DATA")
    head = {}
    for line in lines:
        if line and not line.startswith(b"#"):
            key, *values = line.decode("ascii", "replace").split()
            head[key.upper()] = values
    try:
        fields = head["FIELDS"]
        sizes = [int(s) for s in head["SIZE"]]
        types = head["TYPE"]
        counts = [int(c) for c in head.get("COUNT", ["1"] * len(fields))]
        n = int(head["POINTS"][0])
        data = head["DATA"][0].lower()
    except (KeyError, IndexError, ValueError) as exc:
        raise InvalidArgumentError(FIELD, f"{p}: malformed PCD header ({exc})") from None
    if not {"x", "y", "z"} <= set(fields):
        raise InvalidArgumentError(FIELD, f"{p}: PCD has no x, y, z fields ({fields})")
    if data == "ascii":
        cols = np.cumsum([0, *counts])
        usecols = [int(cols[fields.index(k)]) for k in "xyz"]
        body = np.loadtxt(p, skiprows=len(lines), usecols=usecols, ndmin=2)
        return _xyz(body, p)
    if data == "binary":
        try:
            dtype = np.dtype(
                [
                    (name, "<" + _PCD_TYPES[(t.upper(), s)], (c,) if c > 1 else ())
                    for name, s, t, c in zip(fields, sizes, types, counts, strict=True)
                ]
            )
        except (KeyError, ValueError) as exc:
            raise InvalidArgumentError(FIELD, f"{p}: unsupported PCD field type {exc}") from None
        rec = np.fromfile(p, dtype=dtype, count=n, offset=offset)
        if len(rec) < n:
            raise InvalidArgumentError(FIELD, f"{p}: {len(rec)} of {n} points present")
        return np.stack([rec[k].astype(np.float64) for k in "xyz"], axis=1)
    try:
        import open3d as o3d
    except ImportError:
        raise InvalidArgumentError(
            FIELD, f"{p}: PCD DATA {data} needs open3d (the detection extra) to read"
        ) from None
    pcd = o3d.io.read_point_cloud(str(p), remove_nan_points=False, remove_infinite_points=False)
    return np.asarray(pcd.points, dtype=np.float64)


def _read_ply(p: Path) -> np.ndarray:
    with open(p, "rb") as f:
        magic = f.readline().strip()
        if magic != b"ply":
            raise InvalidArgumentError(FIELD, f"{p}: not a PLY file")
        lines, offset = _header(f, magic, b"end_header")
    fmt, elements = None, []
    for line in lines:
        words = line.decode("ascii", "replace").split()
        if not words:
            continue
        if words[0] == "format":
            fmt = words[1]
        elif words[0] == "element":
            elements.append((words[1], int(words[2]), []))
        elif words[0] == "property" and elements:
            elements[-1][2].append(words[1:])
    if not elements or elements[0][0] != "vertex":
        raise InvalidArgumentError(FIELD, f"{p}: PLY's first element must be 'vertex'")
    _, n, props = elements[0]
    if any(prop[0] == "list" for prop in props):
        raise InvalidArgumentError(FIELD, f"{p}: PLY vertex with list properties")
    names = [prop[1] for prop in props]
    if not {"x", "y", "z"} <= set(names):
        raise InvalidArgumentError(FIELD, f"{p}: PLY vertex has no x, y, z ({names})")
    if fmt == "ascii":
        body = np.loadtxt(
            p, skiprows=len(lines), max_rows=n, usecols=[names.index(k) for k in "xyz"], ndmin=2
        )
        return _xyz(body, p)
    order = {"binary_little_endian": "<", "binary_big_endian": ">"}.get(fmt or "")
    if order is None:
        raise InvalidArgumentError(FIELD, f"{p}: unknown PLY format {fmt!r}")
    try:
        dtype = np.dtype([(name, order + _PLY_TYPES[t]) for t, name in props])
    except KeyError as exc:
        raise InvalidArgumentError(FIELD, f"{p}: unsupported PLY type {exc}") from None
    rec = np.fromfile(p, dtype=dtype, count=n, offset=offset)
    if len(rec) < n:
        raise InvalidArgumentError(FIELD, f"{p}: {len(rec)} of {n} vertices present")
    return np.stack([rec[k].astype(np.float64) for k in "xyz"], axis=1)
