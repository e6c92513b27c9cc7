"""What one detection may cost in memory, and how its samples are cut into chunks that fit.

The hand search holds, per sample, arrays over its neighbours within the hand's reach and,
per orientation, over the neighbours in the hand's slab; the images hold one uint8 image per
candidate. Both grow with the sample count, so the detector runs the samples in contiguous
chunks whose estimated cost fits the request's budget (results do not depend on the chunks:
every sample is searched on its own). The cost model is an upper bound fitted to measured
peaks (tracemalloc around search_hands on a 300k-point cube and the table_mug scan, K = 8 to
64): at most 16 bytes per neighbour plus 64 per slab neighbour and orientation, with every
neighbour counted as in the slab (real surfaces put 11-13% there), plus each candidate's image
and grasp. The cloud's own preparation (voxels, normals, neighbour index) costs about 400
bytes per input point, open3d's allocations included.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from graspd.schema.errors import ResourceExhaustedError

MiB = 1024 * 1024
BYTES_PER_NEIGHBOUR = 16
BYTES_PER_SLAB_NEIGHBOUR_ORIENTATION = 64
BYTES_PER_INPUT_POINT = 400
BYTES_PER_KEPT_CANDIDATE = 200  # pose, width, sample point, score, orientation


@dataclass(frozen=True)
class DetectionBudget:
    """A request's working-memory budget, in bytes."""

    bytes: int

    @classmethod
    def megabytes(cls, mb: float) -> DetectionBudget:
        return cls(int(mb * MiB))

    def per_sample(self, neighbours: np.ndarray, orientations: int, image_bytes: int) -> np.ndarray:
        """Estimated bytes of each sample's search and of its candidates' images."""
        k = orientations
        search = neighbours.astype(np.int64) * (
            BYTES_PER_NEIGHBOUR + BYTES_PER_SLAB_NEIGHBOUR_ORIENTATION * k
        )
        return search + k * (image_bytes + BYTES_PER_KEPT_CANDIDATE)

    def for_chunks(self, input_points: int, samples: int, orientations: int) -> int:
        """What is left for one chunk after the cloud's preparation and the candidates kept
        across chunks; refused up front when nothing is."""
        fixed = input_points * BYTES_PER_INPUT_POINT
        kept = samples * orientations * BYTES_PER_KEPT_CANDIDATE
        left = self.bytes - fixed - kept
        if left <= 0:
            field, what = (
                ("cloud", f"{input_points} points")
                if fixed >= kept
                else ("params.num_samples", f"{samples} samples x {orientations} orientations")
            )
            raise ResourceExhaustedError(
                field,
                f"{what} need about {(fixed + kept) / MiB:.0f} MiB before any search, more than "
                f"this service's {self.bytes / MiB:.0f} MiB per request "
                "(--max-request-memory-mb)",
            )
        return left

    def first_block(self, input_points: int, orientations: int, image_bytes: int, left: int) -> int:
        """How many samples to query first: as many as fit even if every point were within
        every sample's reach, between 1 and 64."""
        worst = self.per_sample(np.array([input_points]), orientations, image_bytes)[0]
        return int(np.clip(left // max(worst, 1), 1, 64))


def split_by_cost(costs: np.ndarray, limit: int) -> list[tuple[int, int]]:
    """Contiguous [lo, hi) runs of ``costs`` each summing to at most ``limit`` (a run holds at
    least one item; the caller refuses an item above the limit first)."""
    runs, lo, total = [], 0, 0
    for i, c in enumerate(costs.tolist()):
        if i > lo and total + c > limit:
            runs.append((lo, i))
            lo, total = i, 0
        total += c
    if lo < len(costs):
        runs.append((lo, len(costs)))
    return runs
