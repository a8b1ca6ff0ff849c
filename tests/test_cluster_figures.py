"""The cluster page's figures are the profile's: what each config's training jobs ask SLURM for,
read from the dry run through profiles/slurm (tools/job_resources.py), never written by hand."""

from __future__ import annotations

from pathlib import Path

import pytest

from tools.job_resources import resources

ROOT = Path(__file__).resolve().parents[1]


def _span(values: list[int], scale: float = 1.0, digits: int = 0) -> str:
    low, high = min(values) / scale, max(values) / scale
    return f"{low:.{digits}f}" if low == high else f"{low:.{digits}f}-{high:.{digits}f}"


@pytest.mark.parametrize("config", ["config/tiny.yaml", "config/config.yaml", "config/paper.yaml"])
def test_the_cluster_pages_table_is_what_the_dry_run_asks(config):
    train = resources(config)["train_maddpg_family" if config != "config/tiny.yaml" else "train_maddpg_family_seeds"]
    row = next(line for line in (ROOT / "docs/cluster.md").read_text().splitlines() if line.startswith(f"| `{config}`"))
    cells = [c.strip() for c in row.strip("|").split("|")]
    assert int(cells[1]) == len(train["runtime"]), (config, cells)
    assert cells[2].startswith(f"{_span(train['runtime'])} min"), (config, cells, _span(train["runtime"]))
    assert cells[3] == f"{_span(train['mem_mb'], 1000, 1)} GB", (config, cells)


def test_every_training_rule_asks_at_most_max_job_minutes(tmp_path):
    """PS-PPO once asked the profile's fixed 120 min under a 60-minute cap; it is capped as the learners are."""
    config = tmp_path / "capped.yaml"
    config.write_text("max_job_minutes: 60\nppo:\n  episodes: 5000\nlearner:\n  episodes: 2000\n")
    found = resources(str(config))
    for rule in ("train_maddpg_family", "train_sb3"):
        assert found[rule]["runtime"] and max(found[rule]["runtime"]) <= 60, (rule, found[rule])
    assert max(found["train_sb3"]["runtime"]) == 60  # the estimate is over the cap: it resubmits and resumes
