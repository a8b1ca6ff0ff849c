"""Where a pipeline run is, weighted by each job's expected time: Snakemake's "N of M steps"
counts a 2-second scenario file as much as a 30-minute training job.

The Snakefile starts :func:`report_periodically` at the start of a run: every
``progress_minutes`` it prints one line, the share of the expected job time done (finished
jobs by their outputs, training jobs in flight by the last episode their log reports) and
the training jobs in flight with their episode. ``auv-bench progress --configfile FILE`` prints
the same on demand, from another terminal.
"""

from __future__ import annotations

import re
import sys
import threading
import time
from dataclasses import dataclass
from pathlib import Path

EPISODE_LINE = re.compile(rb"episode (\d+)/(\d+)")
EVAL_MINUTES = 0.5  # an evaluation job's weight: seconds to a minute at every config's eval_episodes


@dataclass(frozen=True)
class Job:
    """One job of the run: what it is, its expected minutes, the file that says it finished and its log."""

    label: str
    minutes: float
    done: Path
    log: Path | None = None


ROOT = Path(__file__).resolve().parents[1]  # the checkout this module belongs to


def pipeline_jobs(cfg, root: Path = Path(".")) -> list[Job]:
    """The training and evaluation jobs of a pipeline config, with their expected minutes
    (runner/resources.py's expected minutes for the MADDPG family; PS-PPO and learned plug-ins at the MADDPG
    estimate of the same scenario, which their budgets share)."""
    from algorithms.config import METHODS
    from benchmark.config import EnvConfig
    from runner.pipeline_config import learner_configs
    from runner.resources import expected_train_minutes

    res, logs = root / "results" / cfg.name, root / "logs" / cfg.name
    scenarios = cfg.all_scenarios()
    estimate: dict[tuple[str, str], float] = {}

    def minutes(method: str, scenario: str) -> float:
        base = cfg.base_method(method) if cfg.base_method(method) in METHODS else "maddpg"
        key = (method, scenario)
        if key not in estimate:
            env = EnvConfig.from_mapping({**scenarios[scenario]["env"], **cfg.variant_env(method)})
            estimate[key] = expected_train_minutes(env, learner_configs(cfg.learner_keys(method), base)[0])
        return estimate[key]

    jobs: list[Job] = []
    trained = set(cfg.trained())
    for row in cfg.jobs():
        m, sc, seed = row["method"], row["scenario"], row["seed"]
        where = f"method~{m}/scenario~{sc}/seed~{seed}"
        if m in trained:
            log = logs / "train" / m / sc / ("seeds.log" if cfg.batch_seeds and cfg.base_method(m) in METHODS
                                             else f"seed{seed}.log")
            jobs.append(Job(f"{m} {sc} seed {seed}", minutes(m, sc), res / "train" / where / "curve.csv", log))
        jobs.append(Job(f"evaluate {m} {sc} seed {seed}", EVAL_MINUTES, res / "eval" / where / "episodes.csv"))
    return jobs


def _episode(log: Path) -> tuple[int, int] | None:
    """The last "episode k/N" a training log reports (its last 4 KB)."""
    try:
        with open(log, "rb") as f:
            f.seek(0, 2)
            f.seek(max(0, f.tell() - 4096))
            found = EPISODE_LINE.findall(f.read())
    except OSError:
        return None
    return (int(found[-1][0]), int(found[-1][1])) if found else None


def status_line(jobs: list[Job]) -> str:
    """One line: the share of expected job time done, and each training job in flight."""
    total = sum(j.minutes for j in jobs) or 1.0
    done, running = 0.0, []
    for job in jobs:
        if job.done.exists():
            done += job.minutes
            continue
        seen = _episode(job.log) if job.log is not None else None
        if seen and seen[0] < seen[1]:
            done += job.minutes * seen[0] / seen[1]
            running.append(f"{job.label} {seen[0]}/{seen[1]}")
    finished = sum(j.done.exists() for j in jobs)
    line = (f"auv-search-bench progress: {100 * done / total:.0f}% of the expected {total / 60:.1f} h of job time "
            f"({finished} of {len(jobs)} training and evaluation jobs finished)")
    if running:
        line += "; training: " + ", ".join(sorted(set(running))[:6]) + (" ..." if len(set(running)) > 6 else "")
    return line


def report_periodically(jobs: list[Job], minutes: float, stream=sys.stderr) -> threading.Thread:
    """Print :func:`status_line` now and every ``minutes`` from a daemon thread (it ends with the run)."""

    def loop() -> None:  # at once (a resumed run starts part-way), then every `minutes`
        while True:
            print(status_line(jobs), file=stream, flush=True)
            time.sleep(minutes * 60)

    thread = threading.Thread(target=loop, name="auv-progress", daemon=True)
    thread.start()
    return thread


def main(argv: list[str] | None = None) -> None:
    import argparse

    parser = argparse.ArgumentParser(prog="auv-bench progress", description="Where a pipeline run is, weighted "
                                     "by each job's expected time (from the files it has written).")
    parser.add_argument("--configfile", nargs="*", default=[],
                        help="the run's --configfile files, in the order given to snakemake (each merged over "
                             "config/config.yaml and the ones before, as Snakemake merges them)")
    parser.add_argument("--directory", type=Path, default=ROOT, help="the pipeline's working directory, where "
                        "config/ and results/ are (default: this checkout's root, wherever the command runs)")
    args = parser.parse_args(argv)
    root = args.directory.resolve()
    print(status_line(pipeline_jobs(_merged(args.configfile, root), root)))


def _merged(paths: list[str], root: Path = ROOT):
    """The config Snakemake runs: config/config.yaml, each file merged over it as ``--configfile`` merges
    (a relative path is read from the current folder, else from ``root``); a file that is missing or
    not YAML is refused in one line."""
    import yaml

    from runner.pipeline_config import PipelineConfig, merge_configs

    def where(p: str | Path) -> Path:
        p = Path(p)
        return p if p.is_absolute() or p.exists() else root / p

    layers = [root / "config" / "config.yaml", *map(where, paths)]
    mappings = []
    for path in layers:
        try:
            mappings.append(yaml.safe_load(path.read_text()) or {})
        except OSError as err:
            raise SystemExit(f"auv-bench progress: {path}: {err.strerror.lower() if err.strerror else err}") from None
        except yaml.YAMLError as err:
            raise SystemExit(f"auv-bench progress: {path}: not YAML ({str(err).splitlines()[0]})") from None
    try:
        return PipelineConfig.from_mapping(merge_configs(*mappings))
    except ValueError as err:
        raise SystemExit(f"auv-bench progress: {err}") from None


if __name__ == "__main__":
    main()
