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

from functools import cache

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


@cache
def _height_table(size: int) -> np.ndarray:
    """uint8 lookup: a stored height v > 0 becomes 255 (size + 1) / size - v, 0 stays 0."""
    v = np.arange(256, dtype=np.int16)
    top = round(255.0 * (size + 1) / size)
    return np.where(v > 0, np.clip(top - v, 1, 255), 0).astype(np.uint8)


def mirror_images(images: torch.Tensor, representation: str, axis: int) -> torch.Tensor:
    """(N, C, S, S) uint8 images reflected along hand axis ``axis`` (1 binormal, 2 hand axis)."""
    return torch.from_numpy(_mirrored(images.numpy(), representation, axis))


def _mirrored(src: np.ndarray, representation: str, axis: int) -> np.ndarray:
    # Channel by channel in numpy: torch's list indexing, clones and int16 arithmetic on uint8
    # took 50-220 ms a batch of 64 when timed beside a training run, this 9 ms.
    if axis not in (1, 2):
        raise ValueError("only the binormal (1) and the hand axis (2) are symmetric")
    invert, rows, cols = _plan(representation, axis)
    out = src.copy()
    for c in rows:
        out[:, c] = src[:, c, ::-1, :]
    for c in cols:
        out[:, c] = src[:, c, :, ::-1]
    if invert:
        table = _height_table(src.shape[-1])
        for c in invert:
            out[:, c] = table[src[:, c]]
    return out


def random_mirrors(
    images: torch.Tensor, representation: str, rng: np.random.Generator
) -> torch.Tensor:
    """Each example reflected along the binormal and along the hand axis with probability 1/2."""
    src, out = images.numpy(), None
    for axis in (1, 2):
        pick = np.flatnonzero(rng.random(len(src)) < 0.5)
        if len(pick):
            out = src.copy() if out is None else out
            out[pick] = _mirrored(out[pick], representation, axis)
    return images if out is None else torch.from_numpy(out)
