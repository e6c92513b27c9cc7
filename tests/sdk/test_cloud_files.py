"""The numpy cloud reader (graspd.schema.cloud_files) against files open3d writes, the example
scans, and an organized, NaN-holding, binary_compressed PCD with an rgba field made here."""

from __future__ import annotations

import numpy as np
import pytest

from graspd.schema.cloud_files import (
    CloudFile,
    detect_format,
    is_depth_array,
    load_npy,
    lzf_decompress,
    read_cloud,
    read_points,
)
from graspd.schema.errors import InvalidArgumentError, ResourceExhaustedError
from tests.paths import ROOT

SCANS = ROOT / "examples" / "scans"


def lzf_compress(data: bytes) -> bytes:
    """A greedy LZF compressor (liblzf's format) for writing test files: literal runs of up
    to 32 bytes, back-references of 3 to 264 bytes up to 8192 bytes back, overlapping ones
    included."""
    out, lit = bytearray(), bytearray()
    table: dict[bytes, int] = {}
    i, n = 0, len(data)

    def flush() -> None:
        for k in range(0, len(lit), 32):
            chunk = lit[k : k + 32]
            out.append(len(chunk) - 1)
            out.extend(chunk)
        lit.clear()

    while i < n:
        key = data[i : i + 3]
        ref = table.get(key) if len(key) == 3 else None
        table[key] = i
        if ref is not None and 0 < i - ref <= 8192:
            length = 3
            while i + length < n and length < 264 and data[ref + length] == data[i + length]:
                length += 1
            flush()
            off = i - ref - 1
            code = length - 2
            if code < 7:
                out.append((code << 5) | (off >> 8))
            else:
                out.append((7 << 5) | (off >> 8))
                out.append(code - 7)
            out.append(off & 0xFF)
            i += length
        else:
            lit.append(data[i])
            i += 1
    flush()
    return bytes(out)


def write_pcd(
    points: np.ndarray,
    rgba: np.ndarray | None = None,
    intensity: np.ndarray | None = None,
    data: str = "binary_compressed",
) -> bytes:
    """A PCD file's bytes: (N, 3) or organized (H, W, 3) float32 points, an optional packed
    rgba (U 4, 0xAARRGGBB) from (N, 4) uint8 and an intensity field."""
    pts = np.asarray(points, dtype=np.float32)
    height, width = (pts.shape[0], pts.shape[1]) if pts.ndim == 3 else (1, len(pts))
    pts = pts.reshape(-1, 3)
    n = len(pts)
    cols = [("x", pts[:, 0]), ("y", pts[:, 1]), ("z", pts[:, 2])]
    if rgba is not None:
        c = np.asarray(rgba, dtype=np.uint32).reshape(-1, 4)
        cols.append(("rgba", (c[:, 3] << 24) | (c[:, 0] << 16) | (c[:, 1] << 8) | c[:, 2]))
    if intensity is not None:
        cols.append(("intensity", np.asarray(intensity, dtype=np.float32).reshape(-1)))
    types = ["U" if a.dtype == np.uint32 else "F" for _, a in cols]
    head = (
        "# .PCD v0.7 - Point Cloud Data file format\nVERSION 0.7\n"
        f"FIELDS {' '.join(k for k, _ in cols)}\nSIZE {' '.join('4' for _ in cols)}\n"
        f"TYPE {' '.join(types)}\nCOUNT {' '.join('1' for _ in cols)}\n"
        f"WIDTH {width}\nHEIGHT {height}\nVIEWPOINT 0 0 0 1 0 0 0\nPOINTS {n}\nDATA {data}\n"
    ).encode()
    if data == "ascii":
        rows = [" ".join(str(a[i]) for _, a in cols) for i in range(n)]
        return head + ("\n".join(rows) + "\n").encode()
    if data == "binary":
        rec = np.empty(n, dtype=[(k, a.dtype) for k, a in cols])
        for k, a in cols:
            rec[k] = a
        return head + rec.tobytes()
    raw = b"".join(np.ascontiguousarray(a).tobytes() for _, a in cols)
    packed = lzf_compress(raw)
    return head + np.array([len(packed), len(raw)], dtype="<u4").tobytes() + packed


def organized_scene(h: int = 24, w: int = 32, seed: int = 0):
    """An organized (H, W, 3) cloud of a tilted plane with a box on it, seen from the origin,
    with NaN pixels and (0, 0, 0) pixels (no return), and its (H*W, 4) rgba colours."""
    rng = np.random.default_rng(seed)
    v, u = np.mgrid[0:h, 0:w]
    z = 0.8 - 0.002 * v
    z[8:16, 10:20] -= 0.06  # a box 6 cm proud of the plane
    pts = np.stack([(u - w / 2) * z / 40.0, (v - h / 2) * z / 40.0, z], axis=2)
    holes = rng.random((h, w)) < 0.1
    zeros = ~holes & (rng.random((h, w)) < 0.05)
    pts[holes] = np.nan
    pts[zeros] = 0.0
    rgba = rng.integers(0, 256, size=(h * w, 4), dtype=np.uint8)
    return pts, rgba, (holes | zeros).reshape(-1)


# --- LZF ----------------------------------------------------------------------------------


@pytest.mark.parametrize(
    "data",
    [
        b"",
        b"a",
        b"abcabcabcabcabcabcabc" * 50,  # overlapping references
        bytes(range(256)) * 40,
        np.random.default_rng(1).integers(0, 4, 5000, dtype=np.uint8).tobytes(),
        np.random.default_rng(2).integers(0, 256, 3000, dtype=np.uint8).tobytes(),
        b"\x00" * 10000,  # long runs: length byte past 7
    ],
)
def test_lzf_round_trip(data):
    assert lzf_decompress(lzf_compress(data), len(data)) == data


def test_lzf_refuses_corrupt_streams():
    packed = lzf_compress(b"hello hello hello hello")
    with pytest.raises(ValueError, match="unpacks to"):
        lzf_decompress(packed, 100)
    with pytest.raises(ValueError):
        lzf_decompress(packed[:-3], 23)
    with pytest.raises(ValueError, match="back-reference out of range"):
        lzf_decompress(bytes([0x20, 0x05]), 3)  # a reference before the start


# --- files open3d writes ------------------------------------------------------------------


def _o3d_cloud(colours: bool, normals: bool = False, n: int = 300):
    o3d = pytest.importorskip("open3d")
    rng = np.random.default_rng(3)
    pcd = o3d.geometry.PointCloud(o3d.utility.Vector3dVector(rng.uniform(-0.5, 0.5, (n, 3))))
    if colours:
        pcd.colors = o3d.utility.Vector3dVector(rng.random((n, 3)))
    if normals:
        nrm = rng.normal(size=(n, 3))
        pcd.normals = o3d.utility.Vector3dVector(nrm / np.linalg.norm(nrm, axis=1, keepdims=True))
    return o3d, pcd


@pytest.mark.parametrize("kind", ["ascii", "binary", "binary_compressed"])
@pytest.mark.parametrize("colours", [False, True], ids=["plain", "rgb"])
def test_pcd_written_by_open3d(tmp_path, kind, colours):
    o3d, pcd = _o3d_cloud(colours, normals=colours)
    path = tmp_path / f"{kind}.pcd"
    o3d.io.write_point_cloud(
        str(path), pcd, write_ascii=kind == "ascii", compressed=kind == "binary_compressed"
    )
    assert f"DATA {kind}".encode() in path.read_bytes()[:400]
    cloud = read_cloud(path)
    assert cloud.image_size is None
    np.testing.assert_allclose(cloud.points, np.asarray(pcd.points), atol=1e-6)
    if colours:
        want = np.round(np.asarray(pcd.colors) * 255).astype(np.uint8)
        assert np.abs(cloud.colors.astype(int) - want).max() <= 1
        np.testing.assert_allclose(cloud.normals, np.asarray(pcd.normals), atol=1e-6)
    else:
        assert cloud.colors is None and cloud.normals is None
    # The same bytes read the same without a name (sniffed) and with fmt given.
    data = path.read_bytes()
    assert detect_format(data) == "pcd"
    np.testing.assert_array_equal(read_points(data), cloud.points)
    np.testing.assert_array_equal(read_points(data, "pcd"), cloud.points)


@pytest.mark.parametrize("ascii_", [True, False], ids=["ascii", "binary"])
def test_ply_written_by_open3d(tmp_path, ascii_):
    o3d, pcd = _o3d_cloud(colours=True, normals=True)
    path = tmp_path / "c.ply"
    o3d.io.write_point_cloud(str(path), pcd, write_ascii=ascii_)
    cloud = read_cloud(path.read_bytes())
    np.testing.assert_allclose(cloud.points, np.asarray(pcd.points), atol=1e-5)
    want = np.round(np.asarray(pcd.colors) * 255).astype(np.uint8)
    assert np.abs(cloud.colors.astype(int) - want).max() <= 1
    np.testing.assert_allclose(cloud.normals, np.asarray(pcd.normals), atol=1e-5)


def test_xyz_written_by_open3d(tmp_path):
    o3d, pcd = _o3d_cloud(colours=False)
    path = tmp_path / "c.xyz"
    o3d.io.write_point_cloud(str(path), pcd)
    np.testing.assert_allclose(read_points(path), np.asarray(pcd.points), atol=1e-8)


@pytest.mark.parametrize("name", ["krylon.pcd", "table_mug.pcd"])
def test_example_scans_read_as_open3d_reads_them(name):
    o3d = pytest.importorskip("open3d")
    path = SCANS / name
    want = np.asarray(o3d.io.read_point_cloud(str(path), remove_nan_points=False).points)
    np.testing.assert_allclose(read_points(path), want, atol=1e-6)


# --- an organized, NaN-holding, binary_compressed PCD with rgba ---------------------------


@pytest.mark.parametrize("kind", ["binary_compressed", "binary", "ascii"])
def test_organized_pcd_with_holes_and_rgba(tmp_path, kind):
    pts, rgba, missing = organized_scene()
    intensity = np.arange(pts.shape[0] * pts.shape[1], dtype=np.float32)
    data = write_pcd(pts, rgba, intensity, data=kind)
    path = tmp_path / "organized.pcd"
    path.write_bytes(data)
    cloud = read_cloud(path)
    h, w = pts.shape[:2]
    assert cloud.image_size == (h, w) and cloud.organized
    assert cloud.points.shape == (h * w, 3)
    # NaN and (0, 0, 0) pixels are NaN rows, in place; the rest are the points written.
    np.testing.assert_array_equal(np.isnan(cloud.points).all(axis=1), missing)
    flat = pts.reshape(-1, 3)
    np.testing.assert_allclose(cloud.points[~missing], flat[~missing], atol=1e-6)
    np.testing.assert_array_equal(cloud.colors, rgba[:, :3])
    np.testing.assert_array_equal(cloud.intensity, intensity)
    assert cloud.request_points().shape == (h, w, 3)
    assert cloud.valid_count == int((~missing).sum())


def test_open3d_reads_the_organized_pcd_made_here(tmp_path):
    """The compressed file written here is a real PCD: open3d reads the same points."""
    o3d = pytest.importorskip("open3d")
    pts, rgba, missing = organized_scene()
    path = tmp_path / "organized.pcd"
    path.write_bytes(write_pcd(pts, rgba))
    theirs = np.asarray(
        o3d.io.read_point_cloud(
            str(path), remove_nan_points=False, remove_infinite_points=False
        ).points
    )
    ours = read_cloud(path).points
    assert len(theirs) == len(ours)
    np.testing.assert_allclose(ours[~missing], theirs[~missing], atol=1e-7)


# --- NPY ----------------------------------------------------------------------------------


def test_npy_shapes(tmp_path):
    pts, _, missing = organized_scene()
    np.save(tmp_path / "org.npy", pts)
    cloud = read_cloud(tmp_path / "org.npy")
    assert cloud.image_size == pts.shape[:2]
    np.testing.assert_array_equal(np.isnan(cloud.points).all(axis=1), missing)
    flat = np.nan_to_num(pts.reshape(-1, 3))
    np.save(tmp_path / "flat.npy", flat.astype(np.float32))
    assert read_cloud(tmp_path / "flat.npy").image_size is None
    np.save(tmp_path / "depth.npy", np.ones((6, 8), dtype=np.uint16))
    with pytest.raises(InvalidArgumentError, match="depth image") as exc:
        read_cloud(tmp_path / "depth.npy")
    assert exc.value.field == "cloud"
    assert is_depth_array(load_npy(tmp_path / "depth.npy"))
    assert not is_depth_array(flat)
    rec = np.zeros(3, dtype=[("x", "f4"), ("y", "f4"), ("z", "f4"), ("intensity", "f4")])
    rec["x"], rec["z"], rec["intensity"] = [1, 2, 3], 0.5, [7, 8, 9]
    np.save(tmp_path / "rec.npy", rec)
    got = read_cloud((tmp_path / "rec.npy").read_bytes())
    np.testing.assert_array_equal(got.points[:, 0], [1, 2, 3])
    np.testing.assert_array_equal(got.intensity, [7, 8, 9])


# --- errors name the field ----------------------------------------------------------------


def test_errors_name_the_field(tmp_path):
    with pytest.raises(InvalidArgumentError, match="no such file") as exc:
        read_cloud(tmp_path / "missing.pcd")
    assert exc.value.field == "cloud"
    pts = np.random.default_rng(0).random((50, 3))
    full = write_pcd(pts, data="binary")
    with pytest.raises(InvalidArgumentError, match="of 50 points present") as exc:
        read_cloud(full[:-20], field="body")
    assert exc.value.field == "body"
    compressed = write_pcd(pts)
    with pytest.raises(InvalidArgumentError, match="binary_compressed") as exc:
        read_cloud(compressed[:-10], field="body")
    with pytest.raises(InvalidArgumentError, match="no x, y, z"):
        read_cloud(full.replace(b"FIELDS x y z", b"FIELDS a b c"))
    with pytest.raises(InvalidArgumentError, match="unknown format"):
        read_cloud(full, "las")
    with pytest.raises(ResourceExhaustedError, match="exceed the limit of 10"):
        read_cloud(compressed, max_points=10)
    with pytest.raises(InvalidArgumentError, match="no points"):
        read_cloud(b"")
    with pytest.raises(InvalidArgumentError, match="malformed"):
        read_cloud(b"1 2 x\n3 4 5\n", "xyz")
    assert isinstance(read_cloud(full), CloudFile)


def test_sdk_module_is_the_schema_reader():
    import graspd.cloud_files
    import graspd.schema.cloud_files

    assert graspd.cloud_files.read_cloud is graspd.schema.cloud_files.read_cloud
