"""Where a pipeline run is, weighted by each job's expected time: Snakemake's "N of M steps"
counts a 2-second scenario file as much as a 30-minute training job.

The Snakefile prints :func:`start_line` and starts :func:`report_periodically` at the start of
a run: every ``progress_minutes`` it prints one line, the share of the expected job time done
(finished jobs by their outputs, training jobs in flight by the last episode their log
reports), the time left, and the training jobs in flight with their episode. One estimate
serves both: runner/resources.py's, scaled by :func:`calibration` to this machine's kind where
its finished runs measure it. ``auv-bench progress --configfile FILE`` prints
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


def expected_minutes(cfg, method: str, scenario: str, methods=None, scenarios=None) -> float:
    """A training run's expected minutes on the machine runner/resources.py measured, one job per
    core: the MADDPG family's and a plug-in's (which trains on the same environment steps) from
    their step and update costs, an SB3 learner's from its episodes."""
    from benchmark.config import EnvConfig

    entry = (methods or cfg.method_registry())[method]
    env = EnvConfig.from_mapping({**(scenarios or cfg.all_scenarios())[scenario]["env"], **cfg.variant_env(method)})
    return entry.expected_minutes(env, {"learner": cfg.learner_keys(method), "ppo": dict(cfg.ppo)})


@dataclass(frozen=True)
class Calibration:
    """Measured over expected time of this machine kind's finished MADDPG-family runs: the factor
    every estimate is scaled by (1 where none is measured)."""

    factor: float = 1.0
    runs: int = 0
    kind: str = ""

    def describe(self) -> str:
        if not self.runs:
            return (f"not calibrated: no finished run of this machine's kind ({self.kind}) under results/ yet, so "
                    "the estimates are runner/resources.py's measured machine's")
        return (f"calibrated on {self.runs} finished run{'s' if self.runs != 1 else ''} of this machine's kind "
                f"({self.kind}): x{self.factor:.2f} the estimates of runner/resources.py")


def calibration(root: Path = Path("."), kind: str | None = None) -> Calibration:
    """:class:`Calibration` from every finished single-seed MADDPG-family run under ``root/results``
    whose provenance names this machine's kind (its label: model, torch level, numpy SIMD, OpenBLAS
    core, which set the speed) and whose job's ``benchmark:`` file says how long it took."""
    import json
    import statistics

    from algorithms.config import METHODS, LearnerConfig
    from benchmark.config import EnvConfig
    from runner.resources import expected_train_minutes

    if kind is None:
        from runner.cpu_kind import label

        kind = label()
    ratios = []
    for prov in sorted((root / "results").glob("*/train/method~*/scenario~*/seed~*/provenance.json")):
        try:
            data = json.loads(prov.read_text())
            if data["numerics"]["cpu_kind"].split(" #")[0] != kind or data["config"]["method"] not in METHODS:
                continue
            res = prov.parents[4]
            method, scenario, seed = (p.name.split("~", 1)[1] for p in (prov.parents[2], prov.parents[1], prov.parent))
            tsv = res / "benchmarks" / "train" / method / scenario / f"seed{seed}.tsv"
            measured = float(tsv.read_text().splitlines()[1].split("\t")[0]) / 60
            expected = expected_train_minutes(EnvConfig.from_mapping(data["config"]["env"]),
                                              LearnerConfig.from_mapping(data["config"]["learner"]))
        except (OSError, ValueError, KeyError, IndexError, TypeError):
            continue  # a run of another layout, a failed job's file: not a measurement
        ratios.append(measured / expected)
    return Calibration(statistics.median(ratios), len(ratios), kind) if ratios else Calibration(kind=kind)


def pipeline_jobs(cfg, root: Path = Path("."), scale: float = 1.0) -> list[Job]:
    """The training and evaluation jobs of a pipeline config, with their expected minutes
    (:func:`expected_minutes`, times ``scale``: a :class:`Calibration`'s factor)."""
    from runner.methods import LEARNERS

    res, logs = root / "results" / cfg.name, root / "logs" / cfg.name
    estimate: dict[tuple[str, str], float] = {}
    methods, scenarios = cfg.method_registry(), cfg.all_scenarios()

    def minutes(method: str, scenario: str) -> float:
        if (method, scenario) not in estimate:
            estimate[(method, scenario)] = expected_minutes(cfg, method, scenario, methods, scenarios) * scale
        return estimate[(method, scenario)]

    jobs: list[Job] = []
    trained = set(cfg.trained())
    for row in cfg.jobs():
        m, sc, seed = row["method"], row["scenario"], row["seed"]
        where = f"method~{m}/scenario~{sc}/seed~{seed}"
        if m in trained:
            log = logs / "train" / m / sc / ("seeds.log" if cfg.batch_seeds and cfg.base_method(m) in LEARNERS
                                             else f"seed{seed}.log")
            jobs.append(Job(f"{m} {sc} seed {seed}", minutes(m, sc), res / "train" / where / "curve.csv", log))
        jobs.append(Job(f"evaluate {m} {sc} seed {seed}", EVAL_MINUTES * scale, res / "eval" / where / "episodes.csv"))
    return jobs


def _left(minutes: float, cores: int) -> str:
    from runner.workflow import length

    return f"{length(minutes)} of job time left" + (f", {length(minutes / cores)} on {cores} cores" if cores > 1 else "")


def start_line(jobs: list[Job], cores: int, calibrated: Calibration) -> str:
    """What a run has to do, once: its jobs, their expected time and what it is calibrated on."""
    from runner.workflow import length

    total = sum(j.minutes for j in jobs)
    training = sum(j.log is not None for j in jobs)
    return (f"auv-search-bench: {len(jobs)} job{'s' if len(jobs) != 1 else ''} to run ({training} training), "
            f"expected {length(total)} of job time"
            + (f", {length(total / cores)} on {cores} cores" if cores > 1 else "")
            + f" ({calibrated.describe()}); finished jobs are skipped")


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


def status_line(jobs: list[Job], cores: int = 1) -> str:
    """One line: the share of expected job time done, the time left, and each training job in flight."""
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
            f"({finished} of {len(jobs)} training and evaluation jobs finished; {_left(total - done, cores)})")
    if running:
        line += "; training: " + ", ".join(sorted(set(running))[:6]) + (" ..." if len(set(running)) > 6 else "")
    return line


def report_periodically(jobs: list[Job], minutes: float, stream=sys.stderr, cores: int = 1) -> threading.Thread:
    """Print :func:`status_line` now and every ``minutes`` from a daemon thread (it ends with the run)."""

    def loop() -> None:  # at once (a resumed run starts part-way), then every `minutes`
        while True:
            print(status_line(jobs, cores), file=stream, flush=True)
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
    parser.add_argument("--cores", type=int, default=1, help="the run's --cores, for the time left on them")
    args = parser.parse_args(argv)
    root = args.directory.resolve()
    calibrated = calibration(root)
    print(status_line(pipeline_jobs(_merged(args.configfile, root), root, calibrated.factor), max(1, args.cores)))
    print(f"  estimates {calibrated.describe()}")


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
