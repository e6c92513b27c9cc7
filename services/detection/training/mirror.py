"""Mirror augmentation: the grasp images of the same grasp in a mirrored world.

The closing region is symmetric about the binormal = 0 and hand axis = 0 planes and the
gripper is too, while the antipodal label does not change under a reflection of object and
hand together. So reflecting a training example along the binormal or the hand axis gives
another valid example, the one a mirror-image object would give. Reflecting along both is a
half turn about the approach: the same world, the hand frame turned round.

On the images (layout in images.py) a reflection along hand axis a does this: a projection
taken along a keeps its pixels and its heights h become size + 1 - h (so a stored value v > 0
becomes 255 (size + 1) / size - v, within one unit of rounding); any other projection flips
the image axis that is a; normal channels hold absolute values and do not change. The
approach (x in [0, depth]) is not symmetric and is never reflected.
"""

from __future__ import annotations

import numpy as np
import torch

from services.detection.images import channel_names

_AXES = ("approach", "binormal", "axis")
_HEIGHTS = ("I_o", "I_u", "I_f")


def _plan(representation: str, axis: int) -> tuple[list[int], list[int], list[int]]:
    """Channels whose heights invert, whose rows flip, whose columns flip."""
    invert, rows, cols = [], [], []
    for c, name in enumerate(channel_names(representation)):
        proj, kind = name.split(":")
        p = _AXES.index(proj)
        if p == axis:
            if kind in _HEIGHTS:
                invert.append(c)
        else:
            image_rows, _ = [a for a in range(3) if a != p]
            (rows if image_rows == axis else cols).append(c)
    return invert, rows, cols


def mirror_images(images: torch.Tensor, representation: str, axis: int) -> torch.Tensor:
    """(N, C, S, S) uint8 images reflected along hand axis ``axis`` (1 binormal, 2 hand axis)."""
    if axis not in (1, 2):
        raise ValueError("only the binormal (1) and the hand axis (2) are symmetric")
    invert, rows, cols = _plan(representation, axis)
    out = images.clone()
    size = images.shape[-1]
    if rows:
        out[:, rows] = out[:, rows].flip(-2)
    if cols:
        out[:, cols] = out[:, cols].flip(-1)
    if invert:
        v = out[:, invert].to(torch.int16)
        top = round(255.0 * (size + 1) / size)
        out[:, invert] = torch.where(v > 0, (top - v).clamp(1, 255), v).to(images.dtype)
    return out


def random_mirrors(
    images: torch.Tensor, representation: str, rng: np.random.Generator
) -> torch.Tensor:
    """Each example reflected along the binormal and along the hand axis with probability 1/2."""
    out = images
    for axis in (1, 2):
        pick = torch.from_numpy(np.flatnonzero(rng.random(len(images)) < 0.5))
        if len(pick):
            out = out.clone() if out is images else out
            out[pick] = mirror_images(out[pick], representation, axis)
    return out
