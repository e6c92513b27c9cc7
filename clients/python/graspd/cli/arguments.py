"""Arguments that several commands share (the SDK's and the services' commands alike)."""

from __future__ import annotations

import argparse
from pathlib import Path

import numpy as np

MIRROR_AVERAGE_HELP = (
    "score each candidate as the mean over its image and its three mirror images "
    "(4x the classify stage)"
)


def add_viewpoint_argument(p: argparse.ArgumentParser) -> None:
    """--viewpoint X Y Z, repeatable (the CLI's and the benchmarks' cameras)."""
    p.add_argument(
        "--viewpoint",
        type=float,
        nargs=3,
        action="append",
        metavar=("X", "Y", "Z"),
        help="camera position in the cloud's frame (repeat for several; default: the origin)",
    )


def add_scan_arguments(p: argparse.ArgumentParser) -> None:
    p.add_argument("scan", help="point-cloud file: PCD, PLY, XYZ or NPY (N x 3)")
    add_viewpoint_argument(p)


def add_depth_arguments(p: argparse.ArgumentParser) -> None:
    """One camera's depth image: --intrinsics, --depth-scale, --camera-pose, --color."""
    g = p.add_argument_group("depth image input (a PNG, or an (H, W) NPY)")
    g.add_argument(
        "--intrinsics",
        type=float,
        nargs=4,
        metavar=("FX", "FY", "CX", "CY"),
        help="the depth camera's pinhole intrinsics in pixels (no lens distortion: rectify "
        "first); needed for a depth image",
    )
    g.add_argument(
        "--depth-scale",
        type=float,
        metavar="M",
        help="metres per stored unit of an integer depth image (default 0.001: millimetres, "
        "the inverse of open3d's depth_scale=1000; float images are in metres)",
    )
    g.add_argument(
        "--camera-pose",
        metavar="POSE.txt",
        help="the camera's 4 x 4 pose T_frame_camera (text, 4 rows of 4 numbers, or NPY): the "
        "grasps come back in that frame (default: the camera's optical frame)",
    )
    g.add_argument(
        "--color",
        metavar="COLOR.png",
        help="the colour image (PNG or (H, W, 3) uint8 NPY), kept with the request for viewing",
    )


def read_matrix(path: str, label: str) -> np.ndarray:
    """A 4 x 4 matrix from a text file (whitespace or commas) or an NPY file."""
    from graspd.schema.errors import InvalidArgumentError

    p = Path(path)
    if not p.is_file():
        raise InvalidArgumentError(label, f"no such file: {p}")
    try:
        if p.suffix.lower() == ".npy":
            m = np.load(p, allow_pickle=False)
        else:
            m = np.array(p.read_text().replace(",", " ").split(), dtype=np.float64)
    except ValueError as exc:
        raise InvalidArgumentError(label, f"{p}: not a matrix of numbers ({exc})") from None
    m = np.asarray(m, dtype=np.float64)
    if m.size != 16:
        raise InvalidArgumentError(label, f"{p}: expected 4 x 4 = 16 numbers, got {m.size}")
    return m.reshape(4, 4)


def add_backend_arguments(p: argparse.ArgumentParser, note: str = "") -> None:
    """--backend and --device, as the detection service's flags of the same names."""
    suffix = f"; {note}" if note else ""
    p.add_argument(
        "--backend",
        choices=("auto", "torch", "openvino"),
        default="auto",
        help="where the network runs (auto: torch in bfloat16 where the CPU has it natively, "
        f"else openvino where installed, else torch; env GRASPD_DETECTION_BACKEND){suffix}",
    )
    p.add_argument(
        "--device",
        choices=("auto", "cpu", "cuda"),
        default="auto",
        help=f"auto: cuda where torch sees a GPU (torch backend){suffix}",
    )


def print_grasp_table(positions, approaches, widths_m, scores, top: int) -> None:
    print(f"{'#':>3}  {'score':>5}  {'position (m)':<26} {'approach':<22} {'width':>7}")
    for i in range(min(top, len(positions))):
        p = " ".join(f"{v:+.3f}" for v in positions[i])
        a = " ".join(f"{v:+.2f}" for v in approaches[i])
        print(f"{i + 1:>3}  {scores[i]:5.3f}  {p:<26} {a:<22} {widths_m[i] * 100:5.1f}cm")
