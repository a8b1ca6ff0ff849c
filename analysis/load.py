"""Results into one tidy DataFrame, for your own analysis.

``load_results(path)`` takes any folder the suite writes and returns one row per
evaluation episode (or per summary row, or per training episode), labelled:

* a pipeline run (``results/<name>/``): every ``eval/`` and ``eval_best/`` episode table,
  with a ``policy`` column (``final`` or ``best``) beside method, scenario, seed and episode;
* a report folder (``reports/<name>/``, ``reports/reference/<name>/``): its ``summary.csv``
  (method x scenario x metric: mean, interval, IQM, n);
* an ``auv-evaluate --out`` folder: its ``episodes.csv``;
* an ``auv-train --out`` folder: its ``curve.csv``.

``load_results(path, kind="curves")`` reads every ``curve.csv`` under a pipeline run instead.
"""

from __future__ import annotations

from pathlib import Path

import pandas as pd

from runner.files import read_table

KINDS = ("episodes", "curves")


def load_results(path: str | Path, kind: str = "episodes") -> pd.DataFrame:
    """One tidy table of what ``path`` holds (see the module's docstring)."""
    if kind not in KINDS:
        raise ValueError(f"kind: one of {KINDS}, got {kind!r}")
    path = Path(path)
    if not path.is_dir():
        raise FileNotFoundError(f"{path}: no such folder")
    if kind == "episodes":
        if (path / "summary.csv").is_file():
            return read_table(path / "summary.csv")
        if (path / "episodes.csv").is_file():
            return read_table(path / "episodes.csv")
        frames = []
        for policy, folder in (("final", "eval"), ("best", "eval_best")):
            for f in sorted((path / folder).glob("method~*/scenario~*/seed~*/episodes.csv")):
                frames.append(read_table(f).assign(policy=policy))
        if frames:
            return pd.concat(frames, ignore_index=True)
    else:
        if (path / "curve.csv").is_file():
            return read_table(path / "curve.csv")
        frames = []
        for f in sorted((path / "train").glob("method~*/scenario~*/seed~*/curve.csv")):
            scenario = f.parent.parent.name.split("~", 1)[1]
            frames.append(read_table(f).assign(scenario=scenario))
        if frames:
            return pd.concat(frames, ignore_index=True)
    raise FileNotFoundError(f"{path}: holds no {kind} the suite writes (a pipeline run, a report, an auv-evaluate "
                            "or auv-train folder)")
