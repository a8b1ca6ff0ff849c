"""The budget study's report: does each learner keep what it learned over the budget?

Reads the pipeline's result files only: the training curves (periodic noise-free
evaluations on the validation seeds), the final policies' evaluations on the test seeds
(``eval/``) and the best-on-validation policies' evaluations on the same test seeds
(``eval_best/``). Writes ``budget.md``, ``budget_stability.csv`` (one row per learner and
seed), ``budget_test.csv``, the figure ``budget_curves.png`` and the curves themselves,
``budget_curves.csv.gz`` (one row per learner x seed x training episode, every column of the
runs' ``curve.csv`` at full precision), every test episode (``budget_episodes.csv.gz``) and
the row's settings (``budget_config.yaml``): a committed row can then be compared, episode for
episode, with a rerun or with another row after the runs' own files are gone
(``studies/budget/compare_rows.py --retrace``), and a later session carries its runs into the
row's report and trains only the rest (``--carry``, ``--partial``: studies/budget/budget_runs.py).

The stability bar: for every learner, the mean over seeds of the evaluated f1 at
the last evaluation is at least ``STABILITY_BAR`` of the mean over seeds of each seed's best
evaluation over the run.
"""

from __future__ import annotations

import sys
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[2]))  # `python studies/budget/report.py` from the root

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
import pandas as pd  # noqa: E402
import yaml  # noqa: E402

from studies.budget.budget_runs import (CONFIG_FILE, CURVES_FILE, EPISODES_FILE, PROVENANCE, PROVENANCE_FILE,  # noqa: E402
                                  StudyRuns, load_runs)
from analysis.figures import _save  # noqa: E402
from runner.cpu_kind import recorded as cpu_kind  # noqa: E402
from analysis.report import report_arguments  # noqa: E402
from analysis.walltime import RunTime, run_time  # noqa: E402
from analysis.stats import bootstrap_ci, run_values  # noqa: E402
from runner.files import atomic_write_bytes, write_table  # noqa: E402
from runner.pipeline_config import LEARNERS, PipelineConfig  # noqa: E402

STABILITY_BAR = 0.95
TEST_METRICS = {"exploration_rate": "f1", "uncertainty": "f2", "targets_detected": "targets found",
                "auv_coverage_min": "worst AUV's coverage", "auv_path_min": "worst AUV's path (m)"}
LATE_EPISODES = 50  # the stretch the critic and the actions are read over: the run's end


def committed_curves(curves: pd.DataFrame) -> pd.DataFrame:
    """The default scenario's training curves in a fixed order, so a rerun writes the same bytes."""
    frame = curves[curves.scenario == "default"].drop(columns="scenario")
    return frame.sort_values(["method", "seed", "episode"], kind="stable").reset_index(drop=True)


def behaviour_table(curves: pd.DataFrame, late: int = LATE_EPISODES) -> pd.DataFrame:
    """Per learner and seed, beyond f1: over the last ``late`` episodes the critics' mean Q
    against the discounted returns the same steps collected (``q_bias``, overestimation when
    positive), the share of training actions near the turn limit; and at the last periodic
    evaluation the worst AUV's coverage and the evaluated turns at the limit."""
    runs = curves[(curves.scenario == "default") & ~curves.warmup.astype(bool)]
    rows = []
    for (method, seed), g in runs.groupby(["method", "seed"], sort=True):
        tail = g[g.episode > g.episode.max() - late]
        last = g.dropna(subset=["eval_exploration_rate"]).sort_values("episode").iloc[-1]
        rows.append({"method": method, "seed": int(seed), "q": float(tail.q_episode.mean()),
                     "collected": float(tail.return_episode.mean()), "q_bias": float(tail.q_bias.mean()),
                     "saturation": float(tail.saturation.mean()),
                     "worst_coverage": float(last.eval_auv_coverage_min),
                     "turns_at_limit": float(last.eval_turn_limit_share)})
    return pd.DataFrame(rows)


def stability_table(curves: pd.DataFrame, late_episodes: int = LATE_EPISODES) -> pd.DataFrame:
    """Per learner and seed: the best periodic evaluation (validation seeds), where it fell,
    and the last one; the mean and spread of the evaluations over the last ``late_episodes``
    episodes and the mean over the stretch of as many before them."""
    ev = curves[curves.scenario == "default"].dropna(subset=["eval_exploration_rate"])
    rows = []
    for (method, seed), g in ev.groupby(["method", "seed"], sort=True):
        g = g.sort_values("episode")
        best = g.loc[g.eval_exploration_rate.idxmax()]
        last = g.iloc[-1]
        end = int(g.episode.max())
        late = g[g.episode > end - late_episodes].eval_exploration_rate
        before = g[(g.episode > end - 2 * late_episodes) & (g.episode <= end - late_episodes)].eval_exploration_rate
        rows.append({"method": method, "seed": int(seed), "evaluations": len(g),
                     "best_f1": float(best.eval_exploration_rate), "best_episode": int(best.episode) + 1,
                     "last_f1": float(last.eval_exploration_rate), "last_episode": int(last.episode) + 1,
                     "last_over_best": float(last.eval_exploration_rate / best.eval_exploration_rate),
                     "late_f1": float(late.mean()), "late_sd": float(late.std(ddof=1)) if len(late) > 1 else np.nan,
                     "before_f1": float(before.mean()) if len(before) else np.nan})
    return pd.DataFrame(rows)


def drift_summary(table: pd.DataFrame, final: pd.DataFrame | None = None) -> pd.DataFrame:
    """Per learner, means over seeds: is a last evaluation below the best a drift (the late
    plateau below the one before it) or a fluctuation (the plateau level, the best one of
    many evaluations that scatter about it)? With the final policies' test episodes, also
    their per-episode f1 standard deviation: how much one policy's f1 varies by episode."""
    out = table.groupby("method", sort=False)[["best_f1", "last_f1", "late_f1", "before_f1", "late_sd"]].mean()
    out["late_over_best"] = out.late_f1 / out.best_f1
    out["late_over_before"] = out.late_f1 / out.before_f1
    if final is not None:
        per_seed = final[final.method.isin(out.index)].groupby(["method", "seed"]).exploration_rate.std()
        out["episode_sd"] = per_seed.groupby("method").mean()
    return out.reset_index()


def stability_summary(table: pd.DataFrame) -> pd.DataFrame:
    out = table.groupby("method", sort=False).agg(seeds=("seed", "nunique"), best_f1=("best_f1", "mean"),
                                                  last_f1=("last_f1", "mean")).reset_index()
    out["ratio"] = out.last_f1 / out.best_f1
    out["holds"] = out.ratio >= STABILITY_BAR
    return out


def test_table(final: pd.DataFrame, best: pd.DataFrame) -> pd.DataFrame:
    """Mean and bootstrap 95% CI over seeds (heuristics: over episodes) of each test metric,
    for the final and the best-on-validation policies."""
    rows = []
    for policy, df in (("final", final), ("best on validation", best)):
        for method, g in df.groupby("method", sort=False):
            if policy != "final" and method not in LEARNERS:
                continue
            row = {"method": method, "policy": policy if method in LEARNERS else "(heuristic)"}
            for metric in TEST_METRICS:
                x, unit = run_values(g, metric)  # the statistics' one rule: seed means, or episodes
                lo, hi = bootstrap_ci(x)
                row.update({metric: float(x.mean()), f"{metric}_lo": lo, f"{metric}_hi": hi, "n": len(x),
                            "unit": unit})
            rows.append(row)
    return pd.DataFrame(rows)


def curves_figure(curves: pd.DataFrame, final: pd.DataFrame, out: Path) -> Path:
    """Evaluated f1 and f2 over the whole budget, per learner: the seeds' mean and their
    range; heuristic levels from the test seeds."""
    ev = curves[curves.scenario == "default"].dropna(subset=["eval_exploration_rate"])
    fig, axes = plt.subplots(1, 2, figsize=(12, 4.2))
    for ax, metric, label in ((axes[0], "exploration_rate", "evaluated f1 (exploration rate)"),
                              (axes[1], "uncertainty", "evaluated f2 (uncertainty)")):
        for method, g in ev.groupby("method", sort=True):
            by_ep = g.groupby("episode")[f"eval_{metric}"]
            x = by_ep.mean().index + 1
            line, = ax.plot(x, by_ep.mean().to_numpy(), marker="o", ms=3, label=f"{method} (mean of seeds)")
            ax.fill_between(x, by_ep.min().to_numpy(), by_ep.max().to_numpy(), color=line.get_color(), alpha=0.15)
        for k, (method, g) in enumerate(final[~final.method.isin(LEARNERS)].groupby("method", sort=True)):
            ax.axhline(g[metric].mean(), ls=("--", ":", "-.")[k % 3], color="grey", lw=1,
                       label=f"{method} (test seeds)")
        ax.set_xlabel("training episode")
        ax.set_ylabel(label)
    axes[0].set_title("validation seeds, noise-free; band: range over seeds", fontsize=10)
    axes[1].set_title("lower is better", fontsize=10)
    handles, labels = axes[0].get_legend_handles_labels()
    fig.legend(handles, labels, loc="lower center", ncol=3, fontsize=8, bbox_to_anchor=(0.5, -0.02))
    fig.tight_layout(rect=(0, 0.12, 1, 1))
    return _save(fig, out, "budget_curves")[0]


def _ci(row: pd.Series, metric: str) -> str:
    lo, hi = row[f"{metric}_lo"], row[f"{metric}_hi"]
    spread = f" [{lo:.3f}, {hi:.3f}]" if np.isfinite(lo) else ""
    return f"{row[metric]:.3f}{spread}"


def render(cfg: PipelineConfig, stab: pd.DataFrame, summary: pd.DataFrame, test: pd.DataFrame,
           behaviour: pd.DataFrame, timing: RunTime, episodes: int, final: pd.DataFrame | None = None,
           runs: StudyRuns | None = None) -> str:
    learners = [m for m in cfg.methods if m in LEARNERS]
    who = ("Every MADDPG-family learner" if set(learners) == set(LEARNERS)
           else f"Of the MADDPG-family learners, {', '.join(learners)} only (the config's methods),")
    lines = [f"# Budget study: `{cfg.name}`", "",
             f"{who} on the default scenario, {len(cfg.train_seeds)} training seeds "
             f"({', '.join(map(str, cfg.train_seeds))}), {episodes} training episodes each (the same for every "
             f"learner). Periodic noise-free evaluation every {cfg.learner.get('eval_interval', 10)} episodes on "
             f"{cfg.learner.get('eval_episodes', 2)} **validation** seeds; the final policy and the best policy on "
             f"those validation evaluations are then scored on {cfg.eval_episodes} **test** seeds, used for no "
             "choice (runner.evaluate: validation seeds from 2,000,000, test seeds from 1,000,000).", ""]
    if cfg.learner.get("policy_average"):
        lines += [f"Every evaluated policy is the moving average of the actor's weights (`policy_average: "
                  f"{cfg.learner['policy_average']}` per update), not the actor that acts in training.", ""]
    lines += provenance_lines(runs) if runs is not None else []
    if timing.job_s:
        lines += [f"Measured{' on the runs of this machine' if runs is not None and runs.carried else ''}: "
                  f"{timing.describe()} (analysis.walltime).", ""]
    lines += ["## Does each learner keep what it learned? (validation seeds)", "",
              f"Bar: the mean over seeds of the last evaluation's f1 is at least {STABILITY_BAR:.2f} of the mean "
              "over seeds of each seed's best evaluation.", "",
              "| method | seeds | mean best f1 | mean last f1 | last / best | bar |", "|---|---|---|---|---|---|"]
    for _, r in summary.iterrows():
        lines.append(f"| {r.method} | {r.seeds} | {r.best_f1:.3f} | {r.last_f1:.3f} | {r.ratio:.3f} | "
                     f"{'holds' if r.holds else 'fails'} |")
    lines += ["", "Per seed:", "", "| method | seed | best f1 (episode) | last f1 (episode) | last / best |",
              "|---|---|---|---|---|"]
    for _, r in stab.iterrows():
        lines.append(f"| {r.method} | {r.seed} | {r.best_f1:.3f} ({r.best_episode}) | {r.last_f1:.3f} "
                     f"({r.last_episode}) | {r.last_over_best:.3f} |")
    drift = drift_summary(stab, final)
    spread = "episode_sd" in drift
    lines += ["", f"Drift or fluctuation? Means over seeds of the evaluations in the last {LATE_EPISODES} episodes"
              f" (late), in the {LATE_EPISODES} before them (before), and the standard deviation between the late"
              " evaluations of one seed (late sd): a late plateau below the one before is a drift; a plateau at the"
              " level before it but below the best is the best evaluation standing out of evaluations that scatter."
              + (" Episode sd: the final policy's f1 standard deviation over its test episodes (mean over seeds);"
                 f" a mean of {cfg.learner.get('eval_episodes', 2)} such episodes varies by about episode sd /"
                 f" sqrt({cfg.learner.get('eval_episodes', 2)}) when only the episodes vary." if spread else ""),
              "", "| method | mean best f1 | late f1 | before f1 | late / before | late / best | late sd |"
              + (" episode sd |" if spread else ""), "|---|---|---|---|---|---|---|" + ("---|" if spread else "")]
    for _, r in drift.iterrows():
        lines.append(f"| {r.method} | {r.best_f1:.3f} | {r.late_f1:.3f} | {r.before_f1:.3f} | "
                     f"{r.late_over_before:.3f} | {r.late_over_best:.3f} | {r.late_sd:.3f} |"
                     + ((f" {r.episode_sd:.3f} |" if np.isfinite(r.episode_sd) else " - |") if spread else ""))
    lines += ["", "## Final and best-on-validation policies on the test seeds", "",
              "Mean and bootstrap 95% interval over training seeds (heuristics: over evaluation episodes).", "",
              "| method | policy | " + " | ".join(TEST_METRICS.values()) + " | n |",
              "|---|---|" + "---|" * len(TEST_METRICS) + "---|"]
    for _, r in test.iterrows():
        lines.append(f"| {r.method} | {r.policy} | " + " | ".join(_ci(r, m) for m in TEST_METRICS)
                     + f" | {r.n} {r.unit} |")
    mower = test[test.method == "lawnmower"]
    per = test[(test.method == "per_cmaddpg") & (test.policy == "final")]
    if len(mower) and len(per):
        m, p = mower.iloc[0], per.iloc[0]
        f1_ok, f2_ok = p.exploration_rate >= m.exploration_rate, p.uncertainty <= m.uncertainty
        lines += ["", f"PER-CMADDPG's final policy against the lawnmower on the test seeds: f1 "
                      f"{p.exploration_rate:.3f} {'>=' if f1_ok else '<'} {m.exploration_rate:.3f}, f2 "
                      f"{p.uncertainty:.2f} {'<=' if f2_ok else '>'} {m.uncertainty:.2f}: the bar "
                      f"{'holds' if f1_ok and f2_ok else 'fails'}."]
    lines += ["", f"## Beyond f1: the critic's values and the actions (last {LATE_EPISODES} episodes)", "",
              "Q: the critics' mean Q(s, a) over each episode's first half; collected: the discounted return "
              "those same steps collected; Q - collected > 0 is overestimation. Saturation: training actions "
              "within 10% of the turn limit. Worst AUV's coverage and turns at the limit: the last periodic "
              "evaluation (validation seeds).", "",
              "| method | seed | Q | collected | Q - collected | saturation | worst AUV's coverage | "
              "turns at the limit |", "|---|---|---|---|---|---|---|---|"]
    for _, r in behaviour.iterrows():
        lines.append(f"| {r.method} | {r.seed} | {r.q:.2f} | {r.collected:.2f} | {r.q_bias:+.2f} | "
                     f"{r.saturation:.3f} | {r.worst_coverage:.3f} | {r.turns_at_limit:.3f} |")
    lines += ["", "![evaluated curves](budget_curves.png)", "",
              "Files: `budget_stability.csv` (per learner and seed), `budget_test.csv` (test-seed table), "
              "`budget_behaviour.csv` (the critic and the actions), `budget_curves.csv.gz` (every run's curve, "
              "one row per training episode: `studies/budget/compare_rows.py --retrace` compares a rerun with it), "
              f"`{EPISODES_FILE}` (every test episode), `{CONFIG_FILE}` (the settings) and `{PROVENANCE_FILE}` "
              "(each run's commit and CPU kind): with them a later "
              "session carries these runs into the row's report (`--carry`).", ""]
    return "\n".join(lines)


def _runs_text(runs: list[tuple[str, int]]) -> str:
    by_method: dict[str, list[int]] = {}
    for method, seed in runs:
        by_method.setdefault(method, []).append(seed)
    return "; ".join(f"{m} seed{'s' if len(s) > 1 else ''} {', '.join(map(str, s))}" for m, s in by_method.items())


def provenance_lines(runs: StudyRuns) -> list[str]:
    """Which of the row's runs the report holds, and where each came from."""
    lines = []
    if runs.missing:
        found = len(runs.expected) - len(runs.missing)
        lines += [f"**Partial report**: {found} of the config's {len(runs.expected)} runs (training runs and "
                  f"heuristics' evaluations); not yet run: {_runs_text(runs.missing)}. Every table and the bar "
                  "are over the runs present.", ""]
    for folder, carried in runs.carried.items():
        seconds = runs.carried_job_s.get(folder, 0.0)
        spent = f" ({seconds / 3600:.2f} h of training job time, their curves' wall_s)" if seconds else ""
        lines += [f"Carried from the committed report `{folder}` (trained in an earlier session with this row's "
                  f"settings; their result files are not on this machine): {_runs_text(carried)}{spent}.", ""]
    kinds: dict[str, list[tuple[str, int]]] = {}
    for record in runs.provenance:
        kind = cpu_kind(record) or "not recorded (a report from before runs' provenance was kept)"
        kinds.setdefault(kind, []).append((record["method"], int(record["seed"])))
    if len(kinds) > 1:
        lines += ["The runs were computed on more than one CPU kind; a rerun retraces a run bit for bit only on the "
                  "kind that computed it (float kernels differ), the same method and settings otherwise: "
                  + "; ".join(f"{kind}: {_runs_text(r)}" for kind, r in kinds.items()) + ".", ""]
    elif kinds and next(iter(runs.provenance))["cpu_model"]:
        lines += [f"Computed on {next(iter(kinds))}.", ""]
    if runs.untested:
        lines += [f"Carried without test episodes (their report predates `{EPISODES_FILE}`): "
                  f"{_runs_text(runs.untested)}. Their curves count in the validation tables; the test-seed table "
                  "holds the runs whose test episodes were kept (its n column).", ""]
    return lines


def _options(parser) -> None:
    parser.add_argument("--carry", action="append", type=Path, default=[], metavar="REPORT",
                        help="a committed budget report of this row: runs absent from --results are taken from it "
                             "(repeatable; the first report holding a run gives it)")
    parser.add_argument("--partial", action="store_true",
                        help="write the report over the runs found, naming those found nowhere, instead of failing")


def main() -> None:
    args, cfg = report_arguments(__doc__.splitlines()[0], _options)
    raw_config = args.config.read_text()
    runs = load_runs(cfg, yaml.safe_load(raw_config), args.results, args.carry, args.partial)
    curves, final = runs.curves, runs.final
    stab = stability_table(curves)
    summary = stability_summary(stab)
    test = test_table(final, runs.best)
    write_table(args.reports / "budget_stability.csv", stab)
    write_table(args.reports / "budget_test.csv", test)
    curves_figure(curves, final, args.reports)
    write_table(args.reports / CURVES_FILE, committed_curves(curves))
    write_table(args.reports / EPISODES_FILE, runs.episodes())
    atomic_write_bytes(args.reports / CONFIG_FILE, raw_config.encode())
    write_table(args.reports / PROVENANCE_FILE, pd.DataFrame(runs.provenance, columns=["method", "seed", *PROVENANCE]))
    episodes = int(curves[curves.scenario == "default"].episode.max()) + 1
    behaviour = behaviour_table(curves)
    write_table(args.reports / "budget_behaviour.csv", behaviour)
    text = render(cfg, stab, summary, test, behaviour, run_time(args.results), episodes, final, runs)
    atomic_write_bytes(args.reports / "budget.md", text.encode())
    print(text)


if __name__ == "__main__":
    main()
