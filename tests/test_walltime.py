"""A pipeline run's time from its files: the union of the jobs' intervals, every session of a
resumed training run counted, the gaps between sessions left out."""

import json
import os
from pathlib import Path

import pandas as pd
import pytest

from analysis.walltime import run_time


def _bench(results: Path, rel: str, seconds: float, end: float) -> None:
    path = results / "benchmarks" / rel
    path.parent.mkdir(parents=True, exist_ok=True)
    pd.DataFrame({"s": [seconds]}).to_csv(path, sep="\t", index=False)
    os.utime(path, (end, end))


def _train(results: Path, method: str, seed: int, segments=None, wall_s=None) -> Path:
    run = results / "train" / f"method~{method}" / "scenario~default" / f"seed~{seed}"
    run.mkdir(parents=True)
    prov = {"seed": seed} if segments is None else {"seed": seed, "segments": segments}
    (run / "provenance.json").write_text(json.dumps(prov))
    if wall_s is not None:
        pd.DataFrame({"wall_s": wall_s}).to_csv(run / "curve.csv", index=False)
    return run


def test_sessions_of_a_resumed_run_count_and_the_gap_between_them_does_not(tmp_path):
    # session 1: 1000-1600 s; a gap of 10,000 s; session 2: 11,600-12,000 s (its benchmark file)
    _train(tmp_path, "maddpg", 0, segments=[[1000.0, 1600.0], [11600.0, 12000.0]])
    _bench(tmp_path, "train/maddpg/default/seed0.tsv", 400.0, 12000.0)
    _bench(tmp_path, "eval/maddpg/default/seed0.tsv", 50.0, 12050.0)  # right after, no overlap
    _bench(tmp_path, "eval/lawnmower/default/seed0.tsv", 100.0, 1500.0)  # inside session 1
    t = run_time(tmp_path)
    assert t.busy_s == pytest.approx(600 + 400 + 50)
    assert t.span_s == pytest.approx(12050 - 1000)
    assert t.job_s == pytest.approx(600 + 400 + 50 + 100)
    assert (t.resumed, t.unplaced) == (1, 0)
    assert "1 training run(s) resumed" in t.describe()


def test_a_run_without_recorded_sessions_counts_its_curve_in_job_time_only(tmp_path):
    _train(tmp_path, "cmaddpg", 2, wall_s=[300.0] * 10)  # 3000 s trained, 1000 s of it in the last session
    _bench(tmp_path, "train/cmaddpg/default/seed2.tsv", 1000.0, 5000.0)
    t = run_time(tmp_path)
    assert t.busy_s == pytest.approx(1000.0)
    assert t.job_s == pytest.approx(3000.0)
    assert (t.resumed, t.unplaced) == (1, 1)
    assert "before sessions were recorded" in t.describe()


def test_a_batched_job_counts_its_shared_sessions_once(tmp_path):
    for seed, end in ((0, 100.0), (1, 100.2)):  # each seed's files written a moment apart
        _train(tmp_path, "per_cmaddpg", seed, segments=[[0.0, end]])
    _bench(tmp_path, "train/per_cmaddpg/default/seeds.tsv", 100.0, 100.0)
    t = run_time(tmp_path)
    assert (t.busy_s, t.job_s, t.resumed) == (pytest.approx(100.2), pytest.approx(100.2), 0)


def test_half_written_timings_are_not_read(tmp_path):
    path = tmp_path / "benchmarks" / "report.tsv"
    path.parent.mkdir(parents=True)
    path.write_text("s\th:m:s\n")  # the header only
    t = run_time(tmp_path)
    assert t.job_s == 0.0 and t.describe() == "no job timings were found"


def test_the_jobs_share_of_a_core_is_their_cpu_time_over_their_wall_time(tmp_path):
    """Snakemake's benchmark files carry ``cpu_time``: a run whose jobs shared their cores says so."""
    for rel, seconds, cpu, end in (("eval/random/default/seed0.tsv", 100.0, 90.0, 100.0),
                                   ("eval/greedy/default/seed0.tsv", 300.0, "NA", 400.0),  # not measured
                                   ("eval/lawnmower/default/seed0.tsv", 100.0, 30.0, 500.0)):
        path = tmp_path / "benchmarks" / rel
        path.parent.mkdir(parents=True, exist_ok=True)
        pd.DataFrame({"s": [seconds], "cpu_time": [cpu]}).to_csv(path, sep="\t", index=False)
        os.utime(path, (end, end))
    t = run_time(tmp_path)
    assert t.core_share == pytest.approx(120.0 / 200.0)
    assert "the jobs ran at 60% of a core" in t.describe()
    _bench(tmp_path / "old", "eval/random/default/seed0.tsv", 50.0, 50.0)  # no cpu_time column
    assert "of a core" not in run_time(tmp_path / "old").describe()
