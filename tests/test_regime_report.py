"""The regime study's report reads only stored runs, and reads no cell by its rule before the arm is whole."""

from __future__ import annotations

import sys
from pathlib import Path

import pandas as pd

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))
from studies.regime import report  # noqa: E402


def test_an_empty_store_reports_every_arm_unstarted_and_no_factorial_cell(tmp_path):
    arms = report.status(tmp_path)
    assert (arms.stored == 0).all() and arms.runs.iloc[0] == 38
    cells, random_f1 = report.factorial_cells(tmp_path)
    assert cells.empty and random_f1 is None
    report.main(["--store", str(tmp_path), "--out", str(tmp_path / "out")])
    assert "No factorial run is stored yet." in (tmp_path / "out" / "report.md").read_text()


def test_a_part_stored_factorial_is_descriptive_only(tmp_path):
    cells = pd.DataFrame([{"learner": "maddpg", "cell": "maddpg_p1_r0", "keys_set": "obs_pose", "seed": s,
                           "validation_f1": 0.6 + s / 100, "turn_limit_share": 0.2, "validation_return": 100.0}
                          for s in (0, 1)])
    lines = "\n".join(report.factorial_lines(cells, 0.45, complete=False, store=tmp_path))
    assert "| maddpg | obs_pose | 0 1 | 0.600 0.610 | 0.605 | 0.20 | 100 |" in lines
    assert "**Interim**" in lines and "By the rule" not in lines
