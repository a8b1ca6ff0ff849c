"""The budget study's runs: from the results folder, or carried from a committed report.

A row of the study (12 training runs, hours each on two cores) outlasts a session, and a
session's machine need not keep the ignored results folder for the next. So a budget report
keeps, beside its tables, everything its tables are computed from: every run's curve
(``budget_curves.csv.gz``), every test episode of the final and best-on-validation policies
and of the heuristics (``budget_episodes.csv.gz``), the settings the runs were trained with
(``budget_config.yaml``) and each run's commit and CPU kind (``budget_provenance.csv``). A
later session then trains only the runs the committed report lacks, and writes the report
again from its own runs and the carried ones (``python studies/budget/report.py ... --carry
reports/reference/<row>``, or the pipeline's ``carry`` key). On the CPU kind that computed it
a carried run is bit for bit what a rerun gives (``studies/budget/compare_rows.py --retrace``
checks it, episode for episode); on another kind it is the same method, settings and seed,
not the same bits, and the report says so. With ``--partial`` a run found nowhere is left out
and the report names it, instead of failing.
"""

from __future__ import annotations

import json
from dataclasses import dataclass, field
from pathlib import Path

import pandas as pd
import yaml

from analysis.aggregate import ResultError, read_result
from analysis.result_columns import CURVE_REQUIRED, EPISODE_COLUMNS
from runner.manifest import verify
from runner.pipeline_config import LEARNERS, PipelineConfig

CURVES_FILE = "budget_curves.csv.gz"
EPISODES_FILE = "budget_episodes.csv.gz"
CONFIG_FILE = "budget_config.yaml"
PROVENANCE_FILE = "budget_provenance.csv"  # per run: the commit and the CPU kind it was computed on
PROVENANCE = ("git_commit", "cpu_model", "torch_cpu_capability", "numpy_simd", "threads")
# The settings a run is computed from: a report is carried only into a row that shares them.
RUN_KEYS = ("name", "scenario", "learner", "eval_episodes", "evaluate_on")
POLICIES = ("final", "best")  # eval/ and eval_best/; a heuristic has the final policy only

Run = tuple[str, int]


@dataclass
class StudyRuns:
    curves: pd.DataFrame                 # every learner run's curve.csv, default scenario
    final: pd.DataFrame                  # test episodes: final policies and heuristics
    best: pd.DataFrame                   # test episodes: best-on-validation policies
    expected: list[Run]                  # the config's runs on the default scenario
    carried: dict[Path, list[Run]] = field(default_factory=dict)  # report -> runs taken from it
    untested: list[Run] = field(default_factory=list)  # carried learner runs without test episodes
    missing: list[Run] = field(default_factory=list)   # runs in neither (a partial report)
    carried_job_s: dict[Path, float] = field(default_factory=dict)  # report -> its runs' training seconds
    provenance: list[dict] = field(default_factory=list)  # per run: method, seed and PROVENANCE (blank: unrecorded)

    def episodes(self) -> pd.DataFrame:
        """Every test episode, one row per method x seed x policy x episode, in a fixed order."""
        frames = [self.final.assign(policy="final"), self.best.assign(policy="best")]
        out = pd.concat([f for f in frames if len(f)], ignore_index=True)
        cols = ["policy", *[c for c in EPISODE_COLUMNS if c != "scenario"]]
        return out[cols].sort_values(["method", "seed", "policy", "episode"], kind="stable").reset_index(drop=True)


def _folder(results: Path, kind: str, method: str, seed: int) -> Path:
    return results / kind / f"method~{method}" / "scenario~default" / f"seed~{seed}"


def recorded_provenance(folder: Path, method: str, seed: int) -> dict:
    """A run's provenance record (PROVENANCE fields, blank where unrecorded), from a committed
    report's budget_provenance.csv or a results folder's provenance.json."""
    if (folder / PROVENANCE_FILE).exists():
        verify(folder, "committed budget report")
        return CommittedReport.provenance_of(pd.read_csv(folder / PROVENANCE_FILE, dtype=str, keep_default_na=False),
                                             method, seed)
    return _run_provenance(folder, method, seed)


def _run_provenance(results: Path, method: str, seed: int) -> dict:
    """Where a run of this results folder was computed: a learner's training run, a
    heuristic's evaluation (runner.provenance)."""
    path = _folder(results, "train" if method in LEARNERS else "eval", method, seed) / "provenance.json"
    try:
        record = json.loads(path.read_text())
    except (OSError, ValueError):
        record = {}
    numerics = record.get("numerics", {})
    return {"method": method, "seed": seed, "git_commit": record.get("git_commit", ""),
            "cpu_model": numerics.get("cpu_model", ""),
            "torch_cpu_capability": numerics.get("torch_cpu_capability", ""),
            "numpy_simd": " ".join(numerics.get("numpy_simd", [])), "threads": record.get("threads", "")}


def _from_results(cfg: PipelineConfig, results: Path, job: dict) -> dict[str, pd.DataFrame] | None:
    """The run's files in the results folder, or None when any is absent (not yet run here);
    a file that is there but truncated or of the wrong schema is an error, as in aggregate."""
    method, seed = job["method"], int(job["seed"])
    files = {"final": _folder(results, "eval", method, seed) / "episodes.csv"}
    if method in LEARNERS:
        files["best"] = _folder(results, "eval_best", method, seed) / "episodes.csv"
        files["curve"] = _folder(results, "train", method, seed) / "curve.csv"
    if not all(p.exists() for p in files.values()):
        return None
    out = {k: read_result(p, EPISODE_COLUMNS, cfg.eval_episodes, job) for k, p in files.items() if k != "curve"}
    if "curve" in files:
        curve = read_result(files["curve"], CURVE_REQUIRED)
        out["curve"] = curve.assign(method=method, scenario="default")
    return out


class CommittedReport:
    """A committed budget report's runs: its curves, and its test episodes where it kept them."""

    def __init__(self, folder: Path, cfg: PipelineConfig, raw: dict) -> None:
        self.folder = folder
        verify(folder, "carried budget report")  # an edited copy is refused, never carried into a report
        if not (folder / CURVES_FILE).exists():
            raise ResultError(f"--carry {folder}: no {CURVES_FILE} (not a budget report, or one from before "
                              "reports kept their curves)")
        self._check_settings(raw, cfg)
        self.curves = pd.read_csv(folder / CURVES_FILE).assign(scenario="default")
        path = folder / EPISODES_FILE
        self.episodes = pd.read_csv(path).assign(scenario="default") if path.exists() else None
        path = folder / PROVENANCE_FILE
        self.provenance = pd.read_csv(path, dtype=str, keep_default_na=False) if path.exists() else None

    def run_provenance(self, method: str, seed: int) -> dict:
        """The run's record in the report, blank where the report predates the record."""
        return self.provenance_of(self.provenance, method, seed)

    @staticmethod
    def provenance_of(table: pd.DataFrame | None, method: str, seed: int) -> dict:
        blank = {"method": method, "seed": seed, **{k: "" for k in PROVENANCE}}
        if table is None:
            return blank
        row = table[(table.method == method) & (table.seed == str(seed))]
        return {**blank, **row.iloc[0][list(PROVENANCE)].to_dict()} if len(row) else blank

    def _check_settings(self, raw: dict, cfg: PipelineConfig) -> None:
        path = self.folder / CONFIG_FILE
        if path.exists():
            theirs = yaml.safe_load(path.read_text())
            differ = [k for k in RUN_KEYS if theirs.get(k) != raw.get(k)]
            if differ:
                raise ResultError(f"--carry {self.folder}: its runs were trained with other settings "
                                  f"({', '.join(differ)} differ from the config's)")
            return
        title = (self.folder / "budget.md").read_text().splitlines()[0] if (self.folder / "budget.md").exists() else ""
        if title != f"# Budget study: `{cfg.name}`":  # a report from before it kept its config: the row's name
            raise ResultError(f"--carry {self.folder}: it is not a report of the row {cfg.name!r} ({title!r})")

    def run(self, cfg: PipelineConfig, job: dict) -> tuple[dict[str, pd.DataFrame], bool] | None:
        """The run's curve and test episodes; the flag says whether its test episodes were kept.
        None when the report does not hold the run."""
        method, seed = job["method"], int(job["seed"])
        out: dict[str, pd.DataFrame] = {}
        if method in LEARNERS:
            curve = self.curves[(self.curves.method == method) & (self.curves.seed == seed)]
            if curve.empty:
                return None
            out["curve"] = curve.reset_index(drop=True)
        mine = (self.episodes[(self.episodes.method == method) & (self.episodes.seed == seed)]
                if self.episodes is not None else pd.DataFrame())
        if mine.empty:  # a run the report itself carried without its test episodes, or one from before they were kept
            return (out, False) if out else None
        for policy in POLICIES[: 2 if method in LEARNERS else 1]:
            rows = mine[mine.policy == policy].drop(columns="policy").reset_index(drop=True)
            if len(rows) != cfg.eval_episodes:
                raise ResultError(f"--carry {self.folder}: {method} seed {seed} has {len(rows)} test episodes of "
                                  f"its {policy} policy, expected {cfg.eval_episodes}")
            out[policy] = rows
        return out, True


def held_runs(cfg: PipelineConfig, raw: dict, carry: list[Path]) -> set[Run]:
    """The config's runs that the ``carry`` reports hold in full (curve and test episodes): a
    session need not compute them again. A carried report of other settings fails here."""
    held: set[Run] = set()
    for folder in carry:
        report = CommittedReport(Path(folder), cfg, raw)
        for job in cfg.jobs():
            if job["scenario"] == "default":
                found = report.run(cfg, job)
                if found is not None and found[1]:
                    held.add((job["method"], int(job["seed"])))
    return held


def load_runs(cfg: PipelineConfig, raw: dict, results: Path, carry: list[Path] = (),
              partial: bool = False) -> StudyRuns:
    """Every run of the config on the default scenario: from ``results`` where its files are
    all there, else from the first ``carry`` report that holds it; else, with ``partial``,
    named as missing (without, an error naming it)."""
    reports = [CommittedReport(Path(c), cfg, raw) for c in carry]
    jobs = [j for j in cfg.jobs() if j["scenario"] == "default"]
    study = StudyRuns(pd.DataFrame(), pd.DataFrame(), pd.DataFrame(), [(j["method"], int(j["seed"])) for j in jobs])
    curves, final, best = [], [], []
    for job in jobs:
        key = (job["method"], int(job["seed"]))
        found, tested = _from_results(cfg, results, job), True
        record = _run_provenance(results, *key) if found is not None else None
        if found is None:
            for report in reports:
                held = report.run(cfg, job)
                if held is not None:
                    (found, tested) = held
                    record = report.run_provenance(*key)
                    study.carried.setdefault(report.folder, []).append(key)
                    if "curve" in found:
                        spent = study.carried_job_s.get(report.folder, 0.0)
                        study.carried_job_s[report.folder] = spent + float(found["curve"].wall_s.sum())
                    break
        if found is None:
            if not partial:
                raise ResultError(f"{key[0]} seed {key[1]}: no result files under {results}"
                                  + (f" and in no carried report ({', '.join(map(str, carry))})" if carry else "")
                                  + "; --partial writes the report without it")
            study.missing.append(key)
            continue
        study.provenance.append(record)
        if not tested:
            study.untested.append(key)
        curves += [found["curve"]] if "curve" in found else []
        final += [found["final"]] if "final" in found else []
        best += [found["best"]] if "best" in found else []
    if not curves:
        raise ResultError("no learner run was found: nothing to report")
    study.curves = pd.concat(curves, ignore_index=True)
    study.final = pd.concat(final, ignore_index=True) if final else pd.DataFrame(columns=list(EPISODE_COLUMNS))
    study.best = pd.concat(best, ignore_index=True) if best else pd.DataFrame(columns=list(EPISODE_COLUMNS))
    return study
