"""Gather every job's result file into tidy tables, refusing any that is missing,
truncated or of the wrong schema (the error names the file)."""

from __future__ import annotations

import argparse
from pathlib import Path

import pandas as pd

from analysis.result_columns import CURVE_REQUIRED, EPISODE_COLUMNS, SERIES_COLUMNS
from benchmark.metrics import METRIC_NAMES
from runner.files import TableError, read_table, write_table
from runner.pipeline_config import PipelineConfig, load


class ResultError(RuntimeError):
    pass


def read_result(path: Path, columns: tuple[str, ...], expect_rows: int | None = None,
                labels: dict | None = None) -> pd.DataFrame:
    if not path.exists():
        raise ResultError(f"result file {path} is missing")
    try:
        df = read_table(path)
    except TableError as err:
        raise ResultError(f"result file {err}") from None
    except Exception as err:  # unparsable
        raise ResultError(f"result file {path} is unreadable (truncated or corrupt): {err}") from err
    missing = [c for c in columns if c not in df.columns]
    if missing:
        raise ResultError(f"result file {path} has the wrong schema: missing columns {missing}")
    if expect_rows is not None and len(df) != expect_rows:
        raise ResultError(f"result file {path} has {len(df)} rows, expected {expect_rows} (truncated?)")
    for key, value in (labels or {}).items():
        if not (df[key].astype(str) == str(value)).all():
            raise ResultError(f"result file {path}: column {key!r} does not say {value!r}")
    return df


def aggregate(cfg: PipelineConfig, results: Path) -> tuple[pd.DataFrame, pd.DataFrame, pd.DataFrame]:
    scenarios = cfg.all_scenarios()
    episodes, series, curves = [], [], []
    steps = None
    for job in cfg.jobs():
        folder = results / "eval" / f"method~{job['method']}" / f"scenario~{job['scenario']}" / f"seed~{job['seed']}"
        ep = read_result(folder / "episodes.csv", EPISODE_COLUMNS, cfg.eval_episodes, job)
        se = read_result(folder / "series.csv.gz", SERIES_COLUMNS, labels=job)
        episodes.append(ep[list(EPISODE_COLUMNS)])
        series.append(se.groupby(["method", "scenario", "step"], as_index=False)[list(METRIC_NAMES)].mean())
        steps = int(ep.steps.iloc[0]) if steps is None else steps
        if job["method"] in cfg.trained():
            folder = results / "train" / f"method~{job['method']}" / f"scenario~{job['scenario']}" / f"seed~{job['seed']}"
            curve = read_result(folder / "curve.csv", CURVE_REQUIRED)
            curve["method"] = job["method"]  # an ablation variant's curve names its base method
            curve["scenario"] = job["scenario"]
            curves.append(curve)
    episodes_df = pd.concat(episodes, ignore_index=True)
    episodes_df["sweep"] = episodes_df.scenario.map(lambda s: scenarios[s]["sweep"])
    episodes_df["value"] = episodes_df.scenario.map(lambda s: scenarios[s]["value"])
    key = ["method", "scenario", "seed", "episode"]
    if episodes_df.duplicated(key).any():
        raise ResultError("aggregate has duplicate method x scenario x seed x episode rows")
    expected = len(cfg.jobs()) * cfg.eval_episodes
    if len(episodes_df) != expected:
        raise ResultError(f"aggregate has {len(episodes_df)} rows, expected {expected}")
    # mean series over seeds (the per-seed means were taken per job above)
    series_df = pd.concat(series, ignore_index=True).groupby(["method", "scenario", "step"], as_index=False).mean()
    curves_df = (pd.concat(curves, ignore_index=True) if curves
                 else pd.DataFrame(columns=[*CURVE_REQUIRED, "scenario"]))  # no learned method: no curve
    return episodes_df, series_df, curves_df


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--config", required=True, type=Path)
    parser.add_argument("--results", required=True, type=Path)
    parser.add_argument("--out-episodes", required=True, type=Path)
    parser.add_argument("--out-series", required=True, type=Path)
    parser.add_argument("--out-curves", required=True, type=Path)
    args = parser.parse_args()
    cfg = load(args.config)
    episodes, series, curves = aggregate(cfg, args.results)
    write_table(args.out_episodes, episodes)
    write_table(args.out_series, series)
    write_table(args.out_curves, curves)
    print(f"aggregated {len(episodes)} episode rows, {len(series)} series rows, {len(curves)} curve rows")


if __name__ == "__main__":
    main()
