"""Arguments that several commands share (the SDK's and the services' commands alike)."""

from __future__ import annotations

import argparse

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
