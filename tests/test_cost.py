"""Which committed learner benchmark a run's cost is projected from: its own CPU's."""

import json
from pathlib import Path

from analysis.cost import REFERENCE, benchmark_record, run_cpu_model


def _record(folder: Path, name: str, cpu: str) -> None:
    (folder / name).write_text(json.dumps({"machine": {"cpu_model": cpu}, "agents": {}}))


def test_the_record_of_the_runs_cpu_is_chosen_else_the_first_machines(tmp_path):
    _record(tmp_path, "bench_learner.json", "Intel Xeon")
    _record(tmp_path, "bench_learner_amd_epyc.json", "AMD EPYC")
    (tmp_path / "bench_learner_broken.json").write_text("{")  # half-written: skipped, not an error
    assert benchmark_record("AMD EPYC", tmp_path)[0].name == "bench_learner_amd_epyc.json"
    assert benchmark_record("Intel Xeon", tmp_path)[0].name == "bench_learner.json"
    assert benchmark_record("another CPU", tmp_path)[0].name == "bench_learner.json"
    assert benchmark_record(None, tmp_path)[0].name == "bench_learner.json"
    assert benchmark_record("AMD EPYC", tmp_path / "nowhere") is None


def test_a_runs_cpu_is_the_one_most_of_its_jobs_ran_on(tmp_path):
    for i, cpu in enumerate(["AMD EPYC", "AMD EPYC", "Intel Xeon"]):
        job = tmp_path / f"train/job{i}"
        job.mkdir(parents=True)
        (job / "provenance.json").write_text(json.dumps({"numerics": {"cpu_model": cpu}}))
    (tmp_path / "train/job0/more").mkdir()
    (tmp_path / "train/job0/more/provenance.json").write_text("not json")
    assert run_cpu_model(tmp_path) == "AMD EPYC"
    assert run_cpu_model(tmp_path / "train/job2") == "Intel Xeon"
    assert run_cpu_model(tmp_path / "empty") is None


def test_the_committed_records_name_their_machines():
    for path in REFERENCE.glob("bench_learner*.json"):
        record = json.loads(path.read_text())
        assert record["machine"]["cpu_model"] and set(record["agents"]) >= {"6"}, path.name
