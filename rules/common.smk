# The config as the rules need it (runner/workflow.py), and the run's start, end and error lines.

import shlex
import sys
from pathlib import Path

import yaml
from snakemake.utils import Paramspace

from runner.pipeline_config import PipelineConfig
from runner.workflow import Workflow, dry_run, pairs

PC = PipelineConfig.from_mapping(config)  # the same rules in Python, plus cross-field checks
PC.resolve_plugins()  # plug-ins' modules, classes and options: refused here, before any job runs
W = Workflow(PC)

NAME, RES, REP, CKPT, PY = W.name, W.res, W.rep, W.ckpt, W.py
SCENARIOS = W.scenarios
EVAL = Paramspace(W.jobs[["method", "scenario", "seed"]])
TRAIN = Paramspace(W.trained_jobs())

wildcard_constraints:
    scenario="[A-Za-z0-9_.=+-]+",
    seed=r"\d+",


TB = (lambda w: f"--tensorboard logs/{NAME}/tensorboard/{w.scenario}") if PC.tensorboard else (lambda w: "")


def _dag_outputs() -> set[str] | None:
    """Every output file of the jobs this run was asked for (its targets and what they need), so
    that a run of one target reports on that target alone; None where Snakemake does not say."""
    try:
        return {str(Path(f)) for job in workflow.dag.jobs for f in job.output}
    except AttributeError:
        return None


if dry_run() and TRAIN.dataframe.size and W.largest_asks():
    _runtime, _mem = W.largest_asks()
    print(f"auv-search-bench: the longest training job asks for {_runtime} min (max_job_minutes "
          f"{PC.max_job_minutes}: a longer run is resubmitted and resumes from its checkpoint) and at most "
          f"{_mem} MB; every job's resources: --workflow-profile none, or "
          "python -m tools.job_resources CONFIG", file=sys.stderr)


onstart:
    from runner.progress import calibration, pipeline_jobs, report_periodically, start_line

    _outputs = _dag_outputs()
    _cores = max(1, workflow.cores or 1)
    _calibrated = calibration()
    _jobs = [j for j in pipeline_jobs(PC, scale=_calibrated.factor) if _outputs is None or str(j.done) in _outputs]
    _pending = W.pending(_jobs, _outputs)
    if _pending:
        print(start_line(_pending, _cores, _calibrated) + ". A training job's progress: tail -f "
              f"logs/{NAME}/train/<method>/<scenario>/seed<k>.log", file=sys.stderr)
    if PC.progress_minutes > 0:
        report_periodically(_jobs, PC.progress_minutes, cores=_cores)
        print(f"auv-search-bench: a progress line every {PC.progress_minutes:g} min (progress_minutes), weighted by "
              "the jobs' expected time; Ctrl-C stops the run and its jobs, and the same command resumes it",
              file=sys.stderr)


onsuccess:
    _outputs = _dag_outputs()
    if _outputs is None or str(Path(f"{REP}/report.md")) in _outputs:
        print(f"auv-search-bench: the report is {REP}/report.md", file=sys.stderr)


onerror:
    # an interrupted or failed run: what is kept and how to go on, after Snakemake's own lines
    print(f"auv-search-bench: stopped before the report. Finished jobs are kept, and each training job keeps its "
          f"last checkpoint ({CKPT}/); the same command resumes (a failed job's reason is in its log under "
          f"logs/{NAME}/)", file=sys.stderr)


rule resolved_config:
    output:
        f"{RES}/pipeline_config.yaml",
    params:
        config=lambda w: yaml.safe_dump(dict(config), sort_keys=True),
    localrule: True
    run:
        with open(output[0], "w") as f:
            f.write(params.config)


rule scenario_file:
    output:
        f"{RES}/scenarios/{{scenario}}.yaml",
    params:
        env=lambda w: SCENARIOS[w.scenario]["env"],
    localrule: True
    run:
        with open(output[0], "w") as f:
            yaml.safe_dump(dict(params.env), f)
