"""Point-cloud files read with numpy alone, from a path or from the file's bytes: PCD (ascii,
binary and binary_compressed, whose LZF blocks are decompressed here), PLY (ascii and binary),
XYZ text and NPY. The SDK's ``graspd detect`` and the detection service (a file sent over HTTP)
read files through this one module.

What sensors write is read as it is: a point with a NaN or infinite coordinate, or exactly at
(0, 0, 0) (what many drivers write where they saw nothing), becomes a NaN row, so an organized
cloud keeps one row per pixel and its (height, width); colours (PCD ``rgb``/``rgba``, PLY
``red``/``green``/``blue``), ``intensity`` and normals come back when present, other fields are
ignored.
"""

from __future__ import annotations

import io
import warnings
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from graspd.schema.errors import InvalidArgumentError, ResourceExhaustedError

__all__ = [
    "FORMATS",
    "CloudFile",
    "detect_format",
    "is_depth_array",
    "load_npy",
    "lzf_decompress",
    "read_cloud",
    "read_points",
]

FORMATS = ("pcd", "ply", "xyz", "npy")
_SUFFIXES = {".pcd": "pcd", ".ply": "ply", ".xyz": "xyz", ".txt": "xyz", ".pts": "xyz"}
_SUFFIXES[".npy"] = "npy"
NPY_MAGIC = b"\x93NUMPY"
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
_NORMALS = (("normal_x", "normal_y", "normal_z"), ("nx", "ny", "nz"))
_COLOURS = (
    ("red", "green", "blue"),
    ("r", "g", "b"),
    ("diffuse_red", "diffuse_green", "diffuse_blue"),
)
FIELD = "cloud"
# An (N, C) NPY with 3 <= C <= this is a cloud (x, y, z first, then e.g. intensity or
# colours); wider (H, W) arrays are depth images.
MAX_NPY_COLUMNS = 7


@dataclass(frozen=True)
class CloudFile:
    """A cloud as read from a file.

    ``points``: (N, 3) float64, NaN rows where the sensor saw nothing. ``image_size``:
    (height, width) of an organized cloud (height * width == N, row-major), else None.
    ``colors``: (N, 3) uint8 RGB, ``intensity``: (N,) float64, ``normals``: (N, 3) float64,
    each None where the file has no such field."""

    points: np.ndarray
    image_size: tuple[int, int] | None = None
    colors: np.ndarray | None = None
    intensity: np.ndarray | None = None
    normals: np.ndarray | None = None

    @property
    def organized(self) -> bool:
        return self.image_size is not None

    def request_points(self) -> np.ndarray:
        """The points as build_detect_request takes them: (H, W, 3) for an organized cloud
        (so a mask of that size applies to it), else (N, 3)."""
        if self.image_size is None:
            return self.points
        return self.points.reshape(*self.image_size, 3)

    @property
    def valid_count(self) -> int:
        return int(np.isfinite(self.points).all(axis=1).sum())


def detect_format(data: bytes, name: str = "") -> str:
    """The format of a file from its name's suffix, else from its first bytes."""
    suffix = Path(name).suffix.lower() if name else ""
    if suffix in _SUFFIXES:
        return _SUFFIXES[suffix]
    head = data[:256].lstrip()
    if head.startswith(NPY_MAGIC):
        return "npy"
    if head.startswith(b"ply"):
        return "ply"
    if head.startswith((b"# .PCD", b"VERSION", b"FIELDS")):
        return "pcd"
    return "xyz"


def _source(source: str | Path | bytes | bytearray | memoryview, field: str) -> tuple[bytes, str]:
    if isinstance(source, (bytes, bytearray, memoryview)):
        return bytes(source), ""
    p = Path(source)
    if not p.is_file():
        raise InvalidArgumentError(field, f"no such file: {p}")
    return p.read_bytes(), str(p)


def read_cloud(
    source: str | Path | bytes,
    fmt: str | None = None,
    *,
    field: str = FIELD,
    max_points: int | None = None,
) -> CloudFile:
    """Read a PCD, PLY, XYZ or NPY cloud from a path or from its bytes.

    ``fmt`` (one of FORMATS) overrides the path's suffix and the sniffing of the first bytes.
    Errors are InvalidArgumentError naming ``field``; a file declaring more than ``max_points``
    points is a ResourceExhaustedError before its data are decoded."""
    data, name = _source(source, field)
    where = f"{name}: " if name else ""
    if fmt is None:
        fmt = detect_format(data, name)
    fmt = fmt.lower().lstrip(".")
    if fmt not in FORMATS:
        raise InvalidArgumentError(
            field, f"{where}unknown format {fmt!r} (one of {', '.join(FORMATS)})"
        )
    reader = {"pcd": _read_pcd, "ply": _read_ply, "xyz": _read_xyz, "npy": _read_npy}[fmt]
    try:
        cloud = reader(data, field, where, max_points)
    except InvalidArgumentError:
        raise
    except (ValueError, IndexError, TypeError, OSError, UnicodeDecodeError) as exc:
        raise InvalidArgumentError(field, f"{where}malformed {fmt.upper()} data ({exc})") from None
    if len(cloud.points) == 0:
        raise InvalidArgumentError(field, f"{where}holds no points")
    if max_points is not None and len(cloud.points) > max_points:
        raise ResourceExhaustedError(
            field, f"{where}{len(cloud.points)} points exceed the limit of {max_points}"
        )
    return cloud


def read_points(source: str | Path | bytes, fmt: str | None = None) -> np.ndarray:
    """(N, 3) float64 points of a PCD, PLY, XYZ or NPY file (NaN rows where there is none)."""
    return read_cloud(source, fmt).points


def load_npy(source: str | Path | bytes, field: str = FIELD) -> np.ndarray:
    """The array of an NPY file (no pickles), for callers that dispatch on its shape: (N, 3) a
    cloud, (H, W, 3) an organized cloud, (H, W) a depth image (see is_depth_array)."""
    data, name = _source(source, field)
    try:
        return np.load(io.BytesIO(data), allow_pickle=False)
    except (ValueError, OSError, EOFError) as exc:
        where = f"{name}: " if name else ""
        raise InvalidArgumentError(field, f"{where}not a readable NPY file ({exc})") from None


def is_depth_array(a: np.ndarray) -> bool:
    """Whether an NPY array is a depth image (H, W) rather than a cloud (N, 3..7) or an
    organized cloud (H, W, 3)."""
    return a.ndim == 2 and a.dtype.names is None and a.shape[1] > MAX_NPY_COLUMNS


# --- common -------------------------------------------------------------------------------


def _clean(points: np.ndarray) -> np.ndarray:
    """float64 (N, 3) with NaN rows where a coordinate is not finite or the point is (0, 0, 0)."""
    pts = np.array(points, dtype=np.float64).reshape(-1, 3)
    with np.errstate(invalid="ignore"):
        bad = ~np.isfinite(pts).all(axis=1) | (pts == 0.0).all(axis=1)
    pts[bad] = np.nan
    return pts


def _cloud(
    columns: dict[str, np.ndarray],
    image_size: tuple[int, int] | None,
    colors: np.ndarray | None = None,
) -> CloudFile:
    pts = _clean(np.stack([columns[k] for k in "xyz"], axis=1))
    normals = None
    for names in _NORMALS:
        if all(n in columns for n in names):
            normals = np.stack([columns[n] for n in names], axis=1).astype(np.float64)
            break
    if colors is None:
        for names in _COLOURS:
            if all(n in columns for n in names):
                colors = np.stack([_as_u8(columns[n]) for n in names], axis=1)
                break
    intensity = columns.get("intensity")
    if intensity is not None:
        intensity = np.asarray(intensity, dtype=np.float64).reshape(-1)
    if image_size is not None and image_size[0] * image_size[1] != len(pts):
        image_size = None
    return CloudFile(pts, image_size, colors, intensity, normals)


def _as_u8(col: np.ndarray) -> np.ndarray:
    a = np.asarray(col)
    if a.dtype.kind == "f":  # colours in [0, 1]
        a = np.clip(np.nan_to_num(a) * 255.0 + 0.5, 0, 255)
    return a.astype(np.uint8)


def _packed_rgb(col: np.ndarray) -> np.ndarray:
    """(N, 3) uint8 of PCL's packed rgb/rgba: 4 bytes 0xAARRGGBB, stored as U4 or F4."""
    a = np.ascontiguousarray(col).reshape(-1)
    v = a.view(np.uint32) if a.dtype.itemsize == 4 else a.astype(np.uint32)
    return np.stack([(v >> 16) & 0xFF, (v >> 8) & 0xFF, v & 0xFF], axis=1).astype(np.uint8)


def _header(data: bytes, end_key: bytes) -> tuple[list[str], int]:
    """The header's lines up to and including the one starting with end_key, and the offset
    of the byte after it."""
    pos, lines = 0, []
    while True:
        nl = data.find(b"\n", pos)
        if nl < 0:
            raise InvalidArgumentError("", f"header has no {end_key.decode()!r} line")
        line = data[pos:nl].strip()
        lines.append(line.decode("ascii", "replace"))
        pos = nl + 1
        if line.startswith(end_key):
            return lines, pos


def _header_or_error(data: bytes, end_key: bytes, field: str, where: str) -> tuple[list[str], int]:
    try:
        return _header(data, end_key)
    except InvalidArgumentError as exc:
        raise InvalidArgumentError(field, f"{where}{exc.problem}") from None


def _text_table(text: str, ncols_min: int) -> np.ndarray:
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", UserWarning)  # "input contained no data"
        body = np.loadtxt(io.StringIO(text), ndmin=2, dtype=np.float64, comments="#")
    if body.size == 0:
        return np.empty((0, ncols_min))
    return body


# --- PCD ----------------------------------------------------------------------------------


def _read_pcd(data: bytes, field: str, where: str, max_points: int | None) -> CloudFile:
    lines, offset = _header_or_error(data, b"DATA", field, where)
    head: dict[str, list[str]] = {}
    for line in lines:
        if line and not line.startswith("#"):
            key, *values = line.split()
            head[key.upper()] = values
    try:
        names = head.get("FIELDS") or head["COLUMNS"]
        sizes = [int(s) for s in head["SIZE"]]
        types = [t.upper() for t in head["TYPE"]]
        counts = [int(c) for c in head.get("COUNT", ["1"] * len(names))]
        width = int(head["WIDTH"][0])
        height = int(head.get("HEIGHT", ["1"])[0])
        n = int(head.get("POINTS", [width * height])[0])
        kind = head["DATA"][0].lower()
    except (KeyError, IndexError, ValueError) as exc:
        raise InvalidArgumentError(field, f"{where}malformed PCD header ({exc!r})") from None
    if not len(names) == len(sizes) == len(types) == len(counts):
        raise InvalidArgumentError(
            field, f"{where}PCD header's FIELDS, SIZE, TYPE and COUNT differ in length"
        )
    if not {"x", "y", "z"} <= set(names):
        raise InvalidArgumentError(field, f"{where}PCD has no x, y, z fields ({' '.join(names)})")
    if n < 0 or width < 0 or height < 0:
        raise InvalidArgumentError(field, f"{where}PCD header has a negative size")
    if max_points is not None and n > max_points:
        raise ResourceExhaustedError(field, f"{where}{n} points exceed the limit of {max_points}")
    image_size = (height, width) if height > 1 and width * height == n else None
    # Unique names (PCL pads with fields called "_").
    names = [nm if names.index(nm) == i else f"{nm}__{i}" for i, nm in enumerate(names)]
    try:
        dtypes = [np.dtype("<" + _PCD_TYPES[(t, s)]) for t, s in zip(types, sizes, strict=True)]
    except KeyError as exc:
        raise InvalidArgumentError(field, f"{where}unsupported PCD field type {exc}") from None
    if kind == "ascii":
        columns = _pcd_ascii(data[offset:], names, dtypes, counts, n, field, where)
    elif kind == "binary":
        rec = np.dtype(
            [
                (nm, dt, (c,) if c > 1 else ())
                for nm, dt, c in zip(names, dtypes, counts, strict=True)
            ]
        )
        if len(data) - offset < n * rec.itemsize:
            have = (len(data) - offset) // rec.itemsize
            raise InvalidArgumentError(field, f"{where}{have} of {n} points present")
        arr = np.frombuffer(data, dtype=rec, count=n, offset=offset)
        columns = {nm: arr[nm] for nm in names}
    elif kind == "binary_compressed":
        columns = _pcd_compressed(data[offset:], names, dtypes, counts, n, field, where)
    else:
        raise InvalidArgumentError(field, f"{where}unknown PCD DATA {kind!r}")
    colors = None
    for key in ("rgb", "rgba"):
        if key in columns:
            colors = _packed_rgb(columns[key])
            break
    return _cloud(columns, image_size, colors)


def _pcd_ascii(body, names, dtypes, counts, n, field, where) -> dict[str, np.ndarray]:
    table = _text_table(body.decode("ascii", "replace"), sum(counts))
    if len(table) < n:
        raise InvalidArgumentError(field, f"{where}{len(table)} of {n} points present")
    if table.shape[1] < sum(counts):
        raise InvalidArgumentError(
            field, f"{where}rows hold {table.shape[1]} values, the header {sum(counts)}"
        )
    table = table[:n]
    columns, col = {}, 0
    for nm, dt, c in zip(names, dtypes, counts, strict=True):
        values = table[:, col : col + c] if c > 1 else table[:, col]
        if nm in ("rgb", "rgba"):
            # Packed colours print as the float32 (TYPE F) or the integer (TYPE U) they are.
            with np.errstate(invalid="ignore", over="ignore"):
                values = values.astype(np.float32 if dt.kind == "f" else np.uint32)
        columns[nm] = values
        col += c
    return columns


def _pcd_compressed(body, names, dtypes, counts, n, field, where) -> dict[str, np.ndarray]:
    if len(body) < 8:
        raise InvalidArgumentError(field, f"{where}binary_compressed data has no size header")
    packed, unpacked = (int(v) for v in np.frombuffer(body, dtype="<u4", count=2))
    expected = n * sum(dt.itemsize * c for dt, c in zip(dtypes, counts, strict=True))
    if unpacked != expected:
        raise InvalidArgumentError(
            field,
            f"{where}binary_compressed data unpack to {unpacked} bytes, but {n} points of the "
            f"header's fields take {expected}",
        )
    if len(body) - 8 < packed:
        raise InvalidArgumentError(
            field, f"{where}binary_compressed data hold {len(body) - 8} of {packed} bytes"
        )
    try:
        raw = lzf_decompress(body[8 : 8 + packed], unpacked)
    except ValueError as exc:
        raise InvalidArgumentError(field, f"{where}binary_compressed data: {exc}") from None
    # Field by field: all points' x, then all points' y, ...
    columns, pos = {}, 0
    for nm, dt, c in zip(names, dtypes, counts, strict=True):
        arr = np.frombuffer(raw, dtype=dt, count=n * c, offset=pos)
        columns[nm] = arr.reshape(n, c) if c > 1 else arr
        pos += n * c * dt.itemsize
    return columns


def lzf_decompress(data: bytes, size: int) -> bytes:
    """LZF (liblzf's format, which PCL's binary_compressed uses) decompressed to exactly
    ``size`` bytes; ValueError on a corrupt or truncated stream."""
    out = bytearray(size)
    ip = op = 0
    end = len(data)
    try:
        while ip < end:
            ctrl = data[ip]
            ip += 1
            if ctrl < 32:  # a literal run of ctrl + 1 bytes
                length = ctrl + 1
                if ip + length > end or op + length > size:
                    raise ValueError(f"literal run past the end at byte {ip - 1}")
                out[op : op + length] = data[ip : ip + length]
                ip += length
                op += length
                continue
            length = ctrl >> 5  # a back-reference
            if length == 7:
                length += data[ip]
                ip += 1
            length += 2
            ref = op - ((ctrl & 0x1F) << 8) - data[ip] - 1
            ip += 1
            if ref < 0 or op + length > size:
                raise ValueError(f"back-reference out of range at byte {ip - 2}")
            if ref + length <= op:
                out[op : op + length] = out[ref : ref + length]
            else:  # overlapping: the last (op - ref) bytes repeated
                chunk = bytes(out[ref:op])
                out[op : op + length] = (chunk * (length // len(chunk) + 1))[:length]
            op += length
    except IndexError:
        raise ValueError("stream ends inside a back-reference") from None
    if op != size:
        raise ValueError(f"stream unpacks to {op} bytes, not {size}")
    return bytes(out)


# --- PLY, XYZ, NPY ------------------------------------------------------------------------


def _read_ply(data: bytes, field: str, where: str, max_points: int | None) -> CloudFile:
    if not data.startswith(b"ply"):
        raise InvalidArgumentError(field, f"{where}not a PLY file")
    lines, offset = _header_or_error(data, b"end_header", field, where)
    fmt, elements = None, []
    for line in lines:
        words = line.split()
        if not words:
            continue
        if words[0] == "format":
            fmt = words[1]
        elif words[0] == "element":
            elements.append((words[1], int(words[2]), []))
        elif words[0] == "property" and elements:
            elements[-1][2].append(words[1:])
    if not elements or elements[0][0] != "vertex":
        raise InvalidArgumentError(field, f"{where}PLY's first element must be 'vertex'")
    _, n, props = elements[0]
    if max_points is not None and n > max_points:
        raise ResourceExhaustedError(field, f"{where}{n} points exceed the limit of {max_points}")
    if any(prop[0] == "list" for prop in props):
        raise InvalidArgumentError(field, f"{where}PLY vertex with list properties")
    names = [prop[1] for prop in props]
    if not {"x", "y", "z"} <= set(names):
        raise InvalidArgumentError(field, f"{where}PLY vertex has no x, y, z ({names})")
    if fmt == "ascii":
        text = data[offset:].decode("ascii", "replace").splitlines()[:n]
        table = _text_table("\n".join(text), len(names))
        if len(table) < n or table.shape[1] < len(names):
            raise InvalidArgumentError(field, f"{where}{len(table)} of {n} vertices present")
        columns = {nm: table[:, i] for i, nm in enumerate(names)}
        for nm, (t, _) in zip(names, props, strict=True):
            if _PLY_TYPES.get(t, "f").startswith(("u", "i")):
                columns[nm] = columns[nm].astype(np.int64)
        return _cloud(columns, None)
    order = {"binary_little_endian": "<", "binary_big_endian": ">"}.get(fmt or "")
    if order is None:
        raise InvalidArgumentError(field, f"{where}unknown PLY format {fmt!r}")
    try:
        rec = np.dtype([(name, order + _PLY_TYPES[t]) for t, name in props])
    except KeyError as exc:
        raise InvalidArgumentError(field, f"{where}unsupported PLY type {exc}") from None
    if len(data) - offset < n * rec.itemsize:
        have = (len(data) - offset) // rec.itemsize
        raise InvalidArgumentError(field, f"{where}{have} of {n} vertices present")
    arr = np.frombuffer(data, dtype=rec, count=n, offset=offset)
    return _cloud({nm: arr[nm] for nm in names}, None)


def _read_xyz(data: bytes, field: str, where: str, max_points: int | None) -> CloudFile:
    table = _text_table(data.decode("ascii", "replace"), 3)
    if table.ndim != 2 or (len(table) and table.shape[1] < 3):
        raise InvalidArgumentError(field, f"{where}expected rows of x y z, got {table.shape}")
    return _cloud({k: table[:, i] for i, k in enumerate("xyz")}, None)


def _read_npy(data: bytes, field: str, where: str, max_points: int | None) -> CloudFile:
    try:
        a = np.load(io.BytesIO(data), allow_pickle=False)
    except (ValueError, OSError, EOFError) as exc:
        raise InvalidArgumentError(field, f"{where}not a readable NPY file ({exc})") from None
    if a.dtype.names and {"x", "y", "z"} <= set(a.dtype.names):  # a structured array
        image_size = tuple(a.shape) if a.ndim == 2 else None
        flat = a.reshape(-1)
        columns = {nm: flat[nm] for nm in a.dtype.names}
        colors = _packed_rgb(flat["rgb"]) if "rgb" in columns else None
        return _cloud(columns, image_size, colors)
    if a.dtype.kind not in "fiu":
        raise InvalidArgumentError(field, f"{where}NPY holds {a.dtype}, not numbers")
    if a.ndim == 3 and a.shape[2] >= 3:
        h, w = a.shape[:2]
        return _cloud({k: a[:, :, i].reshape(-1) for i, k in enumerate("xyz")}, (h, w))
    if a.ndim == 2 and 3 <= a.shape[1] <= MAX_NPY_COLUMNS:
        return _cloud({k: a[:, i] for i, k in enumerate("xyz")}, None)
    if a.ndim == 2:
        raise InvalidArgumentError(
            field,
            f"{where}an (H, W) = {a.shape} array is a depth image, not a cloud: "
            "give its intrinsics (fx, fy, cx, cy)",
        )
    raise InvalidArgumentError(
        field, f"{where}expected (N, 3) or (H, W, 3) coordinates, got {a.shape}"
    )
