"""Statistics over recorded clutter rounds: intervals, pooled seeds and paired comparisons.

Why rounds, not attempts: attempts within a round are not independent. One hard object fails
several times in a row (the large clamp: 22 of the 63 failures of the seed-1 active run), and
a round that ends early takes its leftovers with it, so a binomial interval over attempts is
too narrow. Rounds are independent draws (each has its own seed, objects and pour), so the
intervals here resample whole rounds with replacement (a percentile bootstrap of the ratio
successes / executed attempts, or successes / objects), seeded so that a summary is replayable.

Paired comparisons: two runs with the same runner seed pour the same scenes round for round
(same round_seed), so the difference of their rates is resampled over the rounds both
finished, each resample taking the same rounds from both. That removes the scene-to-scene
spread, which is most of it; what is left is how differently the two runs went on the same
scenes.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from graspd.schema.errors import InvalidArgumentError

BOOTSTRAP_SAMPLES = 2000
BOOTSTRAP_SEED = 0
LEVEL = 0.95


@dataclass(frozen=True)
class RoundTotals:
    """One finished round: its identity and the counts the rates are made of."""

    scenario: str
    round_seed: int
    successes: int
    attempts: int  # executed grasps (no_feasible_plan events are not attempts)
    objects: int


def round_key(record: dict) -> int:
    """A round's identity across runs: its seed (runner seed x 1000 + index); records written
    before round_seed existed fall back to the index."""
    return int(record.get("round_seed", record["round"]))


def round_totals(records: list[dict]) -> list[RoundTotals]:
    """The finished rounds of ``records`` (one run or several pooled), with their counts."""
    rounds = {(r["scenario"], round_key(r)): r for r in records if r["type"] == "round"}
    executed: dict[tuple[str, int], list[dict]] = {k: [] for k in rounds}
    for a in records:
        k = (a.get("scenario"), round_key(a)) if a["type"] == "attempt" else None
        if k in executed and a["outcome"] != "no_feasible_plan":
            executed[k].append(a)
    return [
        RoundTotals(
            scenario=k[0],
            round_seed=k[1],
            successes=sum(a["outcome"] == "success" for a in executed[k]),
            attempts=len(executed[k]),
            objects=int(r["objects"]),
        )
        for k, r in sorted(rounds.items())
    ]


def _resample(n: int, samples: int, seed: int) -> np.ndarray:
    return np.random.default_rng(seed).integers(0, n, size=(samples, n))


def _interval(values: np.ndarray, level: float) -> list[float] | None:
    values = values[np.isfinite(values)]
    if len(values) == 0:
        return None
    lo, hi = np.quantile(values, [(1 - level) / 2, (1 + level) / 2])
    return [float(lo), float(hi)]


def _ratios(num: np.ndarray, den: np.ndarray, idx: np.ndarray) -> np.ndarray:
    n, d = num[idx].sum(axis=1), den[idx].sum(axis=1)
    with np.errstate(invalid="ignore", divide="ignore"):
        return np.where(d > 0, n / np.maximum(d, 1), np.nan)


def ratio_interval(
    numerators,
    denominators,
    samples: int = BOOTSTRAP_SAMPLES,
    seed: int = BOOTSTRAP_SEED,
    level: float = LEVEL,
) -> list[float] | None:
    """[lo, hi] of sum(numerators) / sum(denominators) under resampling the rounds (one entry
    each); None for fewer than two rounds, where resampling says nothing."""
    num = np.asarray(numerators, dtype=np.float64)
    den = np.asarray(denominators, dtype=np.float64)
    if len(num) != len(den):
        raise ValueError("numerators and denominators differ in length")
    if len(num) < 2:
        return None
    return _interval(_ratios(num, den, _resample(len(num), samples, seed)), level)


def rate_intervals(totals: list[RoundTotals], **kw) -> dict[str, list[float] | None]:
    """95% intervals of one scenario's grasp success rate and clearance."""
    s = [t.successes for t in totals]
    return {
        "grasp_success_rate_ci95": ratio_interval(s, [t.attempts for t in totals], **kw),
        "clearance_rate_ci95": ratio_interval(s, [t.objects for t in totals], **kw),
    }


def check_disjoint(runs: dict[str, list[dict]]) -> None:
    """Refuse to pool runs that recorded the same round (scenario and round seed): it would be
    counted twice. ``runs`` maps a name (the run's folder) to its records."""
    seen: dict[tuple[str, int], str] = {}
    for name, records in runs.items():
        for r in records:
            if r["type"] != "round":
                continue
            k = (r["scenario"], round_key(r))
            if k in seen and seen[k] != name:
                raise InvalidArgumentError(
                    "runs",
                    f"round seed {k[1]} ({k[0]}) is recorded in both {seen[k]} and {name}: "
                    "pooling would count it twice (runs to pool need different --seed)",
                )
            seen[k] = name


def _column(rows: list[RoundTotals], field: str) -> np.ndarray:
    return np.array([getattr(t, field) for t in rows], dtype=np.float64)


def _rate(rows: list[RoundTotals], field: str) -> float | None:
    den = sum(getattr(t, field) for t in rows)
    return sum(t.successes for t in rows) / den if den else None


def paired_difference(
    a: list[RoundTotals],
    b: list[RoundTotals],
    samples: int = BOOTSTRAP_SAMPLES,
    seed: int = BOOTSTRAP_SEED,
    level: float = LEVEL,
) -> dict[str, dict]:
    """Per scenario both ran: run a minus run b on the rounds both finished (same round seed),
    grasp success rate and clearance, each with a paired-bootstrap 95% interval."""
    out: dict[str, dict] = {}
    for scenario in sorted({t.scenario for t in a} & {t.scenario for t in b}):
        ta = {t.round_seed: t for t in a if t.scenario == scenario}
        tb = {t.round_seed: t for t in b if t.scenario == scenario}
        common = sorted(ta.keys() & tb.keys())
        ra, rb = [ta[k] for k in common], [tb[k] for k in common]
        entry: dict = {"rounds": len(common)}
        idx = _resample(len(common), samples, seed) if len(common) >= 2 else None
        for name, field in (("grasp_success_rate", "attempts"), ("clearance_rate", "objects")):
            va, vb = _rate(ra, field), _rate(rb, field)
            diff = None if va is None or vb is None else va - vb
            ci = None
            if idx is not None and diff is not None:
                da = _ratios(_column(ra, "successes"), _column(ra, field), idx)
                db = _ratios(_column(rb, "successes"), _column(rb, field), idx)
                ci = _interval(da - db, level)
            entry[name] = {"a": va, "b": vb, "difference": diff, "difference_ci95": ci}
        out[scenario] = entry
    return out
