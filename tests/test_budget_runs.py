"""studies/budget/report.py over runs from the results folder and runs carried from a committed report."""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import numpy as np
import pandas as pd
import pytest
import yaml

from analysis.aggregate import ResultError
from studies.budget.budget_runs import CONFIG_FILE, CURVES_FILE, EPISODES_FILE, PROVENANCE_FILE, held_runs, load_runs
from analysis.result_columns import EPISODE_COLUMNS
from runner import manifest
from runner.pipeline_config import PipelineConfig

CONFIG = {"name": "budget_t", "methods": ["maddpg", "lawnmower"], "train_seeds": [0, 1], "eval_episodes": 3,
          "evaluate_best": True, "learner": {"episodes": 4, "warmup_episodes": 1, "policy_average": 0.001},
          "sweeps": {"n_agents": [6], "auv_speed": [2.0], "sonar_radius": [200.0]}}


def _episodes(method: str, seed: int, rng: np.random.Generator) -> pd.DataFrame:
    frame = pd.DataFrame({c: rng.random(CONFIG["eval_episodes"]) for c in EPISODE_COLUMNS})
    return frame.assign(method=method, scenario="default", seed=seed, episode=range(CONFIG["eval_episodes"]))


def _results(root: Path) -> Path:
    """A finished row: two maddpg runs (curve, final and best policies' test episodes) and the lawnmower."""
    rng = np.random.default_rng(0)
    results = root / "results" / "budget_t"
    for seed in (0, 1):
        run = f"method~maddpg/scenario~default/seed~{seed}"
        evaluated = [np.nan, 0.5 + seed / 10, np.nan, 0.6]
        curve = pd.DataFrame({"method": "maddpg", "seed": seed, "episode": range(4), "warmup": [True] + [False] * 3,
                              "team_return": rng.normal(size=4), "wall_s": rng.random(4) * 100,
                              "eval_exploration_rate": evaluated, "eval_uncertainty": evaluated,
                              "eval_auv_coverage_min": evaluated, "eval_turn_limit_share": evaluated,
                              "q_episode": rng.random(4), "return_episode": rng.random(4),
                              "q_bias": rng.random(4), "saturation": rng.random(4)})
        for kind, frame in (("train", curve), ("eval", _episodes("maddpg", seed, rng)),
                            ("eval_best", _episodes("maddpg", seed, rng))):
            (results / kind / run).mkdir(parents=True)
            frame.to_csv(results / kind / run / ("curve.csv" if kind == "train" else "episodes.csv"), index=False)
    mower = results / "eval" / "method~lawnmower" / "scenario~default" / "seed~0"
    mower.mkdir(parents=True)
    _episodes("lawnmower", 0, rng).to_csv(mower / "episodes.csv", index=False)
    (results / "pipeline_config.yaml").write_text(yaml.safe_dump(CONFIG, sort_keys=True))
    return results


def _report(results: Path, reports: Path, *extra: str) -> None:
    """``python studies/budget/report.py`` in this process (a subprocess would import the plotting stack again),
    then the folder's manifest, as the pipeline's last job writes it (rule report_manifest)."""
    from studies.budget import report as budget
    from runner import manifest

    argv = ["studies/budget/report.py", "--config", str(results / "pipeline_config.yaml"), "--results", str(results),
            "--reports", str(reports), *extra]
    saved, sys.argv = sys.argv, argv
    try:
        budget.main()
    finally:
        sys.argv = saved
    manifest.write(reports)


def test_an_edited_copy_of_a_committed_report_is_refused_not_carried(tmp_path):
    """A carry whose copy had MADDPG seed 0's f1 edited to 0.999 was once used silently."""
    results = _results(tmp_path)
    full = tmp_path / "reports" / "full"
    _report(results, full)
    kept = pd.read_csv(full / EPISODES_FILE)
    kept.loc[(kept.method == "maddpg") & (kept.seed == 0), "exploration_rate"] = 0.999
    kept.to_csv(full / EPISODES_FILE, index=False)
    with pytest.raises(SystemExit) as info:
        _report(results, tmp_path / "reports" / "later", "--carry", str(full))
    assert "\n" not in str(info.value) and EPISODES_FILE in str(info.value) and "MANIFEST.json" in str(info.value)


def test_a_report_carries_a_runs_curve_and_test_episodes_as_if_it_were_still_here(tmp_path):
    """A report keeps what its tables are computed from; the runs it carries into a later
    report give that report byte for byte the tables the runs' own files give."""
    results = _results(tmp_path)
    full = tmp_path / "reports" / "full"
    _report(results, full)
    assert yaml.safe_load((full / CONFIG_FILE).read_text()) == CONFIG
    kept = pd.read_csv(full / EPISODES_FILE)
    assert kept.groupby(["method", "policy"]).size().to_dict() == {("lawnmower", "final"): 3, ("maddpg", "best"): 6,
                                                                   ("maddpg", "final"): 6}
    for kind in ("train", "eval", "eval_best"):  # seed 0 trained in an earlier session, its files gone
        for path in (results / kind / "method~maddpg" / "scenario~default" / "seed~0").iterdir():
            path.unlink()
    later = tmp_path / "reports" / "later"
    _report(results, later, "--carry", str(full))
    for name in ("budget_stability.csv", "budget_test.csv", "budget_behaviour.csv", CURVES_FILE, EPISODES_FILE):
        assert (later / name).read_bytes() == (full / name).read_bytes(), name
    text = (later / "budget.md").read_text()
    assert f"Carried from the committed report `{full}`" in text and ": maddpg seed 0 (" in text
    assert "Partial report" not in text and "Carried from" not in (full / "budget.md").read_text()
    assert "Of the MADDPG-family learners, maddpg only (the config's methods), on the default scenario" in text
    assert "moving average of the actor's weights (`policy_average: 0.001` per update)" in text


def _computed_on(results: Path, method: str, seed: int, cpu: str) -> None:
    """A run's provenance.json as runner.provenance writes it (the fields the report reads)."""
    kind = "train" if method == "maddpg" else "eval"
    path = results / kind / f"method~{method}" / "scenario~default" / f"seed~{seed}" / "provenance.json"
    path.write_text(json.dumps({"git_commit": "abc", "threads": 1,
                                "numerics": {"cpu_model": cpu, "torch_cpu_capability": "AVX2"}}))


def test_a_report_names_the_cpu_kinds_its_runs_were_computed_on(tmp_path):
    """Runs carried from a session on another machine are the same method, not the same bits:
    the report keeps each run's commit and CPU kind and says when they differ."""
    results = _results(tmp_path)
    for method, seed in (("maddpg", 0), ("maddpg", 1), ("lawnmower", 0)):
        _computed_on(results, method, seed, "Intel Xeon")
    first = tmp_path / "reports" / "first"
    _report(results, first)
    assert "Computed on Intel Xeon (AVX2)." in (first / "budget.md").read_text()
    kept = pd.read_csv(first / PROVENANCE_FILE)
    assert kept[["method", "seed", "cpu_model", "threads"]].values.tolist() == [
        ["maddpg", 0, "Intel Xeon", 1], ["maddpg", 1, "Intel Xeon", 1], ["lawnmower", 0, "Intel Xeon", 1]]
    for path in (results / "train" / "method~maddpg" / "scenario~default" / "seed~0").iterdir():
        path.unlink()  # seed 0 stays in the committed report; seed 1 and the lawnmower are rerun elsewhere
    _computed_on(results, "maddpg", 1, "AMD EPYC")
    _computed_on(results, "lawnmower", 0, "AMD EPYC")
    later = tmp_path / "reports" / "later"
    _report(results, later, "--carry", str(first))
    text = (later / "budget.md").read_text()
    assert ("a rerun retraces a run bit for bit only on the kind that computed it (float kernels differ), the same "
            "method and settings otherwise: Intel Xeon (AVX2): maddpg seed 0; AMD EPYC (AVX2): maddpg seed 1; "
            "lawnmower seed 0.") in text


def test_a_run_found_nowhere_fails_the_report_unless_it_is_partial(tmp_path):
    results = _results(tmp_path)
    (results / "eval_best" / "method~maddpg" / "scenario~default" / "seed~1" / "episodes.csv").unlink()
    with pytest.raises(ResultError, match="maddpg seed 1: no result files .*--partial writes the report without it"):
        _report(results, tmp_path / "reports" / "r")
    partial = tmp_path / "reports" / "partial"
    _report(results, partial, "--partial")
    text = (partial / "budget.md").read_text()
    assert ("**Partial report**: 2 of the config's 3 runs (training runs and heuristics' evaluations); "
            "not yet run: maddpg seed 1.") in text
    assert pd.read_csv(partial / "budget_stability.csv").seed.tolist() == [0]


def test_a_report_of_other_settings_or_another_row_is_not_carried(tmp_path):
    results = _results(tmp_path)
    report = tmp_path / "reports" / "full"
    _report(results, report)
    cfg = PipelineConfig.from_mapping(CONFIG)
    other = {**CONFIG, "learner": {**CONFIG["learner"], "lr_final": 0.1}}
    with pytest.raises(ResultError, match="learner differ"):
        load_runs(cfg, other, results, [report])
    (report / CONFIG_FILE).unlink()  # a report from before reports kept their settings: the row's name decides
    manifest.write(report)  # (hashed as it was committed)
    assert load_runs(cfg, CONFIG, results, [report]).carried == {}  # every run is here: nothing taken from it
    (report / "budget.md").write_text("# Budget study: `budget_lr`\n")
    manifest.write(report)
    with pytest.raises(ResultError, match="not a report of the row 'budget_t'"):
        load_runs(cfg, CONFIG, results, [report])


def test_a_report_that_kept_no_test_episodes_carries_the_curves_and_says_so(tmp_path):
    results = _results(tmp_path)
    report = tmp_path / "reports" / "old"
    _report(results, report)
    (report / EPISODES_FILE).unlink()
    (report / CONFIG_FILE).unlink()
    manifest.write(report)  # a report from before reports kept these files, hashed as it was committed
    for path in (results / "train" / "method~maddpg" / "scenario~default" / "seed~1").iterdir():
        path.unlink()
    runs = load_runs(PipelineConfig.from_mapping(CONFIG), CONFIG, results, [report])
    assert runs.carried == {report: [("maddpg", 1)]} and runs.untested == [("maddpg", 1)]
    assert sorted(runs.curves.seed.unique()) == [0, 1]
    assert runs.final[runs.final.method == "maddpg"].seed.unique().tolist() == [0]
    # the report written then keeps test episodes, none of seed 1's: carried again, it stays untested
    later = tmp_path / "reports" / "later"
    _report(results, later, "--carry", str(report))
    again = load_runs(PipelineConfig.from_mapping(CONFIG), CONFIG, results, [later])
    assert again.untested == [("maddpg", 1)] and again.curves.equals(runs.curves)
    assert held_runs(PipelineConfig.from_mapping(CONFIG), CONFIG, [later]) == {("maddpg", 0), ("lawnmower", 0)}


from runner.pipeline_config import merge_configs as _merged  # noqa: E402  (Snakemake's --configfile merge)


def test_the_pipeline_scores_the_best_policies_and_writes_no_retired_rule(tmp_path):
    """evaluate_best scores every learner's best-on-validation policy on the test seeds; the
    budget study's report, with its retired stability bar, is the study's own script now
    (studies/budget/report.py), so the pipeline writes no budget.md."""
    root = Path(__file__).resolve().parents[1]
    overlay = {"name": "budget_best_check", "methods": ["maddpg", "lawnmower"], "train_seeds": [0, 1]}
    (tmp_path / "row.yaml").write_text(yaml.safe_dump(overlay))
    res = subprocess.run([sys.executable, "-m", "snakemake", "--workflow-profile", "none", "-n", "--cores", "2",
                          "--configfile", "studies/budget/budget.yaml", str(tmp_path / "row.yaml")],
                         cwd=root, capture_output=True, text=True, timeout=300)
    assert res.returncode == 0, res.stderr[-2000:]
    stats = dict(line.split() for line in res.stdout.split("Job stats:")[1].split("\n\n")[0].splitlines()[3:])
    assert stats["evaluate_learned"] == "4" and "budget_report" not in stats  # 2 seeds: final and best
    assert "eval_best/method~maddpg/scenario~default/seed~1" in res.stdout and "budget.md" not in res.stdout


def test_a_committed_report_of_other_settings_is_refused_and_the_fourth_row_is_held_in_full(tmp_path):
    """A session of a row takes the runs its committed report holds (held_runs); a report of other
    settings is refused before anything runs; the fourth row's committed report holds its runs."""
    root = Path(__file__).resolve().parents[1]
    overlay = {"name": "budget_carry_check", "methods": ["maddpg", "lawnmower"], "train_seeds": [0, 1]}
    merged = _merged(*(yaml.safe_load((root / p).read_text()) for p in ("config/config.yaml", "studies/budget/budget.yaml")),
                     overlay)
    report = tmp_path / "committed"
    rng = np.random.default_rng(1)
    report.mkdir()
    curve = pd.DataFrame({"method": "maddpg", "seed": 0, "episode": range(3), "team_return": rng.random(3)})
    curve.to_csv(report / CURVES_FILE, index=False)
    n = merged["eval_episodes"]
    held = [("maddpg", "final"), ("maddpg", "best"), ("lawnmower", "final")]
    pd.concat([pd.DataFrame({"method": m, "seed": 0, "policy": p, "episode": range(n)}) for m, p in held]).to_csv(
        report / EPISODES_FILE, index=False)
    (report / CONFIG_FILE).write_text(yaml.safe_dump(merged))
    manifest.write(report)  # a committed report holds its hashes
    cfg = PipelineConfig.from_mapping(merged)
    assert held_runs(cfg, merged, [report]) == {("maddpg", 0), ("lawnmower", 0)}
    (report / CONFIG_FILE).write_text(yaml.safe_dump({**merged, "eval_episodes": n + 1}))
    manifest.write(report)
    from analysis.aggregate import ResultError

    with pytest.raises(ResultError, match="eval_episodes differ"):
        held_runs(cfg, merged, [report])
    fourth = _merged(*(yaml.safe_load((root / p).read_text()) for p in (
        "config/config.yaml", "studies/budget/budget.yaml", "studies/budget/budget_lr_avg.yaml")))
    assert held_runs(PipelineConfig.from_mapping(fourth), fourth, [root / "studies/budget/historical_v1/budget_lr_avg"])
