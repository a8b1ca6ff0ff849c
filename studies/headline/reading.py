"""The headline study read again: what its verdicts depend on, computed from its stored runs.

The pre-registered verdicts (PROTOCOL.md section 7) hold at one regime (200 episodes, about 2% of
the paper's sample-gradients) and one reading of the control rule. This module computes, beside
them and with the same rule: the best-on-validation policies; arm C's ten PER-CMADDPG runs (the
same configuration, another rounding) in place of arm A's, and the two pooled; t and BCa
intervals beside the percentile ones; the control rule read as its section 7 text has it; the
power of the rule at ten seeds for true effects of a given size; and how the learners' test
return and f1 go together. Nothing here changes a verdict of the protocol: it says how far each
one reaches.
"""

from __future__ import annotations

import numpy as np
import pandas as pd
from scipy import stats as sps

from analysis.paired import all_of, compare, verdict
from analysis.power import paired_rule

F1 = "exploration_rate"
DELTA = 0.03
COMPARISONS = [  # the pre-registered comparisons (PROTOCOL.md section 6); the report reads this list
    ("C1 PER effect, CNN", "per_cmaddpg", "cmaddpg"), ("C2 PER effect, MLP", "per_maddpg", "maddpg"),
    ("C3 CNN effect", "cmaddpg", "maddpg"), ("C4 PER-CMADDPG best", "per_cmaddpg", "maddpg"),
    ("C4 PER-CMADDPG best", "per_cmaddpg", "cmaddpg"), ("C4 PER-CMADDPG best", "per_cmaddpg", "per_maddpg"),
]
READINGS = ("arm A, final policies (pre-registered)", "arm A, best-on-validation policies",
            "arm C's PER-CMADDPG in place of arm A's", "arm A's and arm C's PER-CMADDPG pooled by seed")


def other_intervals(d: np.ndarray, reps: int = 10_000) -> dict[str, float]:
    """The t interval and the BCa bootstrap interval (scipy, seeded) of the mean of ``d``."""
    d = np.asarray(d, dtype=float)
    half = sps.t.ppf(0.975, len(d) - 1) * d.std(ddof=1) / np.sqrt(len(d))
    if np.ptp(d) == 0:
        bca = (d[0], d[0])
    else:
        res = sps.bootstrap((d,), np.mean, n_resamples=reps, method="BCa", random_state=np.random.default_rng(0))
        bca = (res.confidence_interval.low, res.confidence_interval.high)
    return {"t_low": d.mean() - half, "t_high": d.mean() + half, "bca_low": float(bca[0]), "bca_high": float(bca[1])}


def _seed_table(seeds: pd.DataFrame, reading: str) -> pd.DataFrame:
    """Arm A's per-seed f1 by method as the reading has it (rows: seeds, columns: methods)."""
    s = seeds[seeds.config == "headline"]
    policy = "best" if "best" in reading else "final"
    wide = s[s.policy == policy].pivot(index="seed", columns="method", values=F1)
    if reading.startswith("arm C's"):
        wide["per_cmaddpg"] = wide["per_cmaddpg_grouped"]
    elif reading.endswith("pooled by seed"):
        wide["per_cmaddpg"] = (wide["per_cmaddpg"] + wide["per_cmaddpg_grouped"]) / 2
    return wide


def readings(seeds: pd.DataFrame) -> pd.DataFrame:
    """Every comparison of C1-C4 on f1 under each reading, with the rule's verdict and three intervals."""
    rows = []
    for reading in READINGS:
        wide = _seed_table(seeds, reading)
        for family, first, second in COMPARISONS:
            c = compare(first, second, F1, wide[first].to_numpy(), wide[second].to_numpy())
            rows.append({"reading": reading, "family": family, "first": first, "second": second, "seeds": c.seeds,
                         "mean": c.mean, "low": c.low, "high": c.high,
                         **other_intervals(wide[first].to_numpy() - wide[second].to_numpy()),
                         "p_permutation": c.p_permutation, "verdict": verdict(c, DELTA)})
    return pd.DataFrame(rows)


def family_verdicts(table: pd.DataFrame) -> pd.DataFrame:
    """Each family's verdict under each reading (C4: all three of its comparisons)."""
    rows = [{"reading": r, "family": f, "verdict": all_of(g.verdict.tolist()) if len(g) > 1 else g.verdict.iloc[0]}
            for (r, f), g in table.groupby(["reading", "family"], sort=False)]
    return pd.DataFrame(rows).pivot(index="family", columns="reading", values="verdict")[list(READINGS)]


def reach_sentence(table: pd.DataFrame, control: pd.DataFrame) -> str:
    """Which pre-registered verdicts change under the other readings, and what the control read
    strictly does to them: one sentence for the report's verdicts."""
    fam = family_verdicts(table)
    parts = []
    for family, row in fam.iterrows():
        moved = [r for r in READINGS[1:] if row[r] != row[READINGS[0]]]
        if moved:
            parts.append(f"{family.split()[0]} reads {row[READINGS[0]]} pre-registered but "
                         + "; ".join(f"{row[r]} with {r}" for r in moved))
    out = ("Under the other readings of the same runs: " + ". ".join(parts) + "." if parts
           else "The other readings of the same runs give the same verdicts.")
    primary = control[control.primary] if len(control) else control
    if len(primary) and control_strictly(primary.iloc[0]["low"], primary.iloc[0]["high"]):
        out += (" Read as section 7 is written, the rounding control makes every verdict inconclusive. "
                "\"Read again\" below gives each reading.")
    return out


def control_strictly(low: float, high: float, delta: float = DELTA) -> bool:
    """Section 7's text: rounding moves f1 as much as the rule counts when the control's interval
    "lies outside [-delta, delta] on either side", read strictly: either end beyond +-delta."""
    return high > delta or low < -delta


def power_rows(seeds: pd.DataFrame, effects: tuple[float, ...] = (0.03, 0.05, 0.10)) -> pd.DataFrame:
    """P(reproduces) at the study's ten seeds for a true difference of each size, at each
    comparison's own seed-level sd of the paired differences (arm A, final policies)."""
    wide = _seed_table(seeds, READINGS[0])
    rows = []
    for family, first, second in COMPARISONS:
        sd = float((wide[first] - wide[second]).std(ddof=1))
        rng = np.random.default_rng([20261225, int(sd * 1e6)])
        row = {"comparison": f"{first} - {second}", "sd": sd}
        for effect in effects:
            row[f"P(reproduces) at +{effect:g}"] = paired_rule(len(wide), effect, sd, DELTA, rng)[0]
        rows.append(row)
    return pd.DataFrame(rows)


def return_and_f1(episodes: pd.DataFrame) -> dict[str, float]:  # {} where no return is stored
    """Across every learner run's final policy (arm A's four learners, PS-PPO, arm C): the
    correlation of its mean test return with its mean test f1, and each method's mean return."""
    e = episodes[(episodes.config == "headline") & (episodes.policy == "final")]
    if "team_return" not in e or e.team_return.isna().all():
        return {}
    runs = e.groupby(["method", "seed"])[["team_return", F1]].mean().reset_index()
    runs = runs[~runs.method.isin(("lawnmower", "greedy", "formation", "random"))]
    means = e.groupby("method").team_return.mean().to_dict()
    return {"runs": len(runs), "corr": float(np.corrcoef(runs.team_return, runs[F1])[0, 1]), **means}


def _cell(v: float) -> str:
    return f"{v:+.3f}"


def reading_lines(table: pd.DataFrame, control: pd.Series | None, power: pd.DataFrame, returns: dict) -> list[str]:
    """The report's section "Read again"."""
    lines = ["## Read again: how far each verdict reaches", "",
             "The verdicts above are the protocol's and stay as computed. They hold at this study's regime: 200 "
             "episodes and 19,500 updates of batch 128 per agent, about 2% of the paper's sample-gradients "
             "(450,000 updates of batch 256), with learners whose test return stays below every heuristic's. The "
             "same rule read on other views of the same runs (f1; `robustness.csv` holds every row):", "",
             "| family | " + " | ".join(READINGS) + " |", "|---|" + "---|" * len(READINGS)]
    for family, row in family_verdicts(table).iterrows():
        lines.append(f"| {family} | " + " | ".join(row.tolist()) + " |")
    lines += ["", "Each comparison's 95% intervals of the mean paired difference: percentile (the protocol's), t, "
              "and BCa; the first reading's and the arm C substitution's:", "",
              "| reading | comparison | mean | percentile | t | BCa | p | verdict |", "|---|---|---|---|---|---|---|---|"]
    for r in table[table.reading.isin(READINGS[::2])].itertuples():
        lines.append(f"| {r.reading} | {r.first} - {r.second} | {_cell(r.mean)} | [{_cell(r.low)}, {_cell(r.high)}] | "
                     f"[{_cell(r.t_low)}, {_cell(r.t_high)}] | [{_cell(r.bca_low)}, {_cell(r.bca_high)}] | "
                     f"{r.p_permutation:.3f} | {r.verdict} |")
    lines += [""]
    if control is not None:
        strict = control_strictly(control["low"], control["high"])
        lines += [f"**The rounding control read as section 7 is written.** Its interval, [{control['low']:+.3f}, "
                  f"{control['high']:+.3f}], is {(control['high'] - control['low']) / DELTA:.1f} times delta wide. "
                  "The second amendment read section 7's \"its interval lies outside [-delta, delta] on either side\" "
                  "as the whole interval beyond +delta or beyond -delta, a reading under which a control this wide "
                  "can hardly ever overturn a verdict; read strictly (either end beyond +-delta), "
                  + ("it does, and **every verdict reads \"inconclusive (rounding moves f1 by as much)\"**. "
                     if strict else "it does not. ")
                  + "What the control shows is that a rounding-only change moves a seed's f1 about as much as a "
                  "change of seed; it cannot show that the verdicts are robust to rounding.", ""]
    lines += ["**Power.** The protocol computed none. At ten paired seeds and each comparison's own seed-level sd "
              "of the differences, the chance that the rule reads a true difference as \"reproduces\" "
              "(`analysis/power.py`, 2,000 simulated studies):", "",
              "| comparison | sd of the differences | " + " | ".join(c for c in power.columns[2:]) + " |",
              "|---|---|" + "---|" * (len(power.columns) - 2)]
    for r in power.itertuples(index=False):
        lines.append(f"| {r[0]} | {r[1]:.3f} | " + " | ".join(f"{v:.2f}" for v in r[2:]) + " |")
    lines += [""]
    if not returns:
        return lines
    lines += [f"**Return and f1.** Across the {returns['runs']} learner runs' final policies (arm A's four "
              f"learners, PS-PPO and arm C), mean test return and mean test f1 correlate at {returns['corr']:.2f}: "
              "the learners that explore more earn more of the reward, and no learner here trades f1 for reward. "
              f"Mean test return: MADDPG {returns.get('maddpg', float('nan')):.0f}, PER-CMADDPG "
              f"{returns.get('per_cmaddpg', float('nan')):.0f}, PS-PPO {returns.get('ps_ppo', float('nan')):.0f}; the "
              f"lawnmower {returns.get('lawnmower', float('nan')):.0f}, greedy {returns.get('greedy', float('nan')):.0f},"
              f" the formation {returns.get('formation', float('nan')):.0f}: by the reward's own measure every "
              "learner is below every heuristic, so the regime is an under-trained one.", ""]
    return lines
