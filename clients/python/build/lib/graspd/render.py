"""Draw a cloud with grasps as gripper outlines into a PNG, without OpenGL (matplotlib Agg).

The picture is a pinhole projection from a camera at ``eye`` looking at the grasps: by default
the cloud's first viewpoint (the sensor saw those surfaces, so grasps on them face it). Each
grasp is drawn as GPD's hand: two fingers of the hand's depth along the approach, joined by
the base, opened to the hand's outer diameter; colour by score, the best one thickest.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from graspd.grasps import GraspSet


def gripper_outline(
    position: np.ndarray, rotation: np.ndarray, opening_m: float, depth_m: float = 0.06
) -> np.ndarray:
    """(4, 3) polyline: left fingertip, left base, right base, right fingertip."""
    approach, binormal = rotation[:, 0], rotation[:, 1]
    half = 0.5 * opening_m * binormal
    tip = depth_m * approach
    return np.stack(
        [position + half + tip, position + half, position - half, position - half + tip]
    )


def _camera(eye: np.ndarray, target: np.ndarray) -> np.ndarray:
    """World-to-camera rotation (rows: right, down, forward)."""
    fwd = target - eye
    fwd /= np.linalg.norm(fwd)
    # z up for robot frames; looking along z (a sensor-frame cloud) -y is up, the optical
    # convention (+y down).
    up = np.array([0.0, 0.0, 1.0]) if abs(fwd[2]) < 0.95 else np.array([0.0, -1.0, 0.0])
    right = np.cross(fwd, up)
    right /= np.linalg.norm(right)
    down = np.cross(fwd, right)
    return np.stack([right, down, fwd])


def render_grasps_png(
    path: str | Path,
    points: np.ndarray,
    grasps: GraspSet,
    eye: np.ndarray | None = None,
    top: int = 10,
    outer_diameter_m: float = 0.12,
    finger_width_m: float = 0.01,
    depth_m: float = 0.06,
    size_px: tuple[int, int] = (1000, 750),
    title: str = "",
    colors: list[str] | None = None,
) -> Path:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    from graspd.schema.files import write_atomic

    pts = np.asarray(points, dtype=np.float64)
    pts = pts[np.isfinite(pts).all(axis=1)]
    best = grasps[:top]
    target = best.positions.mean(axis=0) if len(best) else pts.mean(axis=0)
    eye = np.zeros(3) if eye is None else np.asarray(eye, dtype=np.float64)
    if np.linalg.norm(target - eye) < 1e-6:
        eye = target - np.array([0.5, 0.0, -0.3])
    rot = _camera(eye, target)

    def project(p: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        c = (p - eye) @ rot.T
        z = np.maximum(c[:, 2], 1e-6)
        return np.stack([c[:, 0] / z, -c[:, 1] / z], axis=1), c[:, 2]

    uv, z = project(pts)
    front = z > 0.05
    w, h = size_px
    fig = plt.figure(figsize=(w / 100, h / 100), dpi=100)
    ax = fig.add_axes((0, 0, 1, 1))
    ax.set_facecolor("black")
    stride = max(1, int(front.sum() // 150_000))
    zf = z[front][::stride]
    lo, hi = np.percentile(zf, [2, 98]) if len(zf) else (0.0, 1.0)
    ax.scatter(
        uv[front][::stride, 0],
        uv[front][::stride, 1],
        c=np.clip((hi - zf) / max(hi - lo, 1e-6), 0, 1),  # near = bright
        cmap="bone",
        vmin=-0.3,
        vmax=1.0,
        s=1.5,
        linewidths=0,
    )
    cmap = plt.get_cmap("RdYlGn")
    opening = outer_diameter_m - finger_width_m
    for i in range(len(best) - 1, -1, -1):  # best drawn last, on top
        line, _ = project(gripper_outline(best.positions[i], best.rotations[i], opening, depth_m))
        score = float(np.clip(best.scores[i], 0.0, 1.0)) if np.isfinite(best.scores[i]) else 0.5
        color = colors[i] if colors is not None else cmap(score)
        ax.plot(line[:, 0], line[:, 1], color=color, lw=4.0 if i == 0 else 1.8)
    if len(best):
        centre, _ = project(best.positions)
        span = np.ptp(centre, axis=0).max() if len(best) > 1 else 0.1
        c = centre.mean(axis=0)
        half = max(span, 0.15) * 0.9
        ax.set_xlim(c[0] - half * w / h, c[0] + half * w / h)
        ax.set_ylim(c[1] - half, c[1] + half)
    ax.set_aspect("equal", adjustable="datalim")
    ax.axis("off")
    label = title or f"{len(grasps)} grasps; best {top} drawn (green = high score)"
    ax.text(0.01, 0.99, label, color="white", transform=ax.transAxes, va="top", fontsize=12)
    import io

    buf = io.BytesIO()
    fig.savefig(buf, format="png", facecolor="black")
    plt.close(fig)
    write_atomic(path, buf.getvalue())
    return Path(path)
