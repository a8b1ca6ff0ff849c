"""``reports/<name>/``: tables, figures and ``report.md`` from the aggregated results."""

from __future__ import annotations

import argparse
import json
from collections.abc import Callable
from pathlib import Path

import numpy as np
import pandas as pd

from analysis import ablation, against_reference, cost, export, figures, grid, rliable_stats, stats, tables
from analysis.paper_numbers import PAPER_CONVERGENCE, PAPER_LITERAL
from analysis.trend_signs import trend_lines
from analysis.walltime import run_time
import fieldspec
from algorithms.config import LearnerConfig
from baselines.heuristics import HEURISTICS
from runner.methods import BUILTIN, PAPER_METHOD
from benchmark.config import EnvConfig
from benchmark.metrics import METRIC_NAMES, PER_AUV_FIGURES
from runner.files import atomic_write_bytes, write_table
from runner.pipeline_config import SENSITIVITY_KEYS, SWEEP_KEYS, PipelineConfig, learner_configs, load
from runner.provenance import git_commit, provenance

PAPER_BUDGET = {"episodes": 1000, "warmup_episodes": 100, "max_cycles": 500, "batch_size": 256,
                "buffer_capacity": 500_000, "update_every": 1}


def aggregate_statistics(episodes: pd.DataFrame, cfg: PipelineConfig, out: Path) -> list[str]:
    """rliable's aggregates over scenarios, probabilities of improvement among learners, and
    performance profiles (analysis.rliable_stats); the report's lines about them."""
    grid = [s for s in cfg.scenarios() if s in set(episodes.scenario)]  # no sensitivity points
    untrained = set(HEURISTICS) | set(cfg.plugin_policies())  # runs: evaluation episodes
    tasks = {m: [s for s in grid if ((episodes.method == m) & (episodes.scenario == s)).any()]
             for m in [*cfg.methods, *cfg.plugin_specs()] if m in set(episodes.method)}
    tasks = {m: t for m, t in tasks.items() if t}
    metrics = {"exploration_rate": False, "uncertainty": True}
    # methods are compared only over the same task set: the scenarios every method ran, and
    # separately the whole grid for the methods that ran all of it
    common = [s for s in grid if all(s in t for t in tasks.values())]
    panels = {f"every method, over the {len(common)} scenario(s) all of them ran ({', '.join(common)})":
              {m: common for m in tasks}}
    full = {m: t for m, t in tasks.items() if len(t) == len(grid)}
    if len(grid) > len(common) and len(full) > 1:
        panels[f"the methods that ran every scenario of the grid ({len(grid)})"] = full
    frames = []
    for title, panel in panels.items():
        frames.append(rliable_stats.aggregate_table(episodes, panel, metrics).assign(panel=title))
    agg = pd.concat(frames, ignore_index=True)
    write_table(out / "aggregate_iqm.csv", agg)
    learners = [m for m in tasks if m not in untrained]
    lines = ["## Aggregates over scenarios (rliable)", "",
             "Interquartile mean (IQM) and mean of each method's runs over a set of scenarios (tasks), with 95%"
             " stratified bootstrap CIs (runs resampled within each scenario), after Agarwal et al. (2021). Each"
             " table compares methods over one and the same task set, named above it. A learner's runs are its"
             " training seeds (each seed's evaluation mean); a heuristic's or plug-in's, its evaluation episodes:"
             " the two units are never pooled, so read the two groups apart. Full table: `aggregate_iqm.csv`.", ""]
    for title, g in agg.groupby("panel", sort=False):
        view = g.assign(**{"IQM [95% CI]": [f"{r.iqm:.3f} [{r.iqm_low:.3f}, {r.iqm_high:.3f}]"
                                            for r in g.itertuples()]})
        table = view.pivot(index=["unit", "method", "runs", "tasks"], columns="metric", values="IQM [95% CI]")
        lines += [f"### {title[0].upper()}{title[1:]}", "",
                  table.sort_index(level=["unit", "method"], ascending=[False, True]).reset_index()
                  .rename(columns={"exploration_rate": "f1 exploration", "uncertainty": "f2 uncertainty"})
                  .to_markdown(index=False), ""]
    few = [m for m in learners if agg[(agg.method == m)].runs.max() < rliable_stats.FEW_SEEDS]
    if few:
        lines += [f"**Few seeds:** {', '.join(few)} ran fewer than {rliable_stats.FEW_SEEDS} training seeds: with"
                  " so few runs a bootstrap CI is little more than the range of the seeds and a probability of"
                  " improvement takes only a handful of values: the intervals here carry no weight.", ""]
    reference = PAPER_METHOD if PAPER_METHOD in learners else (learners[0] if learners else None)
    if reference and len(learners) > 1:
        poi = rliable_stats.improvement_table(episodes, reference, [m for m in learners if m != reference], "default",
                                           metrics)
        write_table(out / "probability_of_improvement.csv", poi)
        poi = poi.assign(value=[f"{r.p_improvement:.2f} [{r.ci_low:.2f}, {r.ci_high:.2f}]" for r in poi.itertuples()])
        lines += [f"### Probability that {reference} improves on each learner (default scenario)", "",
                  f"P(a training seed of {reference} scores better than one of the other learner), ties half, lower"
                  " uncertainty better (rliable's estimator), with a 95% stratified bootstrap CI over seeds."
                  " Learners only: heuristics have no training seeds to compare with.", "",
                  poi.pivot(index="other", columns="metric", values="value").to_markdown(), ""]
    taus = np.linspace(0.0, 1.0, 101)
    groups = {"learners (runs: training seeds)": [m for m in tasks if m not in untrained],
              "heuristics and plug-ins (runs: evaluation episodes)": [m for m in tasks if m in untrained]}
    profiles = {title: {m: rliable_stats.performance_profile(
        rliable_stats.score_matrix(episodes, m, "exploration_rate", tasks[m]), taus) for m in ms}
        for title, ms in groups.items()}
    figures.performance_profiles(profiles, taus, "exploration_rate", out)
    lines += ["### Performance profiles (f1)", "", "![performance profiles](performance_profiles.png)", "",
              "The fraction of a method's runs, over every scenario it ran, whose f1 exceeds each threshold; a"
              " curve above another dominates it. Learners and heuristics in separate panels, as their runs are"
              " different units.", ""]
    return lines


def what_f1_f2_reward(summary: pd.DataFrame) -> list[str]:
    """A plain sentence on what the paper's objectives rank first, computed from the table."""
    rows = summary[(summary.scenario == "default")].set_index(["metric", "method"])["mean"]
    if "exploration_rate" not in rows.index.get_level_values(0):
        return []
    f1, f2 = rows["exploration_rate"], rows["uncertainty"]
    found = rows["targets_detected"] if "targets_detected" in rows.index.get_level_values(0) else None
    text = (f"What f1 and f2 reward: the highest f1 here is {f1.idxmax()}'s ({f1.max():.3f}) and the lowest f2"
            f" {f2.idxmin()}'s ({f2.min():.1f})")
    if found is not None and found.max() > 0:
        text += f"; the most targets found, {found.idxmax()}'s ({found.max():.1f})"
    text += "."
    for name in (n for n, m in BUILTIN.items() if not m.searches and n in f1.index and len(f1) > 1):
        r1 = int((f1 > f1[name]).sum()) + 1
        r2 = int((f2 < f2[name]).sum()) + 1
        text += (f" The {BUILTIN[name].summary} ({name}), which does not search, ranks {r1} of {len(f1)}"
                 f" in f1 and {r2} of {len(f2)} in f2.")
    return [text]


def sweep_seed_lines(episodes: pd.DataFrame, cfg: PipelineConfig) -> list[str]:
    """How many training seeds stand behind each learner's sweep rows, counted in the results:
    sweep_seeds can leave the points off the centre with fewer than the centre's."""
    swept = [k for k, s in cfg.scenarios().items() if s["sweep"] in SWEEP_KEYS]
    lines = []
    for method, g in episodes[~episodes.method.isin(HEURISTICS) & (episodes.seed.notna())].groupby("method"):
        counts = g.groupby("scenario").seed.nunique()
        off = counts.reindex([k for k in swept if k in counts.index])
        if off.empty or counts.get("default", 0) <= 1:
            continue
        low, centre = int(off.min()), int(counts.get("default", 0))
        if low == centre and low >= rliable_stats.FEW_SEEDS:
            continue
        text = (f"{method}: {centre} training seeds at each sweep's centre (the default scenario), "
                + (f"{low} at its other points" if low == off.max() else f"{low}-{int(off.max())} at its other points"))
        if low == 1:
            text += "; with one seed those rows' intervals are over its test episodes, not training seeds, and carry no claim"
        elif low < rliable_stats.FEW_SEEDS:
            text += f"; with {low} seeds those rows' intervals carry no weight (below {rliable_stats.FEW_SEEDS})"
        lines.append(text + ".")
    return lines


def budget_lines(cfg: PipelineConfig) -> list[str]:
    """The budget table: the paper's beside this run's, a row flagged where they differ;
    PS-PPO's episodes where it ran (the paper has no PPO)."""
    env = EnvConfig.from_mapping(cfg.scenario)
    defaults = LearnerConfig()
    ours_cfg = cfg.learner_keys()
    lines = ["| setting | paper | every scenario | against the paper |", "|---|---|---|---|"]
    for key, paper in PAPER_BUDGET.items():
        ours = env.max_cycles if key == "max_cycles" else ours_cfg.get(key, getattr(defaults, key))
        lines.append(f"| {key} | {paper} | {ours} | {'same' if ours == paper else '**differs**'} |")
    blocks = {"learner": cfg.learner_keys(), "ppo": cfg.ppo}
    for name, entry in cfg.method_registry().items():
        if entry.kind == "sb3":  # a learner of its own budget
            lines.append(f"| {name} episodes | (not in the paper) | {entry.budget_episodes(blocks)} | |")
        elif entry.kind == "plugin":  # the learners' environment steps
            lines.append(f"| {name} environment steps | (not in the paper) | "
                         f"{entry.budget_episodes(blocks) * env.max_cycles} | |")
    return lines


def model_difference_lines(cfg: PipelineConfig) -> list[str]:
    """Every key of this run's model that differs from the paper's literal one (PAPER_LITERAL)."""
    env = fieldspec.to_dict(EnvConfig.from_mapping(cfg.scenario))
    learner = fieldspec.to_dict(learner_configs(cfg.learner_keys())[0])
    values = {**{f"env.{k}": v for k, v in env.items()}, **{f"learner.{k}": v for k, v in learner.items()}}
    rows = [f"| `{key}` | {values[key]} | {paper} ({meaning}) |" for key, (paper, meaning) in PAPER_LITERAL.items()
            if key in values and values[key] != paper]
    if not rows:
        return []
    return ["Where this run's model differs from the paper's text, beside the budget (each choice and its reason"
            " in docs/model.md):", "", "| key | this run | the paper |", "|---|---|---|", *rows, ""]


def paper_cost_lines(curves: pd.DataFrame, cfg: PipelineConfig, benchmarks: Path,
                     machine: cost.MachineKind | None = None) -> list[str]:
    """The cost of ``config/paper.yaml``, projected from this run's measured times, and from
    the quiet benchmark of the run's kind of CPU (``cost.benchmark_record``)."""
    paper_path = Path(__file__).resolve().parents[1] / "config" / "paper.yaml"
    if not paper_path.exists():
        return []
    paper = load(paper_path)
    lines = []
    found = cost.benchmark_record(machine)
    if found is not None:
        record_path, record = found
        quiet, quiet_total, quiet_runs = cost.quiet_projection(record, paper)
        if not quiet.empty:
            measured = cost.record_machine(record)
            per_n = quiet.groupby("n_agents").core_hours_per_run.first()
            lines += ["## What the paper's budget costs (config/paper.yaml)", "",
                      ("From the learner benchmark of the kind of machine this run's jobs ran on"
                       if cost.same_kind(record, machine) else "From the learner benchmark of the project's first"
                       " machine (none of this run's kind of CPU is committed)")
                      + f", `perf/records/{record_path.name}` (`{record.get('script')} --record`,"
                      f" {record.get('date', '?')}, on"
                      f" {measured.describe() if measured else '?'},"
                      f" {record.get('threads')} thread; {record.get('conditions', 'conditions not recorded')}):"
                      " a full training step of"
                      f" {record.get('method')} at batch {record.get('batch_size')}, one update per step, takes "
                      + ", ".join(f"{record['agents'][str(n)]['batched_ms_per_step']:.0f} ms at {n} AUVs"
                                  for n in per_n.index)
                      + f"; one run of the paper's {paper.learner.get('episodes')} episodes then costs "
                      + ", ".join(f"{h:.1f} core-hours at {n} AUVs" for n, h in per_n.items())
                      + f". The paper grid's {quiet_runs} MADDPG-family runs: about **{quiet_total:,.0f}"
                      " core-hours** of training (PS-PPO and evaluations beside). The projection from this run's"
                      " own, contended jobs follows.", ""]
    measured, total, runs, left_out = cost.paper_projection(curves, cfg, paper, benchmarks)
    if measured.empty:
        return lines
    table = measured.assign(env_ms_per_step=measured.get("env_s_per_step", pd.Series(dtype=float)) * 1e3,
                            update_ms=measured.get("update_s", pd.Series(dtype=float)) * 1e3)
    table = table[[c for c in ("method", "scenario", "env_ms_per_step", "update_ms", "batch_size",
                               "s_per_episode", "paper_core_hours_per_run") if c in table]]
    return lines + ["### Projected from this run's own jobs (contended: two jobs per 2 cores)", "",
            "Measured here at one torch thread: a warm-up episode's time per step is the env's cost, a learning"
            " episode's extra time per update the update's cost at this run's batch; the paper's run is"
            f" {paper.learner.get('episodes')} episodes with an update every"
            f" {paper.learner.get('update_every')} step(s) at batch {paper.learner.get('batch_size')}, its update"
            " cost taken as proportional to the batch (an upper bound). Every other learned method (s_per_episode) from"
            " its jobs' benchmark files, at its own budget's episodes.",
            "", table.round(3).to_markdown(index=False), "",
            *paper_total_lines(paper, runs, total, left_out)]


def paper_total_lines(paper: PipelineConfig, runs: int, total: float, left_out: int) -> list[str]:
    """The paper grid's projected training cost, or why this run cannot project it."""
    if not runs:
        return [f"This run trained no MADDPG-family learner, so the paper grid's {left_out} training runs are not"
                " projected from it (the learner benchmark above is).", ""]
    return [f"The whole paper grid trains {runs + left_out} runs ({len(paper.train_seeds)} seeds, every learner on"
            f" every sweep and sensitivity scenario): about **{total:,.0f} core-hours** of training for the {runs}"
            " projected here, plus the evaluations"
            + (f"; {left_out} runs of methods this run did not measure are left out" if left_out else "")
            + ". Pairs this run did not train take their method's default-scenario cost, scaled as PER-CMADDPG's"
            " cost scales to that scenario.", ""]


def code_line(results: Path) -> str:
    """The commits the run's jobs ran at (their provenance files), and this report's when it
    differs: a study trained in a worktree at a fixed commit and analysed later says both."""
    ran = sorted({json.loads(p.read_text()).get("git_commit", "unknown") for p in results.rglob("provenance.json")})
    here = git_commit()
    if not ran or ran == [here]:
        return f"git commit `{here}`"
    return (f"trained and evaluated at git commit {', '.join(f'`{c}`' for c in ran)}; this report rendered at"
            f" `{here}`")


def report_arguments(description: str, extra: Callable[[argparse.ArgumentParser], None] | None = None
                     ) -> tuple[argparse.Namespace, PipelineConfig]:
    """The command line every report step shares: the resolved config, the run's results
    folder and the report folder (created); ``extra`` adds a step's own options."""
    parser = argparse.ArgumentParser(description=description)
    parser.add_argument("--config", required=True, type=Path)
    parser.add_argument("--results", required=True, type=Path)
    parser.add_argument("--reports", required=True, type=Path)
    if extra is not None:
        extra(parser)
    args = parser.parse_args()
    args.reports.mkdir(parents=True, exist_ok=True)
    return args, load(args.config)


def results_info(results: Path) -> dict:
    """The env version and CPU kind most of a results folder's jobs recorded, and its commit."""
    from collections import Counter

    from analysis.cost import run_machine

    versions = Counter()
    for path in results.rglob("provenance.json"):
        try:
            versions[json.loads(path.read_text()).get("env_version", "unrecorded")] += 1
        except (OSError, ValueError):
            continue
    machine = run_machine(results)
    return {"env_version": versions.most_common(1)[0][0] if versions else "unrecorded",
            "env_versions": sorted(versions), "cpu_kind": machine.describe() if machine else "unrecorded",
            "git_commit": code_line(results)}


def what_was_run_lines(cfg: PipelineConfig, info: dict, results: Path) -> list[str]:
    """The title (env version, CPU kind) and what was run: methods, scenarios, seeds, code, time."""
    timing = run_time(results)
    prov = provenance(json.loads(json.dumps(cfg.__dict__, default=list)), None, cfg.threads)
    md = [f"# Multi-AUV cooperative search benchmark: `{cfg.name}` ({info['env_version']})", "",
          f"Env version **{info['env_version']}**; CPU kind of the runs: **{info['cpu_kind']}**.", ""]
    md += ["## What was run", "",
           f"- methods: {', '.join(cfg.methods)}"
           + ("; plug-ins: " + ", ".join(f"{m.name} ({m.summary})" for m in cfg.method_registry().values()
                                         if m.kind in ("plugin", "policy")) if cfg.plugins else "")
           + ("; ablation variants: " + ", ".join(f"{k} ({v['method']})" for k, v in cfg.variants().items())
              if cfg.ablations else ""),
           f"- scenarios: {', '.join(cfg.all_scenarios())} (one factor at a time around the default,"
           " as the paper's Tables 3-5)",
           f"- training seeds: {list(cfg.train_seeds)}"
           + (f" on the default scenario, {list(cfg.sweep_seeds)} on every other (sweep_seeds: each sweep's centre"
              f" keeps its {len(cfg.train_seeds)})" if cfg.sweep_seeds and set(cfg.sweep_seeds) != set(cfg.train_seeds)
              else "")
           + f"; evaluation: {cfg.eval_episodes} episodes on fixed seeds"
           " shared by every method (heuristics have no training seed: their runs are the evaluation episodes)",
           f"- {code_line(results)}; python {prov['versions']['python']}, torch {prov['versions']['torch']},"
           f" pettingzoo {prov['versions']['pettingzoo']}, stable-baselines3 {prov['versions']['stable-baselines3']};"
           f" {cfg.threads} torch thread(s) per job",
           f"- time: {timing.describe()}", ""]
    return md


def headline_lines(headline: pd.DataFrame, summary: pd.DataFrame, cfg: PipelineConfig) -> list[str]:
    """The default scenario at a glance: every method's ground truth, f1-f3 and return."""
    if headline.empty:
        return []
    return ["## The default scenario at a glance", "",
            "Ground truth first: distinct targets found (a target counts once its cell reaches xi in some"
            " AUV's map), recall, the step of the first detection, cells wrongly at xi, the share of cells"
            " ever inside a footprint, and the least-travelled AUV's own coverage (a fleet can hide AUVs"
            " circling on the spot behind a good f1); then the paper's f1-f3 and the team return. Mean"
            " [95% bootstrap CI]; column n gives the unit of a CI: learners over training seeds (each seed's"
            " evaluation mean), heuristics over evaluation episodes. The two units are not pooled"
            + (f"; with {len(cfg.train_seeds)} training seeds a learner's CI carries no weight." if
               len(cfg.train_seeds) < rliable_stats.FEW_SEEDS else f"; {len(cfg.train_seeds)} training seeds.")
            + (" Test seeds: every number here is scored on evaluation episodes whose seeds no training,"
               " periodic evaluation or choice used." if cfg.evaluate_on == "test" else
               " **Validation seeds** (evaluate_on: validation): a tuning study's numbers, scored on the seeds"
               " that choices are made on; no held-out result."), "",
            headline.to_markdown(index=False), "", *what_f1_f2_reward(summary), ""]


def budget_section_lines(cfg: PipelineConfig, curves: pd.DataFrame, results: Path) -> list[str]:
    """Budget and model against the paper's, and what the paper's budget would cost here."""
    if not (set(cfg.methods) & set(cfg.trained()) or cfg.variants() or cfg.learned_plugins()):
        # heuristics (and untrained plug-ins) only: no budget, no learner settings
        return ["## Budget and model against the paper's", "", "No method here is trained: the report compares "
                "untrained policies on the task, so there is no training budget to set beside the paper's.", "",
                *model_difference_lines(cfg)]
    md = ["## Budget and model against the paper's", "", *budget_lines(cfg), "", *model_difference_lines(cfg)]
    learner_eps = cfg.learner.get("episodes", LearnerConfig().episodes)
    blocks = {"learner": cfg.learner_keys(), "ppo": cfg.ppo}
    others = [f"{name} {entry.budget_episodes(blocks)} episodes"
              + (", the same environment steps" if entry.budget_episodes(blocks) == learner_eps else "")
              for name, entry in cfg.method_registry().items() if entry.kind == "sb3"]
    if learner_eps < PAPER_BUDGET["episodes"]:
        md += [f"The learners here trained for **{learner_eps} episodes on every scenario instead of the paper's"
               f" {PAPER_BUDGET['episodes']}**" + (f" ({'; '.join(others)})" if others else "")
               + ": their numbers show what this budget buys, not what the paper's budget would."
               " `config/paper.yaml` runs the paper's budget.", ""]
    return md + paper_cost_lines(curves, cfg, results / "benchmarks", cost.run_machine(results))


def sweep_table_lines(written: dict[str, pd.DataFrame], episodes: pd.DataFrame, cfg: PipelineConfig) -> list[str]:
    """Tables 3-5 regenerated, each beside the paper's PER-CMADDPG row."""
    md = ["## Tables 3-5 regenerated", "",
          "Mean with a 95% percentile-bootstrap confidence interval over runs (column n says how many and"
          " which unit). f1-f3 are the paper's objectives on the fleet map (f3 counts cells at TPM >= xi);"
          " the columns marked (truth) use ground truth the paper does not report. The paper's PER-CMADDPG row"
          " stands beside ours.", "", *sweep_seed_lines(episodes, cfg), ""]
    for name, table in written.items():
        md += [f"### {name}", "", table.to_markdown(index=False), ""]
    return md + ["Interquartile means and every other metric per method and scenario: `summary.csv`.", ""]


def figure5_lines(conv: pd.DataFrame, out: Path) -> list[str]:
    """Figure 5 and its convergence table, or why a config of heuristics has none."""
    if conv.empty and not (out / "fig5_training_curves.png").exists():
        return ["## Figure 5: training curves", "", "No learned method in this config (heuristics and evaluation "
                "plug-ins only): there are no training curves, convergence episodes or learner statistics.", ""]
    md = ["## Figure 5: training curves", "", "![fig5](fig5_training_curves.png)", "",
          "Left: the noise-free evaluated exploration rate f1 at the periodic evaluations during training"
          " (`eval_interval`; the first point is the untrained actor at the end of the warm-up), mean and 95%"
          " CI over training seeds. Right: the training team return (with exploration noise), smoothed by a"
          " trailing moving average where the run is long enough. Convergence is judged on the evaluated"
          f" curves of every seed: a seed has converged at its first evaluation after which every evaluation"
          f" lies within {figures.CONVERGENCE_TOLERANCE} (f1) of its final level (the mean of its last"
          f" {figures.CONVERGENCE_FINAL} evaluations), with at least {figures.CONVERGENCE_AFTER} evaluations in"
          " that stretch; a method has converged when every seed has (dotted lines, at the latest seed's"
          " episode), else the table says it has not converged within its budget (the paper's episodes"
          " beside, at its own budget).", ""]
    return md + ([conv.to_markdown(index=False), ""] if not conv.empty else [])


def sweep_figure_lines(out: Path, has_sensitivity: bool) -> list[str]:
    """Figures 6-8 and the sensitivity figure, where they were drawn."""
    md = ["## Figures 6-8: metrics against fleet size, speed and sonar radius", ""]
    for name in figures.FIGURE_NAMES.values():
        if (out / f"{name}.png").exists():
            md += [f"![{name}]({name}.png)", ""]
    if has_sensitivity:
        md += ["## Sensitivity to the values the paper leaves open", "", "![sensitivity](sensitivity.png)", ""]
    return md


def closing_lines(cfg: PipelineConfig, series: pd.DataFrame, out: Path,
                  refused: dict[str, str] | None = None) -> list[str]:
    """One seeded episode per method (the GIFs), and the report's files (the marl-eval sets as
    written, and any set left out with the checks it failed)."""
    md = []
    gifs = sorted((out / "gifs").glob("*.gif"))
    if gifs:
        md += ["## One seeded episode per method (default scenario)", "",
               " ".join(f"![{g.stem}](gifs/{g.name})" for g in gifs), ""]
    final_steps = series.groupby(["method", "scenario"]).step.max()
    return md + ["## Files", "", "- `summary.csv`: every metric, mean, CI, IQM, n", "- `table*.{md,csv,tex}`",
                 "- `convergence.csv`, `aggregate_iqm.csv`, `probability_of_improvement.csv` (learners)",
                 "- `marl_eval.json`: every evaluation in marl-eval's raw-data format (as BenchMARL writes it): a"
                 " learner's runs are its seeds, with its periodic evaluations as steps; it mixes units (a"
                 " heuristic's one run beside a learner's seeds), so marl-eval compares the sets beside it:",
                 *[f"  - `{f.name}`: {', '.join(sorted(json.loads(f.read_text())[export.ENV_NAME]['default']))}"
                   if "default" in json.loads(f.read_text())[export.ENV_NAME] else f"  - `{f.name}`"
                   for f in sorted(out.glob("marl_eval_*.json"))],
                 *[f"  - not written: `marl_eval_{name}.json`, which fails marl-eval's check of {why}"
                   for name, why in (refused or {}).items()],
                 f"- per-step metric series (mean over runs) in `results/{cfg.name}/aggregate/series_mean.csv`"
                 f" ({len(final_steps)} method x scenario pairs)", ""]


def main() -> None:
    args, cfg = report_arguments(__doc__.splitlines()[0])
    out = args.reports
    episodes = pd.read_csv(args.results / "aggregate" / "episodes.csv")
    curves = pd.read_csv(args.results / "aggregate" / "curves.csv")
    series = pd.read_csv(args.results / "aggregate" / "series_mean.csv")
    base = EnvConfig.from_mapping(cfg.scenario)
    centres = {k: getattr(base, k) for k in SWEEP_KEYS}

    # with the per-AUV figures of each episode (EpisodeMetrics.per_auv)
    summary = stats.summarise(episodes, METRIC_NAMES + ("team_return",) + PER_AUV_FIGURES)
    write_table(out / "summary.csv", summary)
    info = results_info(args.results)
    caption = (f"Env version `{info['env_version']}`; CPU kind of the runs: {info['cpu_kind']}."
               f" A table of `report.md` (config `{cfg.name}`), mean [95% CI].")
    written = tables.write_sweep_tables(summary, centres, out, caption)
    f1_default = summary[(summary.scenario == "default") & (summary.metric == "exploration_rate")]
    levels = dict(zip(f1_default.method, f1_default["mean"]))
    conv = figures.figure5(curves, out, PAPER_CONVERGENCE, {m: v for m, v in levels.items() if m in HEURISTICS})
    write_table(out / "convergence.csv", conv)
    figures.sweep_figures(summary, centres, out)
    has_sensitivity = figures.sensitivity_figure(summary, out, {k: getattr(base, k) for k in SENSITIVITY_KEYS})
    stat_lines = aggregate_statistics(episodes, cfg, out)
    ablations = ablation.ablation_table(episodes, cfg.variants())
    if cfg.ablations:
        write_table(out / "ablations.csv", ablations)
    steps = {k: EnvConfig.from_mapping(v["env"]).max_cycles for k, v in cfg.all_scenarios().items()}
    refused = export.write_marl_eval_json(out / "marl_eval.json", episodes, curves, steps)
    atomic_write_bytes(out / against_reference.RUN_INFO, (json.dumps(info, indent=1, sort_keys=True) + "\n").encode())
    headline = tables.headline_table(summary)
    if not headline.empty:
        atomic_write_bytes(out / "headline.md", tables.table_page(headline, caption))

    md = [*what_was_run_lines(cfg, info, args.results), *headline_lines(headline, summary, cfg),
          *budget_section_lines(cfg, curves, args.results), *sweep_table_lines(written, episodes, cfg),
          *trend_lines(summary, tuple(m for m in cfg.method_registry() if m in cfg.sweep_learners), centres),
          *figure5_lines(conv, out), *sweep_figure_lines(out, has_sensitivity), *stat_lines,
          *grid.grid_lines(summary, cfg, out), *ablation.ablation_lines(ablations, cfg.evaluate_on),
          *against_reference.reference_lines(summary, cfg.name, out, info=info), *closing_lines(cfg, series, out, refused)]
    atomic_write_bytes(out / "report.md", "\n".join(md).encode())
    print(f"wrote {out / 'report.md'}")


if __name__ == "__main__":
    main()
