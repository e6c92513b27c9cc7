"""The paper's utility (section V-D): high grasps, from the top, of a comfortable width, close
to the nominal arm configuration.

    utility = w_height * height
              - w_width * |width - preferred_width|
              - w_approach * approach_angle
              - w_cspace * cspace_distance
              + w_score * score
              - w_lever_arm * lever_arm

height: base-frame z (m) of the point between the pads; width: the grasp's required width
(m); approach_angle: angle (rad) between the approach vector and straight down (0 = top-down,
pi/2 = from the side); cspace_distance: Euclidean norm (rad) of the joint-space move from the
reference configuration to the grasp configuration; score: the detector's score of the grasp
in [0, 1] (0 where it sent none); lever_arm: the gravity lever arm (m) about the closing axis
of the cloud segment between the pads (balance.py; 0 unless weighted). Weights:
params.UtilityWeights. The paper names the first four inputs but not the formula (the score
and lever-arm terms are ours, measured in params.UtilityWeights);
this linear form keeps each term's share readable (every plan reports its terms).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from services.planner.params import UtilityWeights

TERMS = ("height", "width", "approach_angle", "cspace_distance", "score", "lever_arm")


@dataclass(frozen=True)
class UtilityTerms:
    height: np.ndarray  # (N,) metres
    width: np.ndarray  # (N,) metres (the grasp's required width)
    approach_angle: np.ndarray  # (N,) radians from straight down
    cspace_distance: np.ndarray  # (N,) radians
    score: np.ndarray | None = None  # (N,) the detector's score; None or NaN counts as 0
    lever_arm: np.ndarray | None = None  # (N,) metres; None counts as 0

    def utility(self, w: UtilityWeights) -> np.ndarray:
        return (
            w.height * self.height
            - w.width * np.abs(self.width - w.preferred_width)
            - w.approach * self.approach_angle
            - w.cspace * self.cspace_distance
            + w.score * self.score_values()
            - w.lever_arm * self.lever_arm_values()
        )

    def score_values(self) -> np.ndarray:
        if self.score is None:
            return np.zeros_like(self.height)
        return np.nan_to_num(self.score, nan=0.0)

    def lever_arm_values(self) -> np.ndarray:
        return np.zeros_like(self.height) if self.lever_arm is None else self.lever_arm

    def term_dicts(self, order: np.ndarray) -> list[dict[str, float]]:
        """Each grasp's terms by TERMS name, for the grasps in ``order``."""
        values = [
            self.height,
            self.width,
            self.approach_angle,
            self.cspace_distance,
            self.score_values(),
            self.lever_arm_values(),
        ]
        return [{name: float(v[k]) for name, v in zip(TERMS, values, strict=True)} for k in order]


def approach_angles(approaches: np.ndarray) -> np.ndarray:
    """(N, 3) unit approach vectors -> angle to the base's -z axis (radians)."""
    return np.arccos(np.clip(-np.asarray(approaches)[:, 2], -1.0, 1.0))


def utility_terms(
    centres: np.ndarray,
    approaches: np.ndarray,
    widths: np.ndarray,
    q_grasp: np.ndarray,
    q_reference: np.ndarray,
    scores: np.ndarray | None = None,
    lever_arms: np.ndarray | None = None,
) -> UtilityTerms:
    return UtilityTerms(
        np.asarray(centres)[:, 2].copy(),
        np.asarray(widths, dtype=np.float64).copy(),
        approach_angles(approaches),
        np.linalg.norm(np.asarray(q_grasp) - np.asarray(q_reference), axis=1),
        None if scores is None else np.nan_to_num(np.asarray(scores, np.float64), nan=0.0),
        None if lever_arms is None else np.asarray(lever_arms, np.float64).copy(),
    )
