"""The pipeline's configs, schema, dry runs and aggregation."""

from __future__ import annotations

import json
import os
import subprocess
import sys
from pathlib import Path

import numpy as np
import pandas as pd
import pytest
import yaml
from snakemake.utils import validate

from analysis.aggregate import ResultError, aggregate
from analysis.result_columns import EPISODE_COLUMNS, SERIES_COLUMNS
from analysis.stats import bootstrap_ci
from runner import manifest
from runner.pipeline_config import SCHEMA_PATH, PipelineConfig, schema_text

from baselines.heuristics import HEURISTICS as HEURISTIC_METHODS

ROOT = Path(__file__).resolve().parents[1]
# every config as a user runs it: a study's row is an overlay given after its base
BUDGET = "studies/budget/budget.yaml"
OVERLAYS = [(BUDGET, f"studies/budget/{row}.yaml") for row in
            ("budget_lr", "budget_avg", "budget_lr_avg", "budget_lr_slowavg")]
OVERLAYS += [("studies/headline/config.yaml", "studies/headline/paper_text.yaml")]
CONFIGS = [("config/config.yaml",), ("config/tiny.yaml",), ("config/paper.yaml",), (BUDGET,),
           ("studies/budget_fit/budget_fit.yaml",), ("studies/ablations/ablations.yaml",),
           ("studies/headline/config.yaml",), *OVERLAYS]


def _merged(paths):
    """The configs as Snakemake merges them (nested dicts key by key, lists replace), without
    config/config.yaml below: each shipped file restates what it must not inherit."""
    from runner.pipeline_config import merge_configs

    return merge_configs(*(yaml.safe_load((ROOT / path).read_text()) for path in paths))


def test_committed_schema_matches_the_python_configs():
    assert SCHEMA_PATH.read_text() == schema_text(), "run: python -m runner.pipeline_config --write-schema"


@pytest.mark.parametrize("paths", CONFIGS)
def test_shipped_configs_are_valid_in_both_validators(paths):
    values = _merged(paths)
    # as the Snakefile validates: set_default=True would write every schema default into the
    # nested dicts it shares with `values` (a learner block of 25 episodes would gain the
    # default warm-up of 100)
    validate(dict(values), str(SCHEMA_PATH), set_default=False)
    PipelineConfig.from_mapping(values)


BAD = [
    ({"methodz": ["greedy"]}, "methodz"),
    ({"methods": ["greedy", "qmix"]}, "qmix"),
    ({"eval_episodes": -1}, "eval_episodes"),
    ({"train_seeds": []}, "train_seeds"),
    ({"sweeps": {"n_agents": []}}, "n_agents"),
    ({"eval_episodes": "ten"}, "eval_episodes"),
    ({"learner": {"gama": 0.9}}, "gama"),
    ({"scenario": {"sonar_radius": -3}}, "sonar_radius"),
]


@pytest.mark.parametrize("change, field", BAD)
def test_bad_configs_fail_in_both_validators_naming_the_field(change, field):
    values = {**yaml.safe_load((ROOT / "config/tiny.yaml").read_text()), **change}
    with pytest.raises(Exception, match=field):
        validate(dict(values), str(SCHEMA_PATH))
    with pytest.raises(ValueError, match=field):
        PipelineConfig.from_mapping(values)


def _snakemake(*args, cwd=ROOT, full=True):
    """Snakemake on the repository; ``full``: every job's rule and command printed (the tests read
    them), not the workflow profile's compact console."""
    extra = ["--workflow-profile", "none"] if full else []
    return subprocess.run([sys.executable, "-m", "snakemake", *extra, *args], cwd=cwd, capture_output=True,
                          text=True, timeout=300)


def test_the_console_of_a_run_is_compact():
    """The workflow profile (profiles/default) drops each job's input list: no 20 KB lines."""
    res = _snakemake("-n", "--forceall", "--cores", "2", full=False)
    assert res.returncode == 0, res.stderr[-2000:]
    longest = max(len(line) for line in (res.stdout + res.stderr).splitlines())
    assert longest < 1000, longest
    assert "localrule aggregate" not in res.stdout + res.stderr


@pytest.mark.parametrize("paths", CONFIGS)
def test_dry_run_with_each_config(paths):
    res = _snakemake("-n", "--forceall", "--cores", "2", "--configfile", *paths)
    assert res.returncode == 0, res.stderr[-2000:]
    assert "report" in res.stdout


@pytest.mark.parametrize("base, overlay", OVERLAYS)
def test_a_studys_overlay_alone_is_refused_naming_its_base(base, overlay):
    """An overlay run alone would merge over config/config.yaml and run the default pipeline with
    a key or two changed; it is refused before any job, naming the study whose base it needs."""
    res = _snakemake("-n", "--cores", "2", "--configfile", overlay)
    assert res.returncode != 0
    study = base.split("/")[1]
    assert f"overlay on the base config of studies/{study}/" in res.stdout + res.stderr


def test_dry_run_with_the_slurm_profile():
    res = _snakemake("-n", "--forceall", "--profile", "profiles/slurm", "--configfile", "config/paper.yaml")
    assert res.returncode == 0, (res.stdout + res.stderr)[-2000:]
    assert "train_maddpg_family" in res.stdout


def test_a_bad_config_stops_the_run_before_any_job(tmp_path):
    bad = tmp_path / "bad.yaml"
    bad.write_text(yaml.safe_dump({**yaml.safe_load((ROOT / "config/tiny.yaml").read_text()), "eval_episodes": 0}))
    res = _snakemake("-n", "--cores", "1", "--configfile", str(bad))
    assert res.returncode != 0
    assert "eval_episodes" in res.stdout + res.stderr
    assert "rule train" not in res.stdout


# -- aggregation -----------------------------------------------------------------------------

MINI = {"name": "mini", "methods": ["greedy", "maddpg"], "train_seeds": [0, 1], "eval_episodes": 2,
        "sweeps": {"n_agents": [3, 6]}, "learner": {"episodes": 2, "warmup_episodes": 1}}


def _write_results(root: Path, cfg: PipelineConfig, skip=None, truncate=None):
    for job in cfg.jobs():
        folder = root / "eval" / f"method~{job['method']}" / f"scenario~{job['scenario']}" / f"seed~{job['seed']}"
        folder.mkdir(parents=True, exist_ok=True)
        rows = pd.DataFrame([{c: 0.0 for c in EPISODE_COLUMNS} | {**job, "episode": k, "steps": 40}
                             for k in range(cfg.eval_episodes)])
        if (job["method"], job["scenario"], job["seed"]) == skip:
            continue
        if (job["method"], job["scenario"], job["seed"]) == truncate:
            rows = rows.iloc[:1]
        rows.to_csv(folder / "episodes.csv", index=False)
        series = pd.DataFrame([{c: 0.0 for c in SERIES_COLUMNS} | {**job, "episode": 0, "step": s}
                               for s in range(3)])
        series.to_csv(folder / "series.csv.gz", index=False)
        if job["method"] == "maddpg":
            tf = root / "train" / "method~maddpg" / f"scenario~{job['scenario']}" / f"seed~{job['seed']}"
            tf.mkdir(parents=True, exist_ok=True)
            pd.DataFrame({"method": "maddpg", "seed": job["seed"], "episode": [0, 1],
                          "team_return": [1.0, 2.0]}).to_csv(tf / "curve.csv", index=False)


def test_aggregate_has_one_row_per_method_scenario_seed_episode(tmp_path):
    cfg = PipelineConfig.from_mapping(MINI)
    _write_results(tmp_path, cfg)
    episodes, series, curves = aggregate(cfg, tmp_path)
    # 2 scenarios x (greedy 1 seed + maddpg 2 seeds) x 2 episodes
    assert len(episodes) == 2 * 3 * 2
    assert not episodes.duplicated(["method", "scenario", "seed", "episode"]).any()
    assert set(episodes.sweep) == {"default", "n_agents"} and len(curves) == 2 * 2 * 2


@pytest.mark.parametrize("kind", ["missing", "truncated", "schema"])
def test_aggregate_refuses_bad_result_files_naming_them(tmp_path, kind):
    cfg = PipelineConfig.from_mapping(MINI)
    job = ("maddpg", "n_agents-3", 1)
    _write_results(tmp_path, cfg, skip=job if kind == "missing" else None,
                   truncate=job if kind == "truncated" else None)
    target = tmp_path / "eval/method~maddpg/scenario~n_agents-3/seed~1/episodes.csv"
    if kind == "schema":
        pd.read_csv(target).drop(columns=["uncertainty"]).to_csv(target, index=False)
    with pytest.raises(ResultError, match="scenario~n_agents-3/seed~1"):
        aggregate(cfg, tmp_path)


def test_bootstrap_uses_the_actual_number_of_runs():
    lo, hi = bootstrap_ci(np.array([1.0, 2.0, 3.0]))
    assert 1.0 <= lo < 2.0 < hi <= 3.0
    assert all(np.isnan(bootstrap_ci(np.array([1.0]))))


def test_rliable_estimators_and_the_stratified_bootstrap():
    from analysis.rliable_stats import stratified_bootstrap
    from rliable import metrics as rly

    x, y = np.array([[2.0], [3.0]]), np.array([[1.0]])
    assert rly.probability_of_improvement(x, y) == 1.0
    assert rly.probability_of_improvement(y, y) == 0.5
    scores = np.arange(8.0).reshape(4, 2)  # 4 runs x 2 tasks
    lo, hi = stratified_bootstrap(rly.aggregate_mean, scores)
    assert scores.min() <= lo <= rly.aggregate_mean(scores) <= hi <= scores.max()
    assert stratified_bootstrap(rly.aggregate_mean, scores) == (lo, hi)  # seeded: deterministic


def test_an_aggregate_pairs_a_learners_seeds_that_every_scenario_has():
    """With sweep_seeds the centre holds seeds the other points lack: the matrix keeps the
    common ones (by seed, not by position)."""
    from analysis.rliable_stats import score_matrix

    rows = [{"method": "m", "scenario": "default", "seed": s, "episode": 0, "f": float(s)} for s in range(5)]
    rows += [{"method": "m", "scenario": "far", "seed": s, "episode": 0, "f": 10.0 + s} for s in (1, 3)]
    matrix = score_matrix(pd.DataFrame(rows), "m", "f", ["default", "far"])
    assert matrix.tolist() == [[1.0, 11.0], [3.0, 13.0]]

def test_tables_and_figures_are_byte_identical_across_writes(tmp_path):
    import time

    import matplotlib.pyplot as plt

    from analysis.figures import _save
    from runner.files import write_table

    df = pd.DataFrame({"a": [1, 2], "b": [0.5, 0.25]})
    write_table(tmp_path / "x.csv.gz", df)
    first = (tmp_path / "x.csv.gz").read_bytes()
    time.sleep(1.1)  # time stamps have one-second resolution
    write_table(tmp_path / "x.csv.gz", df)
    assert (tmp_path / "x.csv.gz").read_bytes() == first
    pdfs = []
    for k in range(2):
        fig, ax = plt.subplots()
        ax.plot([0, 1], [1, 0])
        _save(fig, tmp_path / str(k), "f")
        pdfs.append((tmp_path / str(k) / "f.pdf").read_bytes())
        time.sleep(1.1 * (k == 0))
    assert pdfs[0] == pdfs[1]


def test_figure5_is_byte_identical_across_renders(tmp_path):
    """Its bands are seaborn's bootstrap CIs: unseeded, each render drew other bands."""
    from analysis.figures import figure5

    rng = np.random.default_rng(0)
    curves = pd.DataFrame([{"method": m, "scenario": "default", "seed": s, "episode": e,
                            "team_return": rng.normal(), "eval_exploration_rate": rng.uniform() if e % 5 == 4 else np.nan}
                           for m in ("maddpg", "cmaddpg") for s in range(5) for e in range(20)])
    for k in range(2):
        figure5(curves, tmp_path / str(k), {}, {"random": 0.4})
    assert (tmp_path / "0" / "fig5_training_curves.png").read_bytes() == \
        (tmp_path / "1" / "fig5_training_curves.png").read_bytes()


def test_marl_eval_export_has_marl_evals_layout():
    import pandas as pd

    from analysis.export import marl_eval_json

    episodes = pd.DataFrame({"scenario": "default", "method": ["maddpg"] * 4 + ["greedy"] * 2,
                             "seed": [0, 0, 1, 1, 0, 0], "episode": [0, 1, 0, 1, 0, 1],
                             "team_return": [1.0, 2.0, 3.0, 4.0, 5.0, 6.0], "exploration_rate": 0.5,
                             "uncertainty": 40.0, "detected_cells": 1.0, "targets_detected": 2.0})
    curves = pd.DataFrame({"scenario": "default", "method": "maddpg", "seed": [0, 0, 1, 1], "episode": [0, 1, 0, 1],
                           "eval_team_return": [np.nan, 7.0, np.nan, 8.0], "eval_exploration_rate": 0.4,
                           "eval_uncertainty": 50.0, "eval_detected_cells": 0.0, "eval_targets_detected": 1.0})
    data = marl_eval_json(episodes, curves, {"default": 500})
    runs = data["auv_search"]["default"]["maddpg"]
    assert sorted(runs) == ["run_0", "run_1"]
    assert runs["run_1"]["absolute_metrics"]["return"] == [3.0, 4.0]
    assert runs["run_0"]["step_0"] == {"step_count": 1000, "return": [7.0], "exploration_rate": [0.4],
                                       "uncertainty": [50.0], "detected_cells": [0.0], "targets_detected": [1.0]}
    # a heuristic's one run holds its evaluation as a single step at no training, which
    # marl-eval's plot_single_task needs (a run without step_0 raised KeyError there)
    greedy = data["auv_search"]["default"]["greedy"]
    assert list(greedy) == ["run_0"] and sorted(greedy["run_0"]) == ["absolute_metrics", "step_0"]
    assert greedy["run_0"]["step_0"]["step_count"] == 0 and greedy["run_0"]["step_0"]["return"] == [5.0, 6.0]


def test_a_sweep_learner_block_is_refused():
    """The key that once gave the sweeps a budget of their own no longer exists."""
    with pytest.raises(ValueError, match="sweep_learner"):
        PipelineConfig.from_mapping({"sweep_learner": {"episodes": 25}})


def test_sweep_seeds_train_the_sweep_points_on_fewer_seeds_and_the_centre_on_all():
    cfg = PipelineConfig.from_mapping(yaml.safe_load((ROOT / "config/config.yaml").read_text()))
    jobs = pd.DataFrame(cfg.jobs())
    seeds = jobs.groupby(["method", "scenario"]).seed.apply(lambda s: tuple(sorted(s)))
    assert seeds["per_cmaddpg", "default"] == tuple(cfg.train_seeds) == (0, 1, 2, 3, 4)
    for scenario in cfg.scenarios():
        if scenario != "default":
            assert seeds["per_cmaddpg", scenario] == tuple(cfg.sweep_seeds) == (0,)
            assert seeds["lawnmower", scenario] == (0,)  # a heuristic's runs are its evaluation episodes
    assert PipelineConfig.from_mapping({"train_seeds": [0, 1]}).seeds_for("n_agents-3") == (0, 1)  # empty: all


@pytest.mark.parametrize("config, needle", [
    ({"train_seeds": [0, 1], "sweep_seeds": [0, 7]}, r"sweep_seeds: \[7\] not among train_seeds"),
    ({"train_seeds": [0, 1, 2], "sweep_seeds": [0], "batch_seeds": True}, "sweep_seeds: batch_seeds"),
])
def test_sweep_seeds_outside_train_seeds_or_with_batch_seeds_are_refused(config, needle):
    with pytest.raises(ValueError, match=needle):
        PipelineConfig.from_mapping(config)


def test_validation_and_test_seeds_are_disjoint_ranges():
    from runner.evaluate import SEED_RANGE, evaluation_seeds, validation_seeds
    from runner.loop import episode_seed

    test, validation = set(evaluation_seeds(SEED_RANGE)), set(validation_seeds(SEED_RANGE))
    assert not test & validation
    training = {episode_seed(s, e) for s in range(5) for e in range(1000)}
    assert not training & (test | validation)


@pytest.mark.parametrize("config, needle", [
    ({"name": "../../escaped"}, "name"), ({"name": ".."}, "name"), ({"train_seeds": [0, 0]}, "train_seeds"),
    ({"methods": ["greedy", "greedy"]}, "methods"), ({"sweeps": {"n_agents": [3, 3]}}, "n_agents"),
    ({"sweep_seeds": [0, 0]}, "sweep_seeds"),
])
def test_names_and_repeated_entries_are_refused_by_both_validators(config, needle):
    with pytest.raises(ValueError, match=needle):
        PipelineConfig.from_mapping(config)
    with pytest.raises(Exception):
        validate(dict(config), str(SCHEMA_PATH), set_default=False)


ABLATED = {"learner": {"episodes": 3, "warmup_episodes": 1},
           "ablations": [{"name": "no_pose", "method": "per_cmaddpg", "env": {"obs_pose": False}},
                         {"name": "state_critic", "method": "per_cmaddpg", "learner": {"critic_reads_obs": False}}]}


def test_ablation_variants_resolve_to_jobs_of_their_own_with_only_their_keys_changed():
    cfg = PipelineConfig.from_mapping({**ABLATED, "train_seeds": [0, 1]})
    jobs = pd.DataFrame(cfg.jobs())
    for name in ("no_pose", "state_critic"):
        mine = jobs[jobs.method == name]
        assert set(mine.scenario) == {"default"} and sorted(mine.seed) == [0, 1]
        assert cfg.base_method(name) == "per_cmaddpg"
    base = cfg.learner_keys("per_cmaddpg")
    assert cfg.learner_keys("state_critic") == {**base, "critic_reads_obs": False}
    assert cfg.learner_keys("no_pose") == base and cfg.variant_env("no_pose") == {"obs_pose": False}
    kinds = {k: v["changes"] for k, v in cfg.variants().items()}
    assert kinds == {"no_pose": "observation", "state_critic": "method"}


@pytest.mark.parametrize("variant, needle", [
    ({"name": "x", "method": "per_cmaddpg", "learner": {"tauu": 0.1}}, "tauu"),
    ({"name": "x", "method": "per_cmaddpg", "env": {"n_agentz": 3}}, "n_agentz"),
    ({"name": "x", "method": "greedy", "learner": {"tau": 0.1}}, "method"),
    ({"name": "maddpg", "method": "per_cmaddpg", "learner": {"tau": 0.1}}, "name"),
    ({"name": "x", "method": "per_cmaddpg"}, "changes nothing"),
    ({"name": "x", "method": "per_cmaddpg", "learner": {"tau": 0.1}, "extra": 1}, "extra"),
])
def test_bad_ablations_are_refused_by_name(variant, needle):
    with pytest.raises(ValueError, match=needle):
        PipelineConfig.from_mapping({"ablations": [variant]})
    with pytest.raises(Exception):
        validate({"ablations": [variant]}, str(SCHEMA_PATH), set_default=False)


def test_the_paired_difference_on_known_numbers():
    from analysis.ablation import ablation_table, paired_difference

    v = pd.Series({0: 0.9, 1: 0.7, 2: 0.8})
    b = pd.Series({0: 0.8, 1: 0.6, 2: 0.8, 3: 0.5})  # seed 3 has no pair
    mean, lo, hi, pairs = paired_difference(v, b)
    assert pairs == 3 and mean == pytest.approx(0.2 / 3) and lo <= mean <= hi and lo >= 0.0 and hi <= 0.1 + 1e-12
    rows = []
    for method, values in (("per_cmaddpg", b.iloc[:3]), ("no_pose", v)):
        for seed, x in values.items():
            rows.append({"method": method, "scenario": "default", "seed": seed, "episode": 0,
                         "exploration_rate": x, "uncertainty": 50.0 - 10 * x, "targets_detected": 3.0})
    table = ablation_table(pd.DataFrame(rows), PipelineConfig.from_mapping(ABLATED).variants())
    f1 = table[table.metric == "exploration_rate"].iloc[0]
    assert f1.difference == pytest.approx(0.2 / 3) and f1.p_improvement == pytest.approx((5 + 0.5 * 2) / 9)
    assert set(table.variant) == {"no_pose"}  # state_critic has no rows here: skipped, not invented
    assert table.paper_text.all()  # obs_pose=False is the paper's observation: labelled so, not a change of method
    from analysis.ablation import PAPER_TEXT_LABEL, ablation_lines, back_to_the_paper

    assert PAPER_TEXT_LABEL in "\n".join(ablation_lines(table))
    assert back_to_the_paper({"learner.critic_reads_obs": False, "env.obs_pose": False})
    assert not back_to_the_paper({"learner.policy_reg": 0.001})  # the paper has none: 0.001 is ours too
    assert not back_to_the_paper({"learner.critic_reads_obs": False, "learner.tau": 0.05}) and not back_to_the_paper({})


def test_a_learner_is_converged_only_when_every_seed_has_settled():
    from analysis.figures import seed_convergence

    def curves(*per_seed):
        return pd.DataFrame([{"seed": s, "episode": 10 * k + 4, "eval_exploration_rate": v}
                             for s, values in enumerate(per_seed) for k, v in enumerate(values)])

    settled = [0.3, 0.5, 0.70, 0.72, 0.71, 0.70, 0.72]
    late = [0.3, 0.4, 0.5, 0.6, 0.70, 0.72, 0.71]
    rising = [0.3, 0.4, 0.5, 0.6, 0.7, 0.8, 0.9]
    assert seed_convergence(curves(settled, settled)) == (25, "converged by episode 25 (every seed)")
    assert seed_convergence(curves(settled, late))[0] == 45  # the latest seed decides
    episode, verdict = seed_convergence(curves(settled, rising))  # one seed still rises at its last point
    assert episode is None and verdict == "not converged within 65 episodes"


def test_a_factorial_grid_resolves_to_every_combination_sharing_existing_scenarios():
    cfg = PipelineConfig.from_mapping({**ABLATED, "sweeps": {"n_agents": [3, 6]}, "sweep_learners": ["per_cmaddpg"],
                                       "grid": {"n_agents": [3, 6], "sonar_radius": [100.0, 200.0]}})
    assert cfg.grid_cells() == [{"n_agents": 3, "sonar_radius": 100.0}, {"n_agents": 3, "sonar_radius": 200.0},
                                {"n_agents": 6, "sonar_radius": 100.0}, {"n_agents": 6, "sonar_radius": 200.0}]
    # (3, 200) is the fleet sweep's point and (6, 200) the default scenario: their runs are shared
    assert cfg.grid_scenario_ids() == ["grid-n_agents-3+sonar_radius-100", "n_agents-3",
                                       "grid-n_agents-6+sonar_radius-100", "default"]
    jobs = pd.DataFrame(cfg.jobs())
    own = jobs[jobs.scenario.str.startswith("grid-")]
    assert set(own.method) == {"per_cmaddpg", *HEURISTIC_METHODS}  # the heuristics and sweep_learners
    assert not jobs.duplicated().any()
    for bad, needle in [({"n_agents": [3, 6]}, "two keys"), ({"n_agents": [3], "sonar_radius": [100.0, 200.0]},
                                                            "two values"), ({"n_agentz": [1, 2], "eta": [0.9, 0.95]},
                                                                            "n_agentz")]:
        with pytest.raises(ValueError, match=needle):
            PipelineConfig.from_mapping({"learner": ABLATED["learner"], "grid": bad})


def _export_inputs(sweep_seeds=None):
    """A report's episodes and curves; with ``sweep_seeds``, the default config's layout: the
    sweep point trains fewer seeds than the default scenario."""
    rows, curves = [], []
    for method, seeds in (("per_cmaddpg", (0, 1)), ("maddpg", (0, 1)), ("ps_ppo", (0, 1)), ("lawnmower", (0,)),
                          ("hill", (0, 1))):  # hill: a learned plug-in validated on its own schedule
        if sweep_seeds is not None and method not in ("lawnmower", "hill"):
            seeds = (0, 1, 2, 3, 4)
        scenarios = ("default", "n_agents-3") if method in ("per_cmaddpg", "lawnmower") else ("default",)
        for scenario in scenarios:
            for seed in (sweep_seeds if sweep_seeds is not None and scenario != "default" and method != "lawnmower"
                         else seeds):
                for k in range(3):
                    rows.append({"method": method, "scenario": scenario, "seed": seed, "episode": k,
                                 "team_return": 100.0 + k, "exploration_rate": 0.5 + 0.01 * k + 0.1 * seed,
                                 "uncertainty": 50.0 - k, "detected_cells": 3.0, "targets_detected": 2.0})
                if method == "lawnmower":
                    continue
                for ep in range(4):
                    evaluated = ep in (0, 3) if method == "hill" else method != "ps_ppo" and ep % 2 == 1
                    curves.append({"method": method, "scenario": scenario, "seed": seed, "episode": ep,
                                   "team_return": 90.0 + ep, **{f"eval_{c}": (0.4 + 0.1 * ep if evaluated else np.nan)
                                                                for c in ("team_return", "exploration_rate",
                                                                          "uncertainty", "detected_cells",
                                                                          "targets_detected")}})
    return pd.DataFrame(rows), pd.DataFrame(curves)


@pytest.mark.parametrize("sweep_seeds", [None, (0, 1, 2)])
def test_each_marl_eval_export_is_a_set_marl_eval_can_compare(tmp_path, sweep_seeds):
    """What marl-eval's DiagnoseData checks: in each file every algorithm ran every task, with
    the same runs and the same number of steps, each step with a step_count; also in the
    default config's layout, 5 seeds on the default scenario and 3 on each sweep point."""
    import json

    from analysis.export import write_marl_eval_json

    episodes, curves = _export_inputs(sweep_seeds)
    write_marl_eval_json(tmp_path / "marl_eval.json", episodes, curves, {"default": 500, "n_agents-3": 500})
    files = sorted(tmp_path.glob("marl_eval_*.json"))
    assert [f.stem for f in files] == ["marl_eval_learned_final", "marl_eval_learners", "marl_eval_learners_grid",
                                       "marl_eval_learners_hill", "marl_eval_trained_final", "marl_eval_untrained"]
    final = json.loads((tmp_path / "marl_eval_learned_final.json").read_text())["auv_search"]["default"]
    assert {"hill", "maddpg", "per_cmaddpg", "ps_ppo"} <= set(final)  # a plug-in beside ours, whatever its schedule
    for f in files:
        data = json.loads(f.read_text())["auv_search"]
        algorithms = {task: sorted(algos) for task, algos in data.items()}
        assert len({tuple(a) for a in algorithms.values()}) == 1, (f.name, algorithms)
        shapes = {(len(runs), tuple(len(run) for run in runs.values()))
                  for algos in data.values() for runs in algos.values()}
        assert len(shapes) == 1, (f.name, shapes)
        for algos in data.values():
            for runs in algos.values():
                for run in runs.values():
                    assert all("step_count" in v for k, v in run.items() if k.startswith("step_")), f.name
    learners = json.loads((tmp_path / "marl_eval_learners.json").read_text())["auv_search"]["default"]
    assert [s["step_count"] for k, s in learners["maddpg"]["run_0"].items() if k != "absolute_metrics"] == [1000, 2000]
    grid = json.loads((tmp_path / "marl_eval_learners_grid.json").read_text())["auv_search"]
    expected = [f"run_{k}" for k in (sweep_seeds or (0, 1))]
    assert all(sorted(runs) == expected for algos in grid.values() for runs in algos.values())
    if sweep_seeds is not None:  # the default scenario's own set keeps all five seeds
        assert sorted(learners["maddpg"]) == [f"run_{k}" for k in range(5)]
    # a committed report's set files are recomputed from its marl_eval.json alone, the same
    from analysis.export import split_marl_eval

    again = split_marl_eval(json.loads((tmp_path / "marl_eval.json").read_text()))
    assert {f"marl_eval_{k}": v for k, v in again.items()} == {f.stem: json.loads(f.read_text()) for f in files}


@pytest.mark.skipif("AUV_MARL_EVAL_PYTHON" not in os.environ,
                    reason="set AUV_MARL_EVAL_PYTHON to a python with marl-eval (analysis/marl_eval_check.py)")
def test_marl_evals_own_pipeline_loads_and_plots_the_exports(tmp_path):
    import subprocess

    from analysis.export import write_marl_eval_json

    episodes, curves = _export_inputs()
    write_marl_eval_json(tmp_path / "marl_eval.json", episodes, curves, {"default": 500, "n_agents-3": 500})
    done = subprocess.run([os.environ["AUV_MARL_EVAL_PYTHON"], "-m", "analysis.marl_eval_check", str(tmp_path)],
                          capture_output=True, text=True, cwd=ROOT)
    assert done.returncode == 0, done.stderr[-2000:]
    assert done.stdout.count(": ok,") == 6, done.stdout


def test_a_tuning_config_evaluates_every_job_on_the_validation_seeds(tmp_path):
    """evaluate_on: validation puts every evaluation job on the validation seeds (a tuning
    study's choice never sees the test seeds); the default stays on the test seeds."""
    overlay = tmp_path / "tune.yaml"
    overlay.write_text(yaml.safe_dump({"name": "tune_check", "evaluate_on": "validation"}))
    runs = {}
    for label, extra in (("test", []), ("validation", [str(overlay)])):
        res = _snakemake("-n", "--forceall", "--printshellcmds", "--cores", "2",
                         "--configfile", "config/tiny.yaml", *extra)
        assert res.returncode == 0, res.stderr[-2000:]
        runs[label] = [line for line in res.stdout.splitlines() if "runner.cli evaluate" in line]
    for label, commands in runs.items():
        assert commands and all(f"--on {label} " in c for c in commands), commands[:2]
    with pytest.raises(ValueError, match="evaluate_best"):
        PipelineConfig.from_mapping({"evaluate_on": "validation", "evaluate_best": True})


def test_the_budget_studys_tables_on_known_curves():
    """studies/budget/report.py: best and last evaluation per seed, the bar on the means over seeds, and
    the critic against the collected returns over the run's last episodes."""
    from studies.budget.report import behaviour_table, drift_summary, stability_summary, stability_table

    rows = []
    for seed, evals in ((0, [0.5, 0.8, 0.76]), (1, [0.6, 0.7, 0.7])):
        for ep in range(6):
            evaluated = ep % 2 == 1
            rows.append({"method": "maddpg", "scenario": "default", "seed": seed, "episode": ep, "warmup": ep == 0,
                         "eval_exploration_rate": evals[ep // 2] if evaluated else np.nan,
                         "eval_auv_coverage_min": 0.1 if evaluated else np.nan,
                         "eval_turn_limit_share": 0.05 if evaluated else np.nan,
                         "q_episode": 10.0 + ep, "return_episode": 8.0, "q_bias": 2.0 + ep, "saturation": 0.2})
    curves = pd.DataFrame(rows)
    stab = stability_table(curves)
    assert stab[["best_f1", "best_episode", "last_f1", "last_episode"]].values.tolist() == [[0.8, 4, 0.76, 6],
                                                                                          [0.7, 4, 0.7, 6]]
    summary = stability_summary(stab).iloc[0]
    assert summary.ratio == pytest.approx(0.73 / 0.75) and summary.holds  # 0.973 of the best: above 0.95
    # evaluations at episodes 1, 3, 5: the last 2 episodes (4, 5) hold the last, the 2 before (2, 3) the middle
    late = stability_table(curves, late_episodes=2)
    assert late.late_f1.tolist() == [0.76, 0.7] and late.before_f1.tolist() == [0.8, 0.7]
    wide = stability_table(curves, late_episodes=4)  # episodes 2-5 hold two evaluations, 0-1 one
    assert wide.late_f1.tolist() == pytest.approx([0.78, 0.7]) and wide.before_f1.tolist() == [0.5, 0.6]
    assert wide.late_sd.tolist() == pytest.approx([np.std([0.8, 0.76], ddof=1), 0.0])
    drift = drift_summary(late).iloc[0]
    assert drift.late_over_before == pytest.approx(0.73 / 0.75) and drift.late_over_best == pytest.approx(0.73 / 0.75)
    final = pd.DataFrame({"method": ["maddpg"] * 4 + ["random"] * 2, "seed": [0, 0, 1, 1, 0, 0],
                          "exploration_rate": [0.6, 0.8, 0.7, 0.7, 0.1, 0.9]})
    spread = drift_summary(late, final).iloc[0]  # seed 0's episodes 0.6 and 0.8, seed 1's both 0.7
    assert spread.episode_sd == pytest.approx(np.std([0.6, 0.8], ddof=1) / 2)
    behaviour = behaviour_table(curves, late=2)  # episodes 4 and 5
    assert behaviour.q.tolist() == [14.5, 14.5] and behaviour.q_bias.tolist() == [6.5, 6.5]
    assert behaviour.worst_coverage.tolist() == [0.1, 0.1]


def test_the_report_counts_the_seeds_behind_each_sweep_row():
    from analysis.report import sweep_seed_lines

    cfg = PipelineConfig.from_mapping({"train_seeds": [0, 1, 2, 3, 4], "sweep_seeds": [0, 1, 2],
                                       "sweeps": {"n_agents": [3, 6]}})
    rows = [{"method": "per_cmaddpg", "scenario": "default", "seed": s} for s in range(5)]
    rows += [{"method": "per_cmaddpg", "scenario": "n_agents-3", "seed": s} for s in range(3)]
    rows += [{"method": "lawnmower", "scenario": sc, "seed": 0} for sc in ("default", "n_agents-3")]
    lines = sweep_seed_lines(pd.DataFrame(rows), cfg)
    assert lines == ["per_cmaddpg: 5 training seeds at each sweep's centre (the default scenario), 3 at its other "
                     "points; with 3 seeds those rows' intervals carry no weight (below 5)."]
    full = [r for r in rows if r["scenario"] == "default"] + [
        {"method": "per_cmaddpg", "scenario": "n_agents-3", "seed": s} for s in range(5)]
    assert sweep_seed_lines(pd.DataFrame(full), cfg) == []  # five everywhere: nothing to warn of
    one = [r for r in rows if r["scenario"] == "default" or r["seed"] == 0]  # the default config's layout
    assert sweep_seed_lines(pd.DataFrame(one), cfg) == [
        "per_cmaddpg: 5 training seeds at each sweep's centre (the default scenario), 1 at its other points; with "
        "one seed those rows' intervals are over its test episodes, not training seeds, and carry no claim."]


def test_the_report_says_how_the_run_differs_from_its_committed_reference(tmp_path):
    from analysis.against_reference import reference_lines

    def summary(means):
        return pd.DataFrame([{"method": m, "scenario": "default", "metric": "exploration_rate", "mean": v,
                              "ci_low": v - 0.05, "ci_high": v + 0.05, "n": 5} for m, v in means.items()])

    root = tmp_path / "reference"
    (root / "default").mkdir(parents=True)
    summary({"maddpg": 0.70, "random": 0.47, "lawnmower": 0.665}).to_csv(root / "default" / "summary.csv",
                                                                          index=False)
    info = {"env_version": "auv_search_v2", "cpu_kind": "AMD EPYC (AVX512)"}
    (root / "default" / "run_info.json").write_text(json.dumps(info))
    manifest.write(root / "default")  # a committed reference holds its hashes
    run = summary({"maddpg": 0.80, "random": 0.47, "lawnmower": 0.68})  # off by 0.10, identical, within 0.05
    lines = reference_lines(run, "default", tmp_path / "reports" / "default", root=root, info=info)
    text = "\n".join(lines)
    assert lines[0] == "## Against the committed reference"
    assert "The reference ran on" not in text  # the same kind: no note
    assert "**1/3 identical, 2/3 within the reference's 95% interval, 3/3 with overlapping intervals.**" in text
    outside = text.split("Outside the reference's interval:")[1]
    assert "maddpg" in outside and "lawnmower" not in outside and "random" not in outside
    # no reference of that name, or the report is the reference itself: no section
    assert reference_lines(run, "tiny", tmp_path / "reports" / "tiny", root=root) == []
    assert reference_lines(run, "default", root / "default", root=root) == []
    # another CPU kind is compared and said; another env version is not compared at all, loudly
    other_cpu = "\n".join(reference_lines(run, "default", tmp_path / "r", root=root,
                                          info={**info, "cpu_kind": "Intel Xeon (AVX512)"}))
    assert "ran on AMD EPYC (AVX512), this run on Intel Xeon (AVX512)" in other_cpu and "1/3 identical" in other_cpu
    v1 = reference_lines(run, "default", tmp_path / "r", root=root, info={**info, "env_version": "auv_search_v3"})
    assert "**Not compared" in "\n".join(v1) and "auv_search_v2" in "\n".join(v1) and "identical" not in "\n".join(v1)
    (root / "default" / "run_info.json").unlink()  # a report from before reports recorded their version
    manifest.write(root / "default")  # (hashed as it was committed)
    assert "auv_search_v1 (unrecorded)" in "\n".join(reference_lines(run, "default", tmp_path / "r", root=root,
                                                                     info=info))
    # an edited reference is refused in one line, not read as a rerun that does not reproduce
    summary({"maddpg": 0.99, "random": 0.47, "lawnmower": 0.665}).to_csv(root / "default" / "summary.csv", index=False)
    with pytest.raises(SystemExit) as refused:
        reference_lines(run, "default", tmp_path / "r", root=root, info=info)
    assert "\n" not in str(refused.value) and "summary.csv" in str(refused.value)


def test_a_report_of_untrained_methods_only_states_no_training_budget(tmp_path):
    from analysis.report import budget_section_lines

    cfg = PipelineConfig.from_mapping({"methods": ["lawnmower", "random"], "sweep_learners": [],
                                       "sensitivity": {"methods": [], "sweeps": []}})
    text = "\n".join(budget_section_lines(cfg, pd.DataFrame(), tmp_path))
    assert "No method here is trained" in text and "The learners here trained for" not in text


def test_the_reports_budget_table_flags_each_setting_that_differs_from_the_paper():
    from analysis.report import budget_lines

    cfg = PipelineConfig.from_mapping({"methods": ["per_cmaddpg", "random"],
                                       "learner": {"episodes": 40, "warmup_episodes": 5, "batch_size": 256}})
    lines = budget_lines(cfg)
    assert lines[:2] == ["| setting | paper | every scenario | against the paper |", "|---|---|---|---|"]
    assert "| episodes | 1000 | 40 | **differs** |" in lines and "| batch_size | 256 | 256 | same |" in lines
    assert all(line.count("|") == 5 for line in lines)  # every flag inside its row
    assert not any("ps_ppo" in line for line in lines)  # PS-PPO did not run
    with_ppo = budget_lines(PipelineConfig.from_mapping({"methods": ["ps_ppo"], "ppo": {"episodes": 40},
                                                         "learner": {"episodes": 40, "warmup_episodes": 5}}))
    assert with_ppo[-1] == "| ps_ppo episodes | (not in the paper) | 40 | |"


def test_the_report_names_the_commits_its_jobs_ran_at(tmp_path, monkeypatch):
    from analysis import report

    monkeypatch.setattr(report, "git_commit", lambda: "bbb")
    for k, commit in enumerate(("aaa", "aaa", "ccc")):
        (tmp_path / f"run{k}").mkdir()
        (tmp_path / f"run{k}" / "provenance.json").write_text(json.dumps({"git_commit": commit}))
    assert report.code_line(tmp_path) == "trained and evaluated at git commit `aaa`, `ccc`; this report rendered at `bbb`"
    monkeypatch.setattr(report, "git_commit", lambda: "aaa")
    for k in (1, 2):
        (tmp_path / f"run{k}" / "provenance.json").write_text(json.dumps({"git_commit": "aaa"}))
    assert report.code_line(tmp_path) == "git commit `aaa`"


def test_the_slurm_end_to_end_fault_config_is_a_valid_pipeline_config(tmp_path):
    """tools/slurm_e2e.py derives its fault config from config/tiny.yaml; a path tiny gained
    (its ablation of per_cmaddpg) once made that config invalid, and the live test waited ten
    minutes for a checkpoint that no job would write."""
    from tools import slurm_e2e

    (tmp_path / "config").mkdir()
    (tmp_path / "config" / "tiny.yaml").write_text((ROOT / "config/tiny.yaml").read_text())
    path = slurm_e2e.fault_config(tmp_path)
    res = _snakemake("-n", "--forceall", "--cores", "2", "--configfile", str(path))
    assert res.returncode == 0, res.stderr[-2000:]
    assert "train_maddpg_family" in res.stdout


def _compare_budget_rows():
    """studies/budget/compare_rows.py, the budget study's own script."""
    from studies.budget import compare_rows

    return compare_rows


def test_budget_rows_compare_on_the_committed_budget_report():
    """studies/budget/compare_rows.py on the committed study against itself: the bar as the
    report computes it, and no change per seed."""
    module = _compare_budget_rows()
    text = module.rows([ROOT / "studies/budget/historical_v1/budget"])
    stab = pd.read_csv(ROOT / "studies/budget/historical_v1/budget/budget_stability.csv")
    for method, s in stab.groupby("method"):
        line = next(row for row in text.splitlines() if row.startswith(f"| {method} |"))
        assert f"| {s.last_f1.mean() / s.best_f1.mean():.3f} |" in line


def test_budget_rows_compare_a_row_over_a_subset_of_the_learners(tmp_path):
    """A row that ran one learner stands beside the base row's line for it; the base row's
    other learners keep their lines."""
    module = _compare_budget_rows()
    base = ROOT / "studies/budget/historical_v1/budget"
    row = tmp_path / "budget_one"
    row.mkdir()
    for name in ("budget_stability.csv", "budget_test.csv"):
        frame = pd.read_csv(base / name)
        frame[frame.method == "per_cmaddpg"].to_csv(row / name, index=False)
    lines = module.rows([base, row]).splitlines()
    assert [r.split(" | ")[1] for r in lines if r.startswith("| per_cmaddpg |")] == ["budget", "budget_one"]
    assert [r.split(" | ")[1] for r in lines if r.startswith("| maddpg |")] == ["budget"]
    assert "| +0.000 +0.000 +0.000 |" in next(r for r in lines if "| budget_one |" in r)


def test_budget_rows_compute_the_decision_rules_figures_over_the_learners(tmp_path):
    """The mean over learners of each learner's last / best and its mean last f1, per row, as
    the rows' decision rules read them; a learner whose runs kept no test episodes shows none."""
    module = _compare_budget_rows()
    base = ROOT / "studies/budget/historical_v1/budget_lr"
    row = tmp_path / "budget_carried"
    row.mkdir()
    stab = pd.read_csv(base / "budget_stability.csv")
    stab[stab.seed < 2].to_csv(row / "budget_stability.csv", index=False)
    test = pd.read_csv(base / "budget_test.csv")
    test[test.method != "maddpg"].to_csv(row / "budget_test.csv", index=False)  # maddpg carried untested
    lines = module.rows([base, row]).splitlines()
    assert next(r for r in lines if r.startswith("| maddpg | budget_carried |")).endswith("| - | - |")
    per = stab.groupby("method").agg(best=("best_f1", "mean"), last=("last_f1", "mean"))
    assert (f"| budget_lr | cmaddpg, maddpg, per_cmaddpg, per_maddpg | 12 | {(per['last'] / per.best).mean():.3f} | "
            f"{per['last'].mean():.3f} |") in lines
    assert "| budget_lr | cmaddpg, maddpg, per_cmaddpg, per_maddpg | 12 | 0.919 | 0.760 |" in lines  # studies/budget/log-rows-4-5.md
    assert next(r for r in lines if r.startswith("| budget_carried |")).split(" | ")[2] == "8"


def test_budget_rows_from_curves_pair_a_rows_finished_runs_with_the_base_rows_seeds(tmp_path):
    module = _compare_budget_rows()

    def run(folder, seed, f1):  # evaluations every other episode, NaN between
        out = folder / "train" / "method~maddpg" / "scenario~default" / f"seed~{seed}"
        out.mkdir(parents=True)
        values = [v for x in f1 for v in (x, np.nan)]
        pd.DataFrame({"eval_exploration_rate": values}).to_csv(out / "curve.csv", index=False)

    base, row = tmp_path / "budget", tmp_path / "budget_lr"
    run(base, 0, [0.5, 0.8, 0.6])
    run(base, 1, [0.5, 0.7, 0.7])
    run(row, 0, [0.5, 0.8, 0.76])  # seed 1 of the row has not finished: no curve
    text = module.rows_from_curves(base, row)
    line = next(r for r in text.splitlines() if r.startswith("| maddpg |"))
    assert "| 1 (0) |" in line and "0: 0.800 / 0.760 (0.950)" in line and line.endswith("| 0.600 | 0.750 |")


def test_budget_rows_retrace_names_identical_runs_and_the_first_episode_that_differs(tmp_path):
    module = _compare_budget_rows()

    def run(folder, seed, returns, evaluations):
        out = folder / "train" / "method~maddpg" / "scenario~default" / f"seed~{seed}"
        out.mkdir(parents=True)
        pd.DataFrame({"method": "maddpg", "seed": seed, "episode": range(len(returns)), "team_return": returns,
                      "wall_s": np.random.default_rng(seed).random(len(returns)),
                      "eval_exploration_rate": evaluations}).to_csv(out / "curve.csv", index=False)

    base, row = tmp_path / "budget", tmp_path / "budget_avg"
    run(base, 0, [1.0, 2.0, 3.0], [np.nan, 0.5, 0.6])
    run(base, 1, [1.0, 2.0, 3.0], [np.nan, 0.5, 0.6])
    run(row, 0, [1.0, 2.0, 3.0], [np.nan, 0.7, 0.8])  # other evaluations (the average), the same learning
    run(row, 1, [1.0, 2.0, 3.5], [np.nan, 0.5, 0.6])
    lines = module.retrace(base, row).splitlines()
    assert lines[2] == "| maddpg | 0 | 3 | identical (2 columns) |"
    assert lines[3] == "| maddpg | 1 | 3 | differ from episode 2 (team_return) |"


def test_budget_rows_retrace_a_rerun_against_a_committed_report(tmp_path):
    """A committed report's budget_curves.csv.gz holds every run's curve at full precision: a
    rerun's curve.csv retraces it exactly, evaluations included, and a changed evaluation shows."""
    from studies.budget.report import CURVES_FILE, committed_curves
    from runner.files import write_table

    module = _compare_budget_rows()
    rng = np.random.default_rng(0)
    curves = pd.concat([pd.DataFrame({"method": method, "seed": seed, "episode": range(4), "warmup": [True] + [False] * 3,
                                      "team_return": rng.normal(size=4) * 1e3, "q_abs": [np.nan, *rng.random(3) / 7],
                                      "wall_s": rng.random(4), "eval_exploration_rate": [np.nan, 0.1 / 3, np.nan, 2 / 3]})
                        for method, seed in [("per_cmaddpg", 1), ("maddpg", 0)]])
    curves["scenario"] = "default"
    report = tmp_path / "reports" / "budget_lr_avg"
    write_table(report / CURVES_FILE, committed_curves(curves))
    committed = pd.read_csv(report / CURVES_FILE)
    assert committed[["method", "seed"]].drop_duplicates().values.tolist() == [["maddpg", 0], ["per_cmaddpg", 1]]
    rerun = tmp_path / "results" / "budget_lr_avg"
    run = curves[curves.method == "per_cmaddpg"].drop(columns="scenario")
    out = rerun / "train" / "method~per_cmaddpg" / "scenario~default" / "seed~1"
    out.mkdir(parents=True)
    run.assign(wall_s=run.wall_s + 5).to_csv(out / "curve.csv", index=False)  # another machine's clock
    lines = module.retrace(report, rerun, evaluations=True).splitlines()
    assert lines[2:] == ["| per_cmaddpg | 1 | 4 | identical (5 columns) |"]
    run.assign(eval_exploration_rate=[np.nan, 0.1 / 3, np.nan, 0.6]).to_csv(out / "curve.csv", index=False)
    assert module.retrace(report, rerun, evaluations=True).splitlines()[2] == (
        "| per_cmaddpg | 1 | 4 | differ from episode 3 (eval_exploration_rate) |")
    assert module.retrace(report, rerun).splitlines()[2] == "| per_cmaddpg | 1 | 4 | identical (4 columns) |"


def test_budget_rows_retrace_against_a_report_that_kept_only_its_behaviour_table(tmp_path):
    """The second row's report predates committed curves: the fourth row's runs (the same
    learning, another deployed policy) are checked against its behaviour table, exactly. Runs
    of the row recorded on another CPU kind than the second row's differ, and the line says whose
    kind is unknown; a base holding the row's own behaviour table is retraced by every run,
    and one changed number in it is found."""
    module = _compare_budget_rows()
    base, row = ROOT / "studies/budget/historical_v1/budget_lr", ROOT / "studies/budget/historical_v1/budget_lr_avg"
    kinds = pd.read_csv(row / "budget_provenance.csv", dtype=str, keep_default_na=False)
    unrecorded = set(kinds[kinds.cpu_model == ""][["method", "seed"]].itertuples(index=False, name=None))
    # only the two runs committed before provenance was kept, trained on the second row's machine
    assert unrecorded <= {("per_cmaddpg", "0"), ("per_cmaddpg", "1")}
    identical = ("| 50 | identical: q, collected, q_bias, saturation over the last 50 episodes "
                 "(the base keeps no curves) |")
    for r in module.retrace(base, row).splitlines()[2:]:
        if tuple(r.split(" | ")[:2]) in {(f"| {m}", s) for m, s in unrecorded}:
            assert r.endswith(identical)
        else:
            assert "| 50 | differ in " in r and r.endswith("; the base's CPU kind is not recorded |")
    own = tmp_path / "budget_lr"
    own.mkdir()
    for name in ("budget_behaviour.csv", "budget_stability.csv"):
        (own / name).write_bytes((row / name).read_bytes())
    lines = module.retrace(own, row).splitlines()[2:]
    assert len(lines) == len(module._runs(row)) >= 10 and all(r.endswith(identical) for r in lines)
    frame = pd.read_csv(own / "budget_behaviour.csv")
    frame.loc[(frame.method == "per_cmaddpg") & (frame.seed == 1), "saturation"] += 1e-12
    frame.to_csv(own / "budget_behaviour.csv", index=False)
    assert "| per_cmaddpg | 1 | 50 | differ in saturation: " in module.retrace(own, row)
    # each side's CPU kind, where its report keeps it: why two runs of one setting differ
    rerun = tmp_path / "budget_lr_avg"
    rerun.mkdir()
    (rerun / "budget_curves.csv.gz").write_bytes((row / "budget_curves.csv.gz").read_bytes())
    kinds = pd.DataFrame({"method": "per_cmaddpg", "seed": [0, 1], "git_commit": "abc", "cpu_model": "AMD EPYC",
                          "torch_cpu_capability": "AVX2", "numpy_simd": "X86_V3", "threads": 1})
    kinds.to_csv(rerun / "budget_provenance.csv", index=False)
    manifest.write(rerun)  # a report folder of the pipeline holds its hashes
    line = next(r for r in module.retrace(own, rerun).splitlines() if r.startswith("| per_cmaddpg | 1 |"))
    assert line.endswith("(the base keeps no curves); the base's CPU kind is not recorded |")
    kinds.assign(cpu_model="Intel Xeon", torch_cpu_capability="AVX512").to_csv(own / "budget_provenance.csv",
                                                                             index=False)
    manifest.write(own)
    line = next(r for r in module.retrace(own, rerun).splitlines() if r.startswith("| per_cmaddpg | 1 |"))
    assert line.endswith("; computed on AMD EPYC (AVX2), the base on Intel Xeon (AVX512): float kernels differ |")


def test_decay_correlates_ranks_the_committed_rows_runs():
    """studies/budget/decay_correlates.py on the two committed budget rows: one row per diagnostic,
    each correlation the rank correlation of the pooled runs."""
    from scipy.stats import spearmanr

    from studies.budget import decay_correlates as module

    runs = module.pooled_runs([ROOT / "studies/budget/historical_v1/budget", ROOT / "studies/budget/historical_v1/budget_lr"])
    assert len(runs) == 24 and runs.groupby("row").size().tolist() == [12, 12]
    text = module.correlations(runs)
    rho = spearmanr(runs.q_bias, runs.last_over_best)[0]
    assert f"| Q - collected (overestimation) | {rho:+.2f} (" in text


def test_a_config_of_heuristics_and_plug_ins_only_runs_to_a_report(tmp_path):
    """No learned method: no training curves, and the report says so instead of failing at Figure 5."""
    import shutil

    from benchmark.env import AUVSearchEnv

    name = "untrained_check"
    cfg = {"name": name, "methods": ["lawnmower", "random"], "train_seeds": [0], "sweep_seeds": [], "eval_episodes": 2,
           "gif": False, "scenario": {"max_cycles": 30}, "sweep_learners": [],
           "sweeps": {"n_agents": [6], "auv_speed": [2.0], "sonar_radius": [200.0]},
           "sensitivity": {"methods": [], "sweeps": []},
           "plugins": [{"name": "spiral", "policy": "tests/plugin_policy.py:SpiralPolicy"}]}
    path = tmp_path / "untrained.yaml"
    path.write_text(yaml.safe_dump(cfg))
    try:
        res = _snakemake("--cores", "2", "--configfile", str(path))
        assert res.returncode == 0, (res.stdout + res.stderr)[-3000:]
        report = (ROOT / "reports" / name / "report.md").read_text()
        assert "No learned method in this config" in report and "spiral" in report
        for page in ("headline.md", "table3_fleet_size.md"):  # a table read apart from its report
            version = AUVSearchEnv.metadata["name"]
            assert (ROOT / "reports" / name / page).read_text().startswith(f"Env version `{version}`; CPU kind")
        summary = pd.read_csv(ROOT / "reports" / name / "summary.csv")
        assert {"lawnmower", "random", "spiral"} <= set(summary.method)
    finally:
        for folder in ("results", "reports", "logs", "checkpoints"):
            shutil.rmtree(ROOT / folder / name, ignore_errors=True)


def test_a_run_of_one_target_reports_on_that_target_alone():
    """The start line and the progress lines count the jobs the targets need, not the whole config."""
    name = "progress_probe"
    target = f"results/{name}/eval/method~greedy/scenario~default/seed~0/episodes.csv"
    try:
        res = _snakemake("--cores", "1", "--configfile", "config/tiny.yaml", "--config", f"name={name}",
                         "--", target)
        assert res.returncode == 0, res.stderr[-3000:]
        out = res.stdout + res.stderr
        assert "(0 of 1 training and evaluation jobs finished;" in out  # the whole config has 40-odd
        assert "1 job to run (0 training)" in out  # the config's training jobs are not this run's
        assert "of job time left" in out and "the report is" not in out
    finally:
        for folder in ("results", "logs", "checkpoints", "reports"):
            subprocess.run(["rm", "-rf", str(ROOT / folder / name)])


def test_a_plugin_on_the_learners_schedule_shares_their_set_and_no_set_fails_diagnosis(tmp_path):
    """A user's method validated as ours are shares the main set with them (once it took the set's
    name and MADDPG went to a set of its own); a set marl-eval's checks refuse is not written."""
    import json

    from analysis.export import diagnose, write_marl_eval_json

    episodes, curves = _export_inputs()
    on_schedule = curves.method == "hill"
    curves.loc[on_schedule, [c for c in curves if c.startswith("eval_")]] = np.nan
    curves.loc[on_schedule & curves.episode.isin([1, 3]), [c for c in curves if c.startswith("eval_")]] = 0.5
    episodes = episodes.assign(method=episodes.method.replace({"hill": "cem"}))
    curves = curves.assign(method=curves.method.replace({"hill": "cem"}))
    refused = write_marl_eval_json(tmp_path / "marl_eval.json", episodes, curves, {"default": 500, "n_agents-3": 500})
    learners = json.loads((tmp_path / "marl_eval_learners.json").read_text())
    assert {"cem", "maddpg", "per_cmaddpg"} == set(learners["auv_search"]["default"])
    assert not list(tmp_path.glob("marl_eval_learners_*.json")) or (tmp_path / "marl_eval_learners_grid.json").exists()
    for f in tmp_path.glob("marl_eval_*.json"):
        assert all(diagnose(json.loads(f.read_text())).values()), f.name
    assert refused == {}
    everything = json.loads((tmp_path / "marl_eval.json").read_text())
    assert not diagnose(everything)["valid_runs"]  # the raw export mixes units: it is no set
