"""A depth-sensor noise model in the manner of Kinect/Xtion sensors, shared by the training
views (detection) and the simulated robot's sensors, so both see the same kind of data.

Parameters (all in NoiseModel, seeded by the caller's Generator):

- axial noise, Gaussian along the ray: sigma(z) = 0.0012 + 0.0019 (z - 0.4)^2 m (Nguyen, Izadi
  and Lovell 2012, measured on a Kinect);
- disparity quantization: depth is rounded to steps of 1/8 pixel of disparity for a 7.5 cm
  baseline and 570 px focal length (at 0.6 m about 1 mm);
- dropouts at grazing angles: a pixel is lost with probability rising linearly from 0 at 65
  degrees between ray and surface normal to 1 at 85 degrees;
- dropouts at edges: a pixel next to a depth jump of more than 2 cm is lost with probability
  0.5 (the mixed pixels a structured-light sensor discards).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np


@dataclass(frozen=True)
class NoiseModel:
    axial_base_m: float = 0.0012
    axial_quadratic: float = 0.0019
    axial_offset_m: float = 0.4
    baseline_m: float = 0.075
    focal_px: float = 570.0
    disparity_step_px: float = 0.125
    grazing_start_deg: float = 65.0
    grazing_end_deg: float = 85.0
    edge_jump_m: float = 0.02
    edge_drop_probability: float = 0.5


def noisy_depth(
    z: np.ndarray,
    cos_incidence: np.ndarray | None,
    noise: NoiseModel,
    rng: np.random.Generator,
) -> np.ndarray:
    """(H, W) depth along the optical axis (inf or NaN = no return) -> noisy depth, NaN = lost.

    ``cos_incidence`` is |cos| of the angle between ray and surface normal; None skips the
    grazing-angle dropouts (a renderer that gives no normals).
    """
    z = np.where(np.isfinite(z), z, np.inf).astype(np.float64)
    valid = np.isfinite(z)
    if cos_incidence is not None:
        angle = np.degrees(np.arccos(np.clip(np.abs(cos_incidence), 0.0, 1.0)))
        span = noise.grazing_end_deg - noise.grazing_start_deg
        p_graze = np.clip((angle - noise.grazing_start_deg) / span, 0.0, 1.0)
        valid &= rng.random(z.shape) >= p_graze
    filled = np.where(np.isfinite(z), z, 10.0)
    jump = np.zeros(z.shape, dtype=bool)
    for axis in (0, 1):
        dz = np.abs(np.diff(filled, axis=axis)) > noise.edge_jump_m
        pad = [(0, 0), (0, 0)]
        pad[axis] = (1, 0)
        jump |= np.pad(dz, pad)
        pad[axis] = (0, 1)
        jump |= np.pad(dz, pad)
    valid &= ~(jump & (rng.random(z.shape) < noise.edge_drop_probability))
    sigma = noise.axial_base_m + noise.axial_quadratic * (z - noise.axial_offset_m) ** 2
    z_noisy = z + rng.normal(size=z.shape) * np.where(np.isfinite(sigma), sigma, 0.0)
    k = noise.focal_px * noise.baseline_m / noise.disparity_step_px
    with np.errstate(divide="ignore", invalid="ignore"):
        z_quant = k / np.round(k / z_noisy)
    return np.where(valid & np.isfinite(z_quant), z_quant, np.nan)
