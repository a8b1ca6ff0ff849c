"""Each ablation variant against its base method, paired by training seed.

A variant and its base ran on the same seeds, scenario and budget, so their difference is
taken seed by seed (variant minus base, each seed's evaluation mean on the same test seeds)
and its interval is a percentile bootstrap over seeds of those paired differences; the
probability of improvement is rliable's (P(a variant seed beats a base seed), ties half,
lower uncertainty better) with the stratified bootstrap of :mod:`analysis.rliable_stats`.
"""

from __future__ import annotations

import numpy as np
import pandas as pd
from rliable import metrics as rly

from analysis.rliable_stats import score_matrix, stratified_bootstrap
from analysis.paper_numbers import PAPER_LITERAL
from analysis.stats import bootstrap_ci

METRICS = {"exploration_rate": False, "uncertainty": True, "targets_detected": False}  # lower is better?
KIND_LABELS = {"method": "changes the paper's method", "observation": "changes the observation",
               "task": "changes the task", "setting": "a setting the paper leaves open"}
PAPER_TEXT_LABEL = "the paper's text, where our default departs from it"


def back_to_the_paper(keys: dict[str, object]) -> bool:
    """Whether a variant only sets keys back to the paper's literal values (PAPER_LITERAL):
    it undoes one of our departures rather than changing the paper's method."""
    return bool(keys) and all(k in PAPER_LITERAL and PAPER_LITERAL[k][0] == v for k, v in keys.items())


def paired_difference(variant: pd.Series, base: pd.Series) -> tuple[float, float, float, int]:
    """Mean of ``variant - base`` over the seeds both have, with a 95% bootstrap CI and the
    number of pairs; inputs are seed-indexed means."""
    seeds = sorted(set(variant.index) & set(base.index))
    diff = np.array([variant[s] - base[s] for s in seeds], dtype=float)
    lo, hi = bootstrap_ci(diff)
    return float(diff.mean()) if len(diff) else float("nan"), lo, hi, len(diff)


def ablation_table(episodes: pd.DataFrame, variants: dict[str, dict], scenario: str = "default") -> pd.DataFrame:
    """One row per variant and metric: the paired difference to its base and the
    probability that the variant improves on it."""
    rows = []
    here = episodes[episodes.scenario == scenario]
    for name, spec in variants.items():
        base = spec["method"]
        if not ((here.method == name).any() and (here.method == base).any()):
            continue
        for metric, lower in METRICS.items():
            v = here[here.method == name].groupby("seed")[metric].mean()
            b = here[here.method == base].groupby("seed")[metric].mean()
            mean, lo, hi, pairs = paired_difference(v, b)
            x = score_matrix(here, name, metric, [scenario], lower)
            y = score_matrix(here, base, metric, [scenario], lower)
            poi_lo, poi_hi = stratified_bootstrap(rly.probability_of_improvement, x, y)
            keys = {**{f"learner.{k}": val for k, val in spec["learner"].items()},
                    **{f"env.{k}": val for k, val in spec["env"].items()}}
            rows.append({"variant": name, "base": base, "changes": spec["changes"],
                         "paper_text": back_to_the_paper(keys),
                         "keys": ", ".join(f"{k}={val}" for k, val in keys.items()), "metric": metric,
                         "lower_is_better": lower, "variant_mean": float(v.mean()), "base_mean": float(b.mean()),
                         "difference": mean, "ci_low": lo, "ci_high": hi, "pairs": pairs,
                         "p_improvement": float(rly.probability_of_improvement(x, y)),
                         "poi_low": poi_lo, "poi_high": poi_hi})
    return pd.DataFrame(rows)


def ablation_lines(table: pd.DataFrame, evaluated_on: str = "test") -> list[str]:
    """The report's section: one row per variant, the paired differences and P(improvement)."""
    if table.empty:
        return []
    lines = ["## Ablations: each variant against its base method", "",
             f"Same training seeds, budget and {evaluated_on} seeds as the base; difference = variant minus base, paired"
             " by training seed, with a 95% bootstrap CI over the pairs; P(improve) is rliable's probability"
             " that a variant seed beats a base seed (lower f2 better), with a stratified bootstrap CI."
             " Full table: `ablations.csv`.", "",
             "| variant | base | keys | kind | f1 difference | f2 difference | targets difference | P(improve) f1 |",
             "|---|---|---|---|---|---|---|---|"]
    for name, g in table.groupby("variant", sort=False):
        r = g.set_index("metric")

        def cell(metric: str) -> str:
            row = r.loc[metric]
            ci = f" [{row.ci_low:+.3f}, {row.ci_high:+.3f}]" if np.isfinite(row.ci_low) else ""
            return f"{row.difference:+.3f}{ci}"

        f1 = r.loc["exploration_rate"]
        kind = PAPER_TEXT_LABEL if f1.paper_text else KIND_LABELS[f1.changes]
        lines.append(f"| {name} | {f1.base} | {f1['keys']} | {kind} | {cell('exploration_rate')} | "
                     f"{cell('uncertainty')} | {cell('targets_detected')} | "
                     f"{f1.p_improvement:.2f} [{f1.poi_low:.2f}, {f1.poi_high:.2f}] |")
    pairs = int(table.pairs.min())
    lines += ["", f"Pairs per variant: {pairs} training seed(s)" + (
        "; with fewer than 5 the intervals carry no weight." if pairs < 5 else "."), ""]
    return lines
