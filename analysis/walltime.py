"""How long a pipeline run took, from its result files alone.

Snakemake's ``benchmark:`` file times a job's last session only: a training job stopped at a
session's end and resumed from its checkpoint later reports the resumed part. Training runs
therefore record their sessions (``segments`` in ``provenance.json``, epoch seconds), and the
run's time is the union of every job's intervals: the time with at least one job running,
which leaves out the gaps between sessions. Runs trained before the sessions were recorded
count their earlier sessions from ``curve.csv``'s per-episode ``wall_s`` in the job time, but
cannot place them on the clock; :class:`RunTime` says how many such runs there were.
"""

from __future__ import annotations

import json
import math
from dataclasses import dataclass
from pathlib import Path

import pandas as pd


@dataclass(frozen=True)
class RunTime:
    busy_s: float        # seconds with at least one job running (union of the jobs' intervals)
    span_s: float        # first job's start to the last job's end, gaps between sessions included
    job_s: float         # every job's seconds summed, each training run's earlier sessions included
    resumed: int         # training runs that took more than one session
    unplaced: int        # of those, runs whose earlier sessions count in job_s but not in busy_s
    core_share: float = float("nan")  # the jobs' CPU time over their wall time, last sessions (benchmark files)

    def describe(self) -> str:
        """One sentence for a report."""
        if self.job_s == 0.0:
            return "no job timings were found"
        text = (f"{self.busy_s / 3600:.2f} h wall with a job running ({self.span_s / 3600:.2f} h from the first "
                f"job's start to the last job's end), {self.job_s / 3600:.2f} h of job time summed")
        if self.resumed:
            text += (f"; {self.resumed} training run(s) resumed from a checkpoint in a later session, the gaps "
                     "between sessions left out")
        if self.unplaced:
            text += (f", {self.unplaced} of them from before sessions were recorded: their earlier sessions "
                     "count in the job time (curve.csv's wall_s), not in the wall time")
        if not math.isnan(self.core_share):  # the benchmark files had CPU times
            text += (f"; the jobs ran at {self.core_share:.0%} of a core (their CPU time over their wall time, "
                     "last sessions: below 100% where they shared cores with other work)")
        return text


def _union_seconds(intervals: list[tuple[float, float]]) -> float:
    total, end = 0.0, float("-inf")
    for lo, hi in sorted(intervals):
        if hi > end:
            total += hi - max(lo, end)
            end = hi
    return total


def _train_dirs(results: Path, bench: Path) -> list[Path]:
    """The training folders a ``benchmarks/train/<method>/<scenario>/seed<k>.tsv`` (or
    ``seeds.tsv``, a batched job) timed."""
    method, scenario = bench.parent.parent.name, bench.parent.name
    base = results / "train" / f"method~{method}" / f"scenario~{scenario}"
    if bench.stem == "seeds":
        return sorted(base.glob("seed~*"))
    return [base / f"seed~{bench.stem.removeprefix('seed')}"]


def run_time(results: Path) -> RunTime:
    """The :class:`RunTime` of the pipeline run whose results are under ``results``."""
    intervals: list[tuple[float, float]] = []
    job_s, resumed, unplaced = 0.0, 0, 0
    cpu_s, cpu_wall_s = 0.0, 0.0
    for bench in sorted((results / "benchmarks").rglob("*.tsv")):
        try:
            row = pd.read_csv(bench, sep="\t").iloc[0]
            seconds = float(row["s"])
        except (OSError, ValueError, KeyError, IndexError, pd.errors.ParserError):
            continue  # half-written or foreign: not a timing
        cpu = pd.to_numeric(row.get("cpu_time"), errors="coerce")
        if not math.isnan(cpu) and seconds > 0:  # Snakemake writes NA where it could not measure
            cpu_s, cpu_wall_s = cpu_s + float(cpu), cpu_wall_s + seconds
        end = bench.stat().st_mtime
        dirs = _train_dirs(results, bench) if bench.relative_to(results / "benchmarks").parts[0] == "train" else []
        segments = _segments(dirs)
        if segments:  # the run's own record of its sessions replaces the last session's timing
            intervals += segments
            job_s += sum(hi - lo for lo, hi in segments)
            resumed += len(segments) > 1
            continue
        intervals.append((end - seconds, end))
        earlier = sum(_curve_seconds(d) for d in dirs) - seconds
        if earlier > 60.0:  # a resumed run from before sessions were recorded
            job_s += seconds + earlier
            resumed, unplaced = resumed + 1, unplaced + 1
        else:
            job_s += seconds
    if not intervals:
        return RunTime(float("nan"), float("nan"), 0.0, 0, 0)
    span = max(hi for _, hi in intervals) - min(lo for lo, _ in intervals)
    share = cpu_s / cpu_wall_s if cpu_wall_s > 0 else float("nan")
    return RunTime(_union_seconds(intervals), span, job_s, resumed, unplaced, share)


def _segments(dirs: list[Path]) -> list[tuple[float, float]]:
    found: set[tuple[float, float]] = set()  # a batched job's seeds share their sessions
    for d in dirs:
        try:
            found |= {(float(lo), float(hi)) for lo, hi in json.loads((d / "provenance.json").read_text())["segments"]}
        except (OSError, ValueError, KeyError, TypeError):
            return []  # one run without the record: time the job as Snakemake did
    merged: list[tuple[float, float]] = []  # overlapping records are one session
    for lo, hi in sorted(found):
        if merged and lo <= merged[-1][1]:
            merged[-1] = (merged[-1][0], max(hi, merged[-1][1]))
        else:
            merged.append((lo, hi))
    return merged


def _curve_seconds(run: Path) -> float:
    try:
        return float(pd.read_csv(run / "curve.csv", usecols=["wall_s"]).wall_s.sum())
    except (OSError, ValueError, pd.errors.ParserError):
        return 0.0
