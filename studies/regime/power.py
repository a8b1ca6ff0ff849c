"""The regime study's power analysis (studies/regime/PROTOCOL.md, section 4), from the headline
study's stored runs alone: how far each endpoint scatters over training seeds, and the chance that
the study's decision rule reads a true effect of a given size as "reproduces".

    python studies/regime/power.py          # prints the tables, writes studies/regime/power/

Inputs: arm A of the headline study (studies/headline/runs/headline, every file's hash checked):
per training seed, the final policy's mean over its 20 test episodes of f1 and of the team return,
and the area under its validation curve (the mean of validation f1 over the periodic evaluations).
The simulation draws seed-level results from a normal law with those standard deviations and
applies the rule as the protocol writes it (a 95% percentile bootstrap interval of the mean
difference, an exact sign-flip or a two-sample permutation test, the smallest effect that counts);
2,000 simulated studies and 2,000 bootstrap draws each, where the report uses 10,000 draws.
"""

from __future__ import annotations

import sys
from pathlib import Path

import numpy as np
import pandas as pd

HERE = Path(__file__).resolve().parent
sys.path.insert(0, str(HERE.parents[1]))
from analysis.power import paired_rule, unpaired_rule  # noqa: E402
from runner.files import write_table  # noqa: E402
from studies.headline.run import LEARNERS, Run, ARM_A, held, stored  # noqa: E402

STORE = HERE.parents[0] / "headline" / "runs"
# the smallest effects that count (PROTOCOL.md, section 6); f2 and targets as the headline's rule has them
DELTA = {"f1": 0.03, "f2": 2.0, "targets": 0.3, "return": 150.0, "area": 0.03}
PAIRS = (("per_cmaddpg", "maddpg"), ("per_cmaddpg", "cmaddpg"), ("per_cmaddpg", "per_maddpg"),
         ("per_maddpg", "maddpg"), ("cmaddpg", "maddpg"))
SEED = 20261225


def seed_endpoints(store: Path = STORE) -> pd.DataFrame:
    """One row per learner and seed of arm A: f1, return and validation-curve area of the final policy."""
    rows = []
    for method in LEARNERS:
        for seed in range(10):
            run = Run(ARM_A, method, seed)
            if not held(store, run):
                raise SystemExit(f"{stored(store, run)}: not stored; the power analysis reads all 40 arm A runs")
            folder = stored(store, run)
            test = pd.read_csv(folder / "final_episodes.csv")
            curve = pd.read_csv(folder / "curve.csv")
            rows.append({"method": method, "seed": seed, "f1": test.exploration_rate.mean(),
                         "f2": test.uncertainty.mean(), "targets": test.targets_detected.mean(),
                         "return": test.team_return.mean(), "area": curve.eval_exploration_rate.dropna().mean(),
                         "f1_episode_sd": test.exploration_rate.std(ddof=1),
                         "return_episode_sd": test.team_return.std(ddof=1)})
    return pd.DataFrame(rows)


def scatter(seeds: pd.DataFrame) -> pd.DataFrame:
    """Seed-level sd of each method's endpoints, and of each pair's paired differences."""
    rows = []
    wide = {m: seeds[seeds.method == m].set_index("seed") for m in LEARNERS}
    for m in LEARNERS:
        rows += [{"what": m, "endpoint": e, "sd": wide[m][e].std(ddof=1), "corr": np.nan} for e in DELTA]
    for a, b in PAIRS:
        for e in DELTA:
            d = wide[a][e] - wide[b][e]
            rows.append({"what": f"{a} - {b}", "endpoint": e, "sd": d.std(ddof=1),
                         "corr": float(np.corrcoef(wide[a][e], wide[b][e])[0, 1])})
    return pd.DataFrame(rows)


def power_table(sds: dict[str, float], design: str, seeds: tuple[int, ...], effects: tuple[float, ...],
                delta: float) -> pd.DataFrame:
    rule = paired_rule if design == "paired" else unpaired_rule
    rows = []
    for label, sd in sds.items():
        for n in seeds:
            rng = np.random.default_rng([SEED, n, int(sd * 1e6)])
            for effect in effects:
                rep, con = rule(n, effect, sd, delta, rng)
                rows.append({"design": design, "sd": label, "sd_value": sd, "seeds": n, "effect": effect,
                             "p_reproduces": rep, "p_contradicts": con})
    return pd.DataFrame(rows)


def detectable(table: pd.DataFrame, power: float = 0.8) -> pd.DataFrame:
    """The smallest simulated effect read as "reproduces" with at least ``power``, per sd and seed count."""
    ok = table[table.p_reproduces >= power]
    out = ok.groupby(["design", "sd", "seeds"]).effect.min().rename("smallest_effect_at_80pct").reset_index()
    return table[["design", "sd", "seeds"]].drop_duplicates().merge(out, how="left")


STANDARD_EFFECTS = tuple(np.round(np.arange(0.0, 4.01, 0.25), 2))


def standardized(design: str, seeds: tuple[int, ...]) -> pd.DataFrame:
    """P(reproduces) against a true effect in units of the sd (of the paired differences, or of one
    group), with no smallest effect (delta 0): the interval and the p alone. Where an endpoint's
    delta is below the effect found here (every case in section 4), its own delta changes nothing."""
    table = power_table({"1 sd": 1.0}, design, seeds, STANDARD_EFFECTS, 0.0)
    return table.drop(columns=["sd", "sd_value"])


def detectable_by_endpoint(spread: pd.DataFrame, std: pd.DataFrame, power: float = 0.8) -> pd.DataFrame:
    """The smallest effect read "reproduces" with ``power`` for each endpoint: the standardized
    effect of ``std`` times the endpoint's sd (the pair's for paired designs, each method's for
    unpaired ones)."""
    k = std[std.p_reproduces >= power].groupby(["design", "seeds"]).effect.min()
    rows = []
    for r in spread.itertuples():
        design = "paired" if " - " in r.what else "unpaired"
        for (d, n), effect in k.items():
            if d == design:
                rows.append({"design": design, "what": r.what, "endpoint": r.endpoint, "seeds": n,
                             "sd": r.sd, "smallest_effect_at_80pct": effect * r.sd, "delta": DELTA[r.endpoint]})
    return pd.DataFrame(rows)


def main() -> None:
    out = HERE / "power"
    seeds = seed_endpoints()
    spread = scatter(seeds)
    f1 = spread[spread.endpoint == "f1"]
    pairs = f1[f1.what.str.contains(" - ")].set_index("what").sd
    methods = f1[~f1.what.str.contains(" - ")].set_index("what").sd
    paired_sds = {"smallest pair sd": pairs.min(), "C4 pair sd (PER-CMADDPG - MADDPG)": pairs["per_cmaddpg - maddpg"],
                  "largest pair sd": pairs.max()}
    grid_sds = {"MADDPG seed sd": methods["maddpg"], "PER-CMADDPG seed sd": methods["per_cmaddpg"]}
    effects = (0.0, 0.03, 0.05, 0.08, 0.10, 0.15, 0.20, 0.30, 0.40)
    paired = power_table(paired_sds, "paired", (3, 5, 10, 15, 20), effects, DELTA["f1"])
    unpaired = power_table(grid_sds, "unpaired", (3, 5, 8, 10), effects, DELTA["f1"])
    table = pd.concat([paired, unpaired], ignore_index=True)
    std = pd.concat([standardized("paired", (5, 6, 10, 15, 20)), standardized("unpaired", (3, 5, 8, 10))],
                    ignore_index=True)
    by_endpoint = detectable_by_endpoint(spread, std)
    episode_se = seeds[["f1_episode_sd", "return_episode_sd"]].median() / np.sqrt(20)
    write_table(out / "headline_seed_endpoints.csv", seeds)
    write_table(out / "scatter.csv", spread)
    write_table(out / "power.csv", table)
    write_table(out / "detectable.csv", detectable(table))
    write_table(out / "standardized.csv", std)
    write_table(out / "detectable_by_endpoint.csv", by_endpoint)
    pd.set_option("display.width", 160)
    print("seed-level scatter (headline arm A, final policies, 20 test episodes; auv_search_v2):")
    print(spread.round(4).to_string(index=False))
    print(f"\nmedian standard error of one seed's 20-episode mean: f1 {episode_se.f1_episode_sd:.4f}, "
          f"return {episode_se.return_episode_sd:.1f}")
    print("\nP(reproduces) by seeds and true effect (f1; delta 0.03):")
    print(table.pivot_table(index=["design", "sd", "seeds"], columns="effect", values="p_reproduces").round(2)
          .to_string())
    print("\nP(contradicts) at a true effect of 0 (the equivalence branch and hi < 0):")
    print(table[table.effect == 0].pivot_table(index=["design", "sd"], columns="seeds", values="p_contradicts")
          .round(2).to_string())
    print("\nsmallest effect read 'reproduces' with 80% power:")
    print(detectable(table).to_string(index=False))
    print("\nP(reproduces) against the true effect in sd units (delta 0):")
    print(std.pivot_table(index=["design", "seeds"], columns="effect", values="p_reproduces").round(2).to_string())
    print("\nsmallest effect read 'reproduces' with 80% power, by endpoint (standardized effect x sd):")
    print(by_endpoint.round(4).to_string(index=False))


if __name__ == "__main__":
    main()
