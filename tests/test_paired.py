"""Paired comparisons and the pre-registered decision rule (analysis.paired)."""

from __future__ import annotations

import numpy as np
import pytest

from analysis.paired import CONTRADICTS, INCONCLUSIVE, REPRODUCES, all_of, compare, holm, permutation_p, verdict


def test_the_permutation_p_counts_every_sign_flip_with_the_observed_one():
    # all ten differences positive: only the all-plus and all-minus flips are as extreme
    assert permutation_p(np.ones(10)) == pytest.approx(2 / 1024)
    # one pair: both flips are as extreme as the observed
    assert permutation_p(np.array([0.3])) == 1.0
    assert permutation_p(np.array([1.0, -1.0, 1.0, -1.0])) == 1.0


def test_holm_adjusts_in_order_and_stays_monotone():
    assert holm([0.01, 0.04, 0.03]) == pytest.approx([0.03, 0.06, 0.06])
    assert holm([0.5]) == [0.5]


def test_a_clear_improvement_reproduces_and_its_mirror_contradicts():
    rng = np.random.default_rng(0)
    b = rng.uniform(0.6, 0.7, 10)
    a = b + 0.08 + rng.normal(0, 0.01, 10)
    up = compare("a", "b", "exploration_rate", a, b, reps=2000)
    assert up.low > 0 and up.paired_wins == 1.0 and up.p_permutation < 0.01
    assert verdict(up, delta=0.03) == REPRODUCES
    assert verdict(compare("b", "a", "exploration_rate", b, a, reps=2000), delta=0.03) == CONTRADICTS


def test_no_effect_inside_delta_contradicts_a_claim_and_a_noisy_one_is_inconclusive():
    rng = np.random.default_rng(1)
    b = rng.uniform(0.6, 0.7, 10)
    tiny = compare("a", "b", "exploration_rate", b + rng.normal(0, 0.002, 10), b, reps=2000)
    assert verdict(tiny, delta=0.03) == CONTRADICTS  # the whole interval inside +-delta
    noisy = compare("a", "b", "exploration_rate", b + rng.normal(0.02, 0.15, 10), b, reps=2000)
    assert verdict(noisy, delta=0.03) == INCONCLUSIVE


def test_lower_is_better_turns_the_sign():
    c = compare("a", "b", "uncertainty", np.array([30.0, 31, 29]), np.array([40.0, 41, 39]), lower_is_better=True,
                reps=500)
    assert c.mean == pytest.approx(10.0) and c.paired_wins == 1.0


def test_a_claim_of_several_comparisons_needs_all_of_them():
    assert all_of([REPRODUCES, REPRODUCES]) == REPRODUCES
    assert all_of([REPRODUCES, INCONCLUSIVE]) == INCONCLUSIVE
    assert all_of([REPRODUCES, CONTRADICTS]) == CONTRADICTS


def test_unpaired_values_are_refused():
    with pytest.raises(ValueError, match="one value per seed"):
        compare("a", "b", "exploration_rate", np.ones(3), np.ones(4))


def test_the_drawn_at_once_improvement_is_rliables():
    from rliable import metrics as rly

    from analysis.paired import improvement

    rng = np.random.default_rng(4)
    for x, y in [(rng.normal(size=10), rng.normal(size=10)), (np.array([1.0, 2, 2, 3]), np.array([2.0, 2, 1, 5]))]:
        assert improvement(x, y)[0] == pytest.approx(rly.probability_of_improvement(x[:, None], y[:, None]))


def test_the_mean_interval_is_a_percentile_bootstrap_over_seeds():
    from analysis.paired import percentile_interval, resample

    d = np.arange(10, dtype=float)
    draws = resample(10, 5000, seed=0)
    assert draws.shape == (5000, 10) and draws.min() == 0 and draws.max() == 9
    lo, hi = percentile_interval(d[draws].mean(axis=1))
    assert lo < d.mean() < hi and hi - lo == pytest.approx(2 * 1.96 * d.std() / np.sqrt(10), rel=0.1)
