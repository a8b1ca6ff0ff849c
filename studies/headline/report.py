"""The headline study's report (PROTOCOL.md section 8), computed from the stored runs alone.

    python studies/headline/report.py              # writes studies/headline/report/

Reads every run in ``studies/headline/runs/`` (each file checked against its manifest's
SHA-256: a mismatch is refused), and writes, beside ``report.md``: every test episode
(``test_episodes.csv.gz``: method, seed, policy, episode and the metrics), the per-seed
endpoints, the endpoint table, the comparisons with each pre-registered verdict, every run's
provenance and Figure 5. Verdicts are computed only where both methods have all 10 seeds.
"""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
import pandas as pd  # noqa: E402

HERE = Path(__file__).resolve().parent
sys.path.insert(0, str(HERE.parents[1]))
from runner.cpu_kind import recorded as cpu_kind  # noqa: E402
from analysis.paired import REPRODUCES, Comparison, all_of, compare, holm, mirror, verdict  # noqa: E402
from analysis.rliable_stats import stratified_bootstrap  # noqa: E402
from analysis.stats import bootstrap_ci, iqm  # noqa: E402
from runner import manifest  # noqa: E402
from runner.files import atomic_write_bytes, read_table, write_table  # noqa: E402
from studies.headline import reading  # noqa: E402
from studies.headline.run import HEURISTICS, LEARNERS, held  # noqa: E402

METRICS = {"exploration_rate": False, "uncertainty": True, "targets_detected": False}  # lower is better?
LABEL = {"exploration_rate": "f1", "uncertainty": "f2", "targets_detected": "targets found"}
DELTA = {"exploration_rate": 0.03, "uncertainty": 2.0, "targets_detected": 0.3}  # PROTOCOL.md section 7
SEEDS = 10
REPS = 10_000  # bootstrap resamples (PROTOCOL.md section 6)
PAPER = {"method": "per_cmaddpg (paper)", "exploration_rate": 0.8932, "uncertainty": 39.0417, "targets_detected": 6.0}
COMPARISONS = reading.COMPARISONS  # (family, first, second): PROTOCOL.md section 6, one list
ARM_B_SEEDS = 5
ARM_B_COMPARISONS = [("B a strict reading", "per_cmaddpg", "maddpg")]
CONTROL = ("C0 rounding control", "per_cmaddpg_grouped", "per_cmaddpg")  # arm C against arm A's PER-CMADDPG
BESIDE = [*[("beside: against a heuristic", m, h) for m in (*LEARNERS, "ps_ppo") for h in ("lawnmower", "formation")],
          ("beside: PS-PPO", "ps_ppo", "per_cmaddpg")]
NOISE_FLOOR = "inconclusive (rounding moves f1 by as much)"
STRICT_READING = [  # each of arm B's keys and what the paper's text says of it
    "| key | arm B | textual support |", "|---|---|---|",
    "| `obs_pose` | false (the four maps) | the paper says so (Section 4.3) |",
    "| `sensor_model` | exponential, Eq. 6 | contradicts itself (Eq. 6 against Section 5.1's P_D 0.7, P_F 0.3) |",
    "| `critic_reads_obs` | false (the global state) | contradicts itself (Section 4.6: the state is every agent's "
    "observation; Section 4.6.1: the global state) |",
    "| `start_margin` | 0 m (on the edge) | silent |",
    "| `w_collision`, `w_boundary` | 5, 5 | silent (the model page's choice) |",
    "| `noise_std` | 0.1, constant | silent |",
    "| `policy_reg`, `grad_clip` | 0, 0 | silent |",
    "| `lr_final` | 1 (constant 1e-3) | the paper gives 1e-3 (Table 2) and no schedule |",
    "| `policy_average` | 0 | silent |",
]
EPISODE_COLUMNS = ["config", "method", "seed", "policy", "episode", "eval_seed", "exploration_rate", "uncertainty",
                   "targets_detected", "detected_cells", "true_coverage", "auv_coverage_min", "collisions",
                   "boundary_hits", "team_return"]


def load(store: Path) -> tuple[pd.DataFrame, pd.DataFrame, pd.DataFrame]:
    """Every stored run's test episodes, curves and manifest."""
    from studies.headline.run import protocol_queue, train_cost

    episodes, curves, runs = [], [], []
    for run in protocol_queue():
        if not held(store, run):
            runs.append({"config": run.name, "method": run.method, "seed": run.seed, "stored": False})
            continue
        folder = store / run.name / run.method / f"seed{run.seed}"
        manifest = json.loads((folder / "MANIFEST.json").read_text())
        listed = manifest["files"]  # only what the manifest hashed is read (held checked every hash)
        for policy, name in (("final", "final_episodes.csv"), ("best", "best_episodes.csv")):
            if name in listed:
                e = read_table(folder / name).assign(config=run.name, policy=policy, method=run.method)
                episodes.append(e[[c for c in EPISODE_COLUMNS if c in e.columns]])
        if "curve.csv" in listed:
            curves.append(read_table(folder / "curve.csv").assign(config=run.name, method=run.method))
        cpu = manifest["cpu"]
        runs.append({"config": run.name, "method": run.method, "seed": run.seed, "stored": True,
                     "env_version": manifest["env_version"], "git_commit": manifest["git_commit"][:10],
                     "cpu_kind": cpu_kind(cpu),
                     "resumed_on_other_cpu": manifest["resumed_on_other_cpu"],
                     "wall_min": None, "sessions": None, "last_core_share": None,
                     **({k: v for k, v in train_cost(folder).items() if k != "last_cpu_min"}
                        if manifest["train_wall_s"] else {})})
    eps = pd.concat(episodes, ignore_index=True) if episodes else pd.DataFrame(columns=EPISODE_COLUMNS)
    return eps, (pd.concat(curves, ignore_index=True) if curves else pd.DataFrame()), pd.DataFrame(runs)


def per_seed(episodes: pd.DataFrame) -> pd.DataFrame:
    """One row per config, method, policy and seed: the mean over its test episodes."""
    return (episodes.groupby(["config", "method", "policy", "seed"])[list(METRICS)].mean().reset_index())


def endpoint_table(seeds: pd.DataFrame, episodes: pd.DataFrame, config: str, policy: str) -> pd.DataFrame:
    rows = []
    s = seeds[(seeds.config == config) & (seeds.policy == policy)]
    for method, g in s.groupby("method", sort=False):
        if method in HEURISTICS:  # no training seed: its runs are its test episodes
            g = episodes[(episodes.config == config) & (episodes.method == method) & (episodes.policy == "final")]
            unit = f"{len(g)} episodes"
        else:
            unit = f"{len(g)} seed" + ("s" if len(g) != 1 else "")
        row = {"method": method, "n": unit}
        for metric in METRICS:
            x = g[metric].to_numpy(float)
            lo, hi = bootstrap_ci(x)
            row |= {f"{metric}_mean": x.mean(), f"{metric}_iqm": iqm(x), f"{metric}_low": lo, f"{metric}_high": hi}
        rows.append(row)
    return pd.DataFrame(rows)


def summary_rows(main: pd.DataFrame, paper_text: pd.DataFrame) -> pd.DataFrame:
    """The endpoints in the layout docs quote from (``method, scenario, metric, mean, ci_low,
    ci_high, iqm, n``): arm A's methods as themselves, arm B's as ``paper_text.<method>``."""
    rows = []
    for prefix, table in (("", main), ("paper_text.", paper_text)):
        for r in table.itertuples():
            for metric in METRICS:
                rows.append({"method": prefix + r.method, "scenario": "default", "metric": metric,
                             "mean": getattr(r, f"{metric}_mean"), "ci_low": getattr(r, f"{metric}_low"),
                             "ci_high": getattr(r, f"{metric}_high"), "iqm": getattr(r, f"{metric}_iqm"),
                             "n": int(r.n.split()[0])})
    return pd.DataFrame(rows, columns=["method", "scenario", "metric", "mean", "ci_low", "ci_high", "iqm", "n"])


def paired(seeds: pd.DataFrame, pairs: list[tuple[str, str, str]], config: str, need: int, rule: bool,
           policy: str = "final") -> pd.DataFrame:
    """Each pair's comparison on every endpoint, paired by seed. A heuristic's side is its mean
    over the same test episodes, the same value for every seed of the other side. ``rule``: the
    verdict of PROTOCOL.md section 7 once ``need`` seeds are in; otherwise the row says why not."""
    s = seeds[(seeds.config == config) & (seeds.policy == policy)]
    rows = []
    for family, first, second in pairs:
        a, b = s[s.method == first].set_index("seed"), s[s.method == second].set_index("seed")
        if second in HEURISTICS and len(b):
            b = pd.DataFrame([b.iloc[0]] * len(a), index=a.index)
        common = sorted(set(a.index) & set(b.index))
        if len(common) < 2:
            continue
        for metric, lower in METRICS.items():
            c = compare(first, second, metric, a.loc[common, metric].to_numpy(), b.loc[common, metric].to_numpy(),
                        lower, reps=REPS)
            whole = len(common) >= need
            if not whole:
                reading = f"interim, {len(common)} of {need} seeds"
            else:
                reading = verdict(c, DELTA[metric]) if rule else f"{len(common)} seeds, no verdict"
            rows.append({"family": family, **c.row(), "verdict": reading, "primary": metric == "exploration_rate"})
    out = pd.DataFrame(rows)
    if len(out) and rule:
        out["p_holm"] = np.nan
        for metric in METRICS:  # the four families of the primary and of each secondary endpoint
            idx = out.index[out.metric == metric]
            out.loc[idx, "p_holm"] = holm(out.loc[idx, "p_permutation"].tolist())
    return out


def comparisons(seeds: pd.DataFrame, config: str = "headline", policy: str = "final") -> pd.DataFrame:
    """The pre-registered comparisons C1-C4 (PROTOCOL.md section 6), with their verdicts."""
    return paired(seeds, COMPARISONS, config, SEEDS, rule=True, policy=policy)


def rounding_control(seeds: pd.DataFrame, episodes: pd.DataFrame) -> tuple[pd.DataFrame, str]:
    """Arm C against arm A's PER-CMADDPG, and what it says (PROTOCOL.md section 7 and its
    amendment): ``not run``, interim, ``void`` (bit-identical test episodes), ``noise floor``
    (rounding alone moves f1 as much as the rule counts) or ``below the rule``."""
    table = paired(seeds, [CONTROL], "headline", SEEDS, rule=True)
    _, control, arm_a = CONTROL
    c_seeds = set(seeds[(seeds.config == "headline") & (seeds.method == control)].seed)
    if not c_seeds:
        return table, "not run"
    if len(c_seeds) < SEEDS:
        return table, f"interim, {len(c_seeds)} of {SEEDS} seeds"
    metrics = list(METRICS)
    e = episodes[(episodes.config == "headline") & (episodes.policy == "final") & episodes.seed.isin(c_seeds)]
    x = e[e.method == control].sort_values(["seed", "episode"])[metrics].to_numpy()
    y = e[e.method == arm_a].sort_values(["seed", "episode"])[metrics].to_numpy()
    if x.shape == y.shape and np.array_equal(x, y):
        return table, "void"
    row = table[table.primary].iloc[0]
    c = Comparison(**{f: row[f] for f in Comparison.__dataclass_fields__})
    delta = DELTA["exploration_rate"]
    either_way = REPRODUCES in (verdict(c, delta), verdict(mirror(c), delta))
    beyond = c.low > delta or c.high < -delta
    return table, ("noise floor" if either_way or beyond else "below the rule")


def claim_verdicts(table: pd.DataFrame, noise_floor: bool = False) -> dict[str, str]:
    """Each family's verdict on the primary endpoint (C4: all three of its comparisons); where
    the rounding control moved f1 as much as the rule counts, every verdict is inconclusive,
    with the rule's own reading beside."""
    out: dict[str, str] = {}
    if not len(table):
        return out
    primary = table[table.primary]
    for family, g in primary.groupby("family", sort=False):
        verdicts = g.verdict.tolist()
        if any(v.startswith("interim") for v in verdicts):
            out[family] = verdicts[0]
        else:
            rule = all_of(verdicts) if len(verdicts) > 1 else verdicts[0]
            out[family] = f"{NOISE_FLOOR}; the rule alone: {rule}" if noise_floor else rule
    return out


def figure5(curves: pd.DataFrame, levels: pd.DataFrame, path: Path) -> None:
    """Validation f1 against training episodes: mean and 95% band over seeds, heuristics beside."""
    fig, ax = plt.subplots(figsize=(7, 5))
    if len(curves):
        c = curves[(curves.config == "headline") & curves.eval_exploration_rate.notna()]
        for method, g in c.groupby("method", sort=False):
            by_ep = g.groupby("episode").eval_exploration_rate
            mean = by_ep.mean()
            band = by_ep.apply(lambda x: pd.Series(stratified_bootstrap(np.mean, x.to_numpy()[:, None], reps=1000)
                                                   if len(x) > 1 else (x.iloc[0], x.iloc[0])))
            band = band.unstack()
            n = g.seed.nunique()
            ax.plot(mean.index + 1, mean.values, label=f"{method} ({n} seed{'s' if n != 1 else ''})")
            ax.fill_between(mean.index + 1, band[0].values, band[1].values, alpha=0.2)
    for k, (_, row) in enumerate(levels.iterrows()):  # the heuristics' test-episode levels, for reference
        ax.axhline(row.exploration_rate_mean, ls=("--", "-.", ":", (0, (5, 2, 1, 2, 1, 2)))[k % 4], lw=1.2,
                   color=("0.25", "0.45", "0.6", "0.35")[k % 4], label=f"{row.method} (test episodes)")
    ax.set_xlabel("training episode")
    ax.set_ylabel("f1, noise-free, 10 validation episodes")
    ax.set_title("Figure 5: validation f1 over training (auv_search_v2, mean and 95% band over seeds)", fontsize=9)
    ax.legend(fontsize=7, loc="upper center", bbox_to_anchor=(0.5, -0.14), ncol=3, frameon=False)
    fig.tight_layout()
    for ext in ("png", "pdf"):
        fig.savefig(path.with_suffix(f".{ext}"), dpi=130, metadata={"CreationDate": None} if ext == "pdf" else None)
    plt.close(fig)


def fmt(x: float, digits: int = 3) -> str:
    return "" if x is None or (isinstance(x, float) and np.isnan(x)) else f"{x:.{digits}f}"


def endpoint_md(table: pd.DataFrame, paper: bool) -> list[str]:
    if table.empty and not paper:
        return ["No run of this arm is stored yet."]
    lines = ["| method | n | f1 mean [95% CI] (IQM) | f2 mean [95% CI] (IQM) | targets found mean [95% CI] (IQM) |",
             "|---|---|---|---|---|"]
    for _, r in table.iterrows():
        def cell(m: str) -> str:
            d = 1 if m == "uncertainty" else 3
            low, high = r[f"{m}_low"], r[f"{m}_high"]
            interval = "no interval" if np.isnan(low) else f"{fmt(low, d)}, {fmt(high, d)}"
            return f"{fmt(r[f'{m}_mean'], d)} [{interval}] ({fmt(r[f'{m}_iqm'], d)})"

        cells = [cell(m) for m in METRICS]
        lines.append(f"| {r.method} | {r.n} | " + " | ".join(cells) + " |")
    if paper:
        lines.append(f"| {PAPER['method']} | the paper, Table 3 | {PAPER['exploration_rate']} | "
                     f"{PAPER['uncertainty']} | {PAPER['targets_detected']} |")
    return lines


def comparison_md(table: pd.DataFrame) -> list[str]:
    if table.empty:
        return ["No comparison has two paired seeds yet."]
    lines = ["| comparison | endpoint | seeds | mean diff [95% CI] | IQM diff | P(first > second) [95% CI] | "
             "paired wins | permutation p (Holm) | verdict |", "|---|---|---|---|---|---|---|---|---|"]
    for _, r in table.iterrows():
        d = 1 if r.metric == "uncertainty" else 3
        secondary = "" if r.primary else " (secondary)"
        lines.append(f"| {r.family}: {r['first']} - {r['second']} | {LABEL[r.metric]}{secondary} "
                     f"| {r.seeds} | {fmt(r['mean'], d)} [{fmt(r.low, d)}, {fmt(r.high, d)}] | {fmt(r.iqm, d)} | "
                     f"{fmt(r.p_improvement, 2)} [{fmt(r.p_improvement_low, 2)}, {fmt(r.p_improvement_high, 2)}] | "
                     f"{fmt(r.paired_wins, 2)} | {fmt(r.p_permutation, 4)}{holm_cell(r)} | "
                     f"{r.verdict} |")
    return lines + ["", "Each difference is signed so that positive favours the first method: first - second for f1 "
                        "and targets found, second - first for f2 (lower is better); `comparisons.csv` holds them "
                        "signed the same way."]


def holm_cell(r: pd.Series) -> str:
    """`` (p_holm)`` where the row belongs to a family the protocol corrects, else nothing."""
    p = r.get("p_holm", np.nan)
    return "" if p is None or np.isnan(p) else f" ({fmt(p, 4)})"


def control_kinds(runs: pd.DataFrame) -> str:
    """The CPU kinds of the rounding control's stored pairs (PROTOCOL.md, amendment 4): a pair
    computed on two kinds differs by the kernels' rounding as well as the grouping's."""
    _, control, arm_a = CONTROL
    a = runs[runs.stored & (runs.config == "headline")].set_index(["method", "seed"]).cpu_kind
    pairs = [(a[(arm_a, s)], a[(control, s)]) for m, s in a.index if m == control and (arm_a, s) in a.index]
    if not pairs:
        return ""
    counts = pd.Series([f"arm A on {x}, arm C on {y}" for x, y in pairs]).value_counts()
    across = sum(x != y for x, y in pairs)
    return ("CPU kinds of the control's pairs: " + "; ".join(f"{k} ({n})" for k, n in counts.items()) + ". "
            + (f"{across} of {len(pairs)} pairs ran on two CPU kinds: they differ by the kernels' rounding as well "
               "as the grouping's, both rounding only (PROTOCOL.md, amendment 4)." if across else
               "Every pair ran on one CPU kind."))


def pairing_lines(seeds: pd.DataFrame) -> list[str]:
    """What pairing by seed buys (descriptive, no verdict): how far the rounding control moves one seed's f1,
    against the spread over seeds, and for each main comparison the two methods' correlation by seed with
    the paired and unpaired standard errors of the mean difference (final policies, f1)."""
    f1 = seeds[(seeds.config == "headline") & (seeds.policy == "final")].pivot(
        index="seed", columns="method", values="exploration_rate")
    _, control, arm_a = CONTROL
    moved = (f1[control] - f1[arm_a]).dropna()
    lines = [f"Per seed (descriptive, not read by the rule): rounding alone moved f1 by {fmt(moved.abs().mean())} on "
             f"average and by up to {fmt(moved.abs().max())} (seed {int(moved.abs().idxmax())}); {arm_a}'s f1 has "
             f"sd {fmt(f1[arm_a].std())} over seeds; the two runs of a seed correlate at "
             f"{fmt(f1[control].corr(f1[arm_a]), 2)}.", "",
             "| comparison | correlation by seed | SE paired | SE unpaired |", "|---|---|---|---|"]
    for first, second in dict.fromkeys((first, second) for _, first, second in COMPARISONS):  # C1's pair is C4's too
        a, b = f1[first], f1[second]
        n = len((a - b).dropna())
        lines.append(f"| {first} - {second} | {fmt(a.corr(b), 2)} | {fmt((a - b).std() / np.sqrt(n))} | "
                     f"{fmt(np.sqrt(a.var() / n + b.var() / n))} |")
    return lines + [""]


def _strictly_moved(control: pd.DataFrame) -> bool:
    """Whether the control, read as section 7 is written, moves f1 as much as the rule counts."""
    primary = control[control.primary] if len(control) else control
    return bool(len(primary)) and reading.control_strictly(primary.iloc[0]["low"], primary.iloc[0]["high"])


def rounding_md(table: pd.DataFrame, status: str, main: pd.DataFrame, kinds: str = "") -> list[str]:
    """Arm C's section: what the control says, which CPU kinds its pairs ran on, and which of
    the main comparisons are smaller than what rounding alone moved f1."""
    text = {"not run": "No run of arm C is stored yet; it runs last (PROTOCOL.md section 4).",
            "void": "Void: every test episode of arm C equals arm A's bit for bit, so the two kernels round alike "
                    "on this CPU and the control measures nothing.",
            "noise floor": "Rounding alone moves f1 as much as the rule counts (PROTOCOL.md section 7 and its "
                           f"amendment): every verdict above reads \"{NOISE_FLOOR}\".",
            "below the rule": "By the second amendment's reading the control moves f1 less than the rule counts. "
                              + ("Read as section 7 is written (either end of its interval beyond +-delta) it moves "
                                 "f1 as much, and every verdict would read \"" + NOISE_FLOOR + "\" (\"Read again\" "
                                 "below): the control cannot show the verdicts robust to rounding."
                                 if _strictly_moved(table) else
                                 "Read as section 7 is written (either end of its interval beyond +-delta) it does "
                                 "not either: its whole interval lies inside +-delta.")}
    lines = [text.get(status, f"{status.capitalize()}: no reading yet."), "",
             "How the control is read was fixed by the protocol's second amendment (2026-12-21), made with 10 of "
             "the 76 runs stored (the four heuristics, seed 0 of arm A's five learned methods, MADDPG's seed 1) "
             "and none of arm C's.", ""] + ([kinds, ""] if kinds else [])
    if len(table):
        lines += comparison_md(table) + [""]
        row = table[table.primary].iloc[0]
        reach = max(abs(row.low), abs(row.high))
        smaller = ([f"{r.family}: {r.first} - {r.second}" for r in main[main.primary].itertuples()
                    if abs(r.mean) < reach] if len(main) else [])
        lines += [f"Rounding alone moved the mean f1 by {fmt(row['mean'])} (95% interval {fmt(row.low)} to "
                  f"{fmt(row.high)}); main comparisons whose mean difference is inside +-{fmt(reach)}: "
                  + (", ".join(smaller) if smaller else "none") + ".", ""]
    return lines


def main(argv: list[str] | None = None) -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--store", type=Path, default=HERE / "runs")
    ap.add_argument("--out", type=Path, default=HERE / "report")
    ap.add_argument("--void", type=Path, help="runs the protocol voided, read by nothing but named (default: "
                                              "void/ beside the store)")
    args = ap.parse_args(argv)
    out = args.out
    out.mkdir(parents=True, exist_ok=True)
    episodes, curves, runs = load(args.store)
    seeds = per_seed(episodes)
    write_table(out / "test_episodes.csv.gz", episodes.sort_values(["config", "method", "seed", "policy", "episode"]))
    write_table(out / "endpoints_by_seed.csv", seeds)
    write_table(out / "runs.csv", runs)
    if len(curves):
        keep = ["config", "method", "seed", "episode", "team_return", "noise_std", "q_abs", "q_bias", "wall_s",
                *[c for c in curves.columns if c.startswith("eval_")]]
        write_table(out / "curves.csv.gz", curves[[c for c in keep if c in curves.columns]])
    main_final = endpoint_table(seeds, episodes, "headline", "final")
    main_best = endpoint_table(seeds, episodes, "headline", "best")
    paper_final = endpoint_table(seeds, episodes, "headline_paper_text", "final")
    write_table(out / "endpoints.csv", pd.concat([main_final.assign(config="headline", policy="final"),
                                                 main_best.assign(config="headline", policy="best"),
                                                 paper_final.assign(config="headline_paper_text", policy="final")]))
    write_table(out / "summary.csv", summary_rows(main_final, paper_final))
    table = comparisons(seeds)
    control, control_status = rounding_control(seeds, episodes)
    arm_b = paired(seeds, ARM_B_COMPARISONS, "headline_paper_text", ARM_B_SEEDS, rule=False)
    beside = paired(seeds, BESIDE, "headline", SEEDS, rule=False)
    write_table(out / "comparisons.csv", pd.concat([t.assign(config=c) for t, c in
                                                   ((table, "headline"), (control, "headline"),
                                                    (arm_b, "headline_paper_text"), (beside, "headline"))
                                                   if len(t)] or [pd.DataFrame()]))
    claims = claim_verdicts(table, noise_floor=control_status == "noise floor")
    robust = reading.readings(seeds) if set(seeds.method) >= {*LEARNERS, "per_cmaddpg_grouped"} else None
    levels = main_final[main_final.method.isin(HEURISTICS)]
    figure5(curves, levels, out / "fig5_validation_curves")

    stored = runs[runs.stored]
    kinds = sorted(set(stored.cpu_kind.dropna()))
    learner_seeds = {m: int(((stored.config == "headline") & (stored.method == m)).sum()) for m in LEARNERS}
    lines = ["# The headline study: does PER-CMADDPG win? (auv_search_v2)", "",
             f"Env version: **auv_search_v2**. CPU kind of the runs: {', '.join(kinds) or 'none yet'}. "
             f"Protocol: [PROTOCOL.md](../PROTOCOL.md) (committed before the first run; its amendments at its end). "
             f"Runs stored: {len(stored)} of {len(runs)} "
             f"(learners of arm A: {', '.join(f'{m} {n}' for m, n in learner_seeds.items())} of {SEEDS} seeds).", ""]
    lines += ["## Verdicts (primary endpoint: the final policy's f1 on the 20 test episodes)", ""]
    if not claims:
        lines += ["No comparison has two seeds of both methods yet.", ""]
    for family, v in claims.items():
        lines.append(f"- **{family}**: {v}")
    lines += ["", "Rule (PROTOCOL.md section 7): reproduces when the 95% interval of the mean paired difference is "
              "above 0, the mean at least delta (f1 0.03) and the permutation p below 0.05; contradicts when the "
              "interval is below 0 or lies whole inside +-delta; inconclusive otherwise. Verdicts only with 10 seeds "
              "of both.", "",
              "These verdicts hold at this study's regime only: 200 episodes, an update every 5 steps at batch 128 "
              "(about 2% of the paper's sample-gradients), learners whose test return stays below every "
              "heuristic's." + (" " + reading.reach_sentence(robust, control) if robust is not None else ""), ""]
    lines += ["## Endpoints: arm A, final policies", ""] + endpoint_md(main_final, paper=True) + [""]
    lines += ["Heuristics: one deterministic fleet (random: one seed), their runs are the 20 test episodes; "
              "learners' runs are their training seeds (each the mean of its 20 test episodes).", ""]
    lines += ["## Comparisons (paired by seed, final policies)", ""] + comparison_md(table) + [""]
    lines += ["## Figure 5", "", "![Figure 5](fig5_validation_curves.png)", "",
              "Validation f1 (10 validation episodes, noise-free) every 10 episodes; the dashed lines are the "
              "heuristics' test-episode levels. The paper's Figure 5 reports convergence at 400 (PER-CMADDPG), "
              "690 (CMADDPG) and 750 (MADDPG) of 1000 episodes; this study's budget is 200.", ""]
    lines += ["## Best-on-validation policies (reported, never decided on)", ""] + endpoint_md(main_best, False) + [""]
    lines += ["## Beside the learners (paired by seed, no verdicts)", ""]
    lines += (comparison_md(beside[beside.primary]) if len(beside) else ["No learner run is stored yet."]) + [""]
    lines += ["Each learner's seeds against a heuristic's mean over the same 20 test episodes, and PS-PPO against "
              "PER-CMADDPG seed by seed; f1 only here (every endpoint in `comparisons.csv`).", ""]
    lines += ["## Arm B: a strict reading of the paper (5 seeds, descriptive, no verdict)", ""]
    lines += endpoint_md(paper_final, False)
    lines += ["", "Arm B (the config `headline_paper_text`, named \"the paper's text\" in the protocol) sets every "
              "departure of PROTOCOL.md section 1 to one reading of the paper, the budget excepted (an update every "
              "5 steps, as arm A). Only part of it is the paper's text:", "", *STRICT_READING, ""]
    if len(arm_b):
        lines += comparison_md(arm_b) + [""]
    lines += ["## Arm C: the rounding control", ""] + rounding_md(control, control_status, table, control_kinds(runs))
    if control_status in ("below the rule", "noise floor"):
        lines += pairing_lines(seeds)
    if robust is not None:
        write_table(out / "robustness.csv", robust)
        control_row = control[control.primary].iloc[0] if len(control) else None
        lines += reading.reading_lines(robust, control_row, reading.power_rows(seeds), reading.return_and_f1(episodes))
    missing = runs[~runs.stored]
    lines += ["## Runs", "", f"Stored: {len(stored)}; still to run: {len(missing)}"
              + (f" (next: {', '.join(f'{r.config} {r.method} {r.seed}' for r in missing.head(6).itertuples())})"
                 if len(missing) else "") + ".", ""]
    void_dir = args.void or args.store.parent / "void"
    void = [json.loads(m.read_text())["run"] for m in void_dir.glob("*/*/seed*/MANIFEST.json")]
    if void:
        named = ", ".join(f"{r['config']} {r['method']} seed {r['seed']}"
                          for r in sorted(void, key=lambda r: (r["config"], r["method"], r["seed"])))
        runs_word = "run" if len(void) == 1 else "runs"
        lines += [f"Void (PROTOCOL.md, amendment 3): {len(void)} PS-PPO {runs_word} trained on blank observations "
                  f"at the study's commit ({named}), kept in `void/` with their hashes and read by no table, figure "
                  "or comparison here; PS-PPO's runs are computed again at the amendment's commit.", ""]
    if len(missing):
        from studies.headline.run import job_minutes_left, protocol_queue

        todo = [r for r in protocol_queue() if (r.name, r.method, r.seed) in
                set(zip(missing.config, missing.method, missing.seed))]
        minutes, unknown = job_minutes_left(args.store, todo)
        lines += [f"Expected job time of the runs still to run: about {minutes / 60:.1f} h on idle cores "
                  f"({minutes / 120:.1f} h on two), at the median CPU time of the stored runs of each one's method and arm"
                  + (f"; {unknown} of them of a method with no stored run, not counted" if unknown else "") + ".", ""]
    if len(stored):
        lines += ["Training wall time: every session of the run summed (a run stopped at a session's end resumes from "
                  "its checkpoint in a later one); core share: the last session's CPU time over its wall time, below "
                  "1 where the run shared its core with other jobs, so its wall time overstates its cost.", "",
                  "| config | method | seed | env | commit | CPU kind | resumed on another CPU | training wall (min) "
                  "| sessions | core share |",
                  "|---|---|---|---|---|---|---|---|---|---|"]
        for r in stored.itertuples():
            trained = pd.notna(r.sessions)
            lines.append(f"| {r.config} | {r.method} | {r.seed} | {r.env_version} | {r.git_commit} | {r.cpu_kind} | "
                         f"{'yes' if r.resumed_on_other_cpu else 'no'} | {fmt(r.wall_min, 1)} | "
                         f"{int(r.sessions) if trained else ''} | {fmt(r.last_core_share, 2)} |")
    atomic_write_bytes(out / "report.md", ("\n".join(lines) + "\n").encode())
    manifest.write(out)  # last: the report is read (and quoted) only whole
    print(f"wrote {out / 'report.md'}")


if __name__ == "__main__":
    main()
