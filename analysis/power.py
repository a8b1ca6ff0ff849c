"""The chance that a pre-registered decision rule reads a true effect as "reproduces", by
simulation: the rule of studies/headline/PROTOCOL.md section 7 (a 95% percentile bootstrap
interval of the mean difference, an exact sign-flip or a two-sample permutation test, the
smallest effect that counts), applied to seed-level results drawn from a normal law.

Used by studies/regime/power.py (the regime study's design) and studies/headline/report.py
(the headline's power at its own seeds).
"""

from __future__ import annotations

import itertools

import numpy as np

SIMS, DRAWS = 2000, 2000  # simulated studies, bootstrap draws each


def _percentiles(boot: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    return np.percentile(boot, 2.5, axis=1), np.percentile(boot, 97.5, axis=1)


def paired_rule(n: int, effect: float, sd: float, delta: float, rng: np.random.Generator) -> tuple[float, float]:
    """P(reproduces), P(contradicts) of the paired rule for ``n`` seeds, a true mean difference
    ``effect`` and a seed-level sd of the differences ``sd``."""
    d = effect + sd * rng.standard_normal((SIMS, n))
    idx = rng.integers(0, n, size=(DRAWS, n))
    signs = (np.array(list(itertools.product((1.0, -1.0), repeat=n))) if n <= 12
             else rng.choice((1.0, -1.0), size=(4096, n)))
    rep = con = 0
    for chunk in np.array_split(d, 20):
        lo, hi = _percentiles(chunk[:, idx].mean(axis=2))
        mean = chunk.mean(axis=1)
        p = (np.abs(chunk @ signs.T) / n >= np.abs(mean)[:, None] - 1e-12).mean(axis=1)
        rep += int(np.sum((lo > 0) & (mean >= delta) & (p < 0.05)))
        con += int(np.sum((hi < 0) | ((lo > -delta) & (hi < delta))))
    return rep / SIMS, con / SIMS


def unpaired_rule(n: int, effect: float, sd: float, delta: float, rng: np.random.Generator) -> tuple[float, float]:
    """The same rule for two independent groups of ``n`` seeds (two scenarios of a grid): the
    interval from each group's own bootstrap, p from permuting the pooled labels."""
    x = effect + sd * rng.standard_normal((SIMS, n))
    y = sd * rng.standard_normal((SIMS, n))
    ix, iy = rng.integers(0, n, size=(DRAWS, n)), rng.integers(0, n, size=(DRAWS, n))
    perms = np.argsort(rng.random((2000, 2 * n)), axis=1)
    rep = con = 0
    for cx, cy in zip(np.array_split(x, 20), np.array_split(y, 20)):
        lo, hi = _percentiles(cx[:, ix].mean(axis=2) - cy[:, iy].mean(axis=2))
        mean = cx.mean(axis=1) - cy.mean(axis=1)
        pooled = np.concatenate([cx, cy], axis=1)[:, perms]  # (sims, perms, 2n)
        diffs = pooled[..., :n].mean(axis=2) - pooled[..., n:].mean(axis=2)
        p = (np.abs(diffs) >= np.abs(mean)[:, None] - 1e-12).mean(axis=1)
        rep += int(np.sum((lo > 0) & (mean >= delta) & (p < 0.05)))
        con += int(np.sum((hi < 0) | ((lo > -delta) & (hi < delta))))
    return rep / SIMS, con / SIMS
