"""Which committed learner benchmark a run's cost is projected from: its own kind of CPU's."""

import json
from pathlib import Path

from analysis.cost import REFERENCE, MachineKind, benchmark_record, record_machine, run_machine


def _record(folder: Path, name: str, cpu: str, capability: str | None = None) -> None:
    machine = {"cpu_model": cpu} | ({"torch_cpu_capability": capability} if capability else {})
    (folder / name).write_text(json.dumps({"machine": machine, "agents": {}}))


def test_the_record_of_the_runs_kind_of_cpu_is_chosen_else_the_first_machines(tmp_path):
    _record(tmp_path, "bench_learner.json", "Intel Xeon", "AVX512")
    _record(tmp_path, "bench_learner_amd_epyc.json", "AMD EPYC", "AVX2")
    _record(tmp_path, "bench_learner_amd_epyc_avx512.json", "AMD EPYC", "AVX512")
    (tmp_path / "bench_learner_broken.json").write_text("{")  # half-written: skipped, not an error
    pick = lambda *kind: benchmark_record(MachineKind(*kind) if kind else None, tmp_path)[0].name  # noqa: E731
    assert pick("AMD EPYC", "AVX2") == "bench_learner_amd_epyc.json"
    assert pick("AMD EPYC", "AVX512") == "bench_learner_amd_epyc_avx512.json"  # one model name, two kinds
    assert pick("AMD EPYC") == "bench_learner_amd_epyc.json"  # capability unknown: the model's first record
    assert pick("Intel Xeon", "AVX512") == "bench_learner.json"
    assert pick("Intel Xeon", "AVX2") == "bench_learner.json"  # no record of that kind: the first machine's
    assert pick("another CPU", "AVX2") == "bench_learner.json"
    assert pick() == "bench_learner.json"
    assert benchmark_record(MachineKind("AMD EPYC", "AVX2"), tmp_path / "nowhere") is None


def test_a_runs_kind_of_cpu_is_the_one_most_of_its_jobs_ran_on(tmp_path):
    kinds = [("AMD EPYC", "AVX512"), ("AMD EPYC", "AVX512"), ("AMD EPYC", "AVX2"), ("Intel Xeon", "AVX512")]
    for i, (cpu, capability) in enumerate(kinds):
        job = tmp_path / f"train/job{i}"
        job.mkdir(parents=True)
        numerics = {"cpu_model": cpu, "torch_cpu_capability": capability}
        (job / "provenance.json").write_text(json.dumps({"numerics": numerics}))
    (tmp_path / "train/job0/more").mkdir()
    (tmp_path / "train/job0/more/provenance.json").write_text("not json")
    assert run_machine(tmp_path) == MachineKind("AMD EPYC", "AVX512")
    assert run_machine(tmp_path / "train/job3") == MachineKind("Intel Xeon", "AVX512")
    assert run_machine(tmp_path / "empty") is None


def test_the_committed_records_name_their_machines():
    kinds = []
    for path in REFERENCE.glob("bench_learner*.json"):
        record = json.loads(path.read_text())
        kind = record_machine(record)
        assert kind is not None and kind.capability and set(record["agents"]) >= {"6"}, path.name
        kinds.append(kind)
    assert len(kinds) == len(set(kinds)), "two committed records of one kind of CPU: which one a run uses is arbitrary"
