"""Paired comparisons of two methods over training seeds, and a pre-registered decision rule.

Seed ``s`` of one method is set against seed ``s`` of the other (both scored on the same test
episodes), so each comparison is a vector of paired differences ``d_s``. For it: the mean and
IQM, a 95% interval of the mean from the stratified bootstrap (one task, the seeds as runs;
the draws made at once, :func:`resample`), rliable's probability of improvement with its
interval, the paired share of seeds where the first is higher, and an exact paired
permutation test (every sign flip of ``d``). :func:`verdict` reads them by the rule a study
writes before its data (the headline study: studies/headline/PROTOCOL.md, section 7).
"""

from __future__ import annotations

import itertools
from dataclasses import asdict, dataclass

import numpy as np
from rliable import metrics as rly


BOOTSTRAP_REPS = 10_000
REPRODUCES, CONTRADICTS, INCONCLUSIVE = "reproduces", "contradicts", "inconclusive"


def permutation_p(d: np.ndarray) -> float:
    """Two-sided exact paired permutation test of mean(d) = 0: the share of the 2^n sign
    flips whose |mean| is at least the observed one (the observed one included)."""
    d = np.asarray(d, dtype=float)
    if len(d) > 20:
        raise ValueError(f"permutation_p: {len(d)} pairs make 2^{len(d)} sign flips; at most 20 enumerated")
    signs = np.array(list(itertools.product((1.0, -1.0), repeat=len(d))))
    means = np.abs(signs @ d) / len(d)
    observed = abs(d.mean())
    return float(np.mean(means >= observed - 1e-12 * max(1.0, observed)))


def holm(pvalues: list[float]) -> list[float]:
    """Holm-Bonferroni adjusted p-values, in the given order."""
    order = np.argsort(pvalues)
    m = len(pvalues)
    adjusted = np.empty(m)
    running = 0.0
    for rank, i in enumerate(order):
        running = max(running, (m - rank) * pvalues[i])
        adjusted[i] = min(1.0, running)
    return adjusted.tolist()


def resample(n: int, reps: int, seed: int | np.random.Generator) -> np.ndarray:
    """``reps`` bootstrap draws of ``n`` runs with replacement, one row each: rliable's stratified
    bootstrap for one task (the seeds as runs), drawn at once instead of a resample at a time."""
    return np.random.default_rng(seed).integers(0, n, size=(reps, n))


def improvement(x: np.ndarray, y: np.ndarray) -> np.ndarray:
    """rliable's probability of improvement ``P(X > Y)`` (ties half, the Mann-Whitney U over
    ``n * m``) of each row of ``x`` over the same row of ``y``."""
    x, y = np.atleast_2d(x)[:, :, None], np.atleast_2d(y)[:, None, :]
    return ((x > y) + 0.5 * (x == y)).mean(axis=(1, 2))


def percentile_interval(values: np.ndarray, level: float = 0.95) -> tuple[float, float]:
    half = (1 - level) / 2 * 100
    lo, hi = np.percentile(values, [half, 100 - half])
    return float(lo), float(hi)


@dataclass(frozen=True)
class Comparison:
    """A against B on one metric (signed so that positive is better for A), paired by seed."""
    first: str
    second: str
    metric: str
    seeds: int
    mean: float
    iqm: float
    low: float              # 95% stratified-bootstrap interval of the mean difference
    high: float
    p_improvement: float    # rliable's P(A > B) over seeds (ties half)
    p_improvement_low: float
    p_improvement_high: float
    paired_wins: float      # share of seeds where A's value is above B's (ties half)
    p_permutation: float

    def row(self) -> dict:
        return asdict(self)


def compare(first: str, second: str, metric: str, a: np.ndarray, b: np.ndarray, lower_is_better: bool = False,
            reps: int = BOOTSTRAP_REPS) -> Comparison:
    """``a`` and ``b``: per-seed values of the same seeds in the same order."""
    a, b = np.asarray(a, dtype=float), np.asarray(b, dtype=float)
    if a.shape != b.shape or a.ndim != 1:
        raise ValueError(f"compare: paired values need one value per seed each, got shapes {a.shape}, {b.shape}")
    sign = -1.0 if lower_is_better else 1.0
    x, y = sign * a, sign * b
    d = x - y
    lo, hi = percentile_interval(d[resample(len(d), reps, seed=0)].mean(axis=1))
    rng = np.random.default_rng(1)
    pi_lo, pi_hi = percentile_interval(improvement(x[resample(len(x), reps, rng)], y[resample(len(y), reps, rng)]))
    return Comparison(first, second, metric, len(d), float(d.mean()), float(rly.aggregate_iqm(d[:, None])),
                      lo, hi, float(rly.probability_of_improvement(x[:, None], y[:, None])), pi_lo, pi_hi,
                      float(np.mean(np.where(d > 0, 1.0, np.where(d == 0, 0.5, 0.0)))), permutation_p(d))


def mirror(c: Comparison) -> Comparison:
    """The same comparison read from the other side (second against first)."""
    return Comparison(c.second, c.first, c.metric, c.seeds, -c.mean, -c.iqm, -c.high, -c.low, 1 - c.p_improvement,
                      1 - c.p_improvement_high, 1 - c.p_improvement_low, 1 - c.paired_wins, c.p_permutation)


def verdict(c: Comparison, delta: float, alpha: float = 0.05) -> str:
    """The rule of studies/headline/PROTOCOL.md section 7 for "first beats second":
    reproduces when the interval is above 0, the mean at least ``delta`` and p below ``alpha``;
    contradicts when the interval is below 0, or lies inside (-delta, delta) whole;
    inconclusive otherwise."""
    if c.low > 0 and c.mean >= delta and c.p_permutation < alpha:
        return REPRODUCES
    if c.high < 0 or (-delta < c.low and c.high < delta):
        return CONTRADICTS
    return INCONCLUSIVE


def all_of(verdicts: list[str]) -> str:
    """A claim made of several comparisons (each must hold): reproduces if all do, contradicts
    if any contradicts, else inconclusive."""
    if verdicts and all(v == REPRODUCES for v in verdicts):
        return REPRODUCES
    if any(v == CONTRADICTS for v in verdicts):
        return CONTRADICTS
    return INCONCLUSIVE
