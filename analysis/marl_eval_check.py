"""Load the report's marl-eval exports with marl-eval's own pipeline and plot them, unedited.

Runs in an environment with marl-eval (its 0.0.4 pins pandas 1.4.4, which does not build on
Python 3.11, and it imports rliable.library, whose arch does not import under our pandas
3.1), so it needs a venv of its own beside the project's, built once:

    python3 -m venv .venv-marl-eval
    .venv-marl-eval/bin/pip install "pandas==2.2.3" "numpy<2.3" "arch==7.2.0" rliable==1.2.0 matplotlib \\
        seaborn scipy colorcet colorama tqdm jinja2 tabulate
    .venv-marl-eval/bin/pip install --no-deps id-marl-eval==0.0.4
    .venv-marl-eval/bin/python -m analysis.marl_eval_check reports/default [--out DIR]

For every ``marl_eval_<set>.json`` of the report it runs ``DiagnoseData``,
``data_process_pipeline`` and ``create_matrices_for_rliable``, then ``performance_profiles``,
``aggregate_scores`` and, for sets with periodic evaluations, ``sample_efficiency_curves`` and
``plot_single_task``, and writes the figures to ``--out``. It imports nothing of this project.
"""

from __future__ import annotations

import argparse
import json
from pathlib import Path

import matplotlib

matplotlib.use("Agg")

ENV = "auv_search"
METRIC = "exploration_rate"  # f1; marl-eval min-max normalises it across the set


def _save(figure, path: Path) -> None:
    """marl-eval's plotting functions return a Figure or an Axes."""
    (figure if hasattr(figure, "savefig") else figure.get_figure()).savefig(path)


def check(path: Path, out: Path) -> list[str]:
    from marl_eval.plotting_tools.plotting import (aggregate_scores, performance_profiles, plot_single_task,
                                                   sample_efficiency_curves)
    from marl_eval.utils.data_processing_utils import create_matrices_for_rliable, data_process_pipeline
    from marl_eval.utils.diagnose_data_errors import DiagnoseData

    raw = json.loads(path.read_text())
    diagnosis = DiagnoseData(raw).check_data()
    bad = {env: {k: v for k, v in checks.items() if v is False} for env, checks in diagnosis.items()}
    if any(bad.values()):
        raise ValueError(f"marl-eval's DiagnoseData fails: {bad}")
    processed = data_process_pipeline(raw_data=raw, metrics_to_normalize=[METRIC])
    comparison, efficiency = create_matrices_for_rliable(data_dictionary=processed, environment_name=ENV,
                                                         metrics_to_normalize=[METRIC])
    stem = path.stem
    written = []
    fig = performance_profiles(comparison, metric_name=METRIC, metrics_to_normalize=[METRIC])
    _save(fig, out / f"{stem}_performance_profiles.png")
    # its table goes beside the figures (by default marl-eval writes it into the working folder)
    fig, _, _ = aggregate_scores(comparison, metric_name=METRIC, metrics_to_normalize=[METRIC],
                                 tabular_results_file_path=str(out / f"{stem}_aggregated_score"))
    _save(fig, out / f"{stem}_aggregate_scores.png")
    written += [f"{stem}_performance_profiles.png", f"{stem}_aggregate_scores.png",
                f"{stem}_aggregated_score_{METRIC}.csv"]
    steps = {len(run) for task in raw[ENV].values() for algo in task.values() for run in algo.values()}
    if max(steps) > 2:  # periodic evaluations: a learning curve
        fig, _, _ = sample_efficiency_curves(efficiency, metric_name=METRIC, metrics_to_normalize=[METRIC])
        _save(fig, out / f"{stem}_sample_efficiency.png")
        task = sorted(raw[ENV])[0]
        fig = plot_single_task(processed_data=processed, environment_name=ENV, task_name=task, metric_name=METRIC,
                               metrics_to_normalize=[METRIC])
        _save(fig, out / f"{stem}_single_task_{task}.png")
        written += [f"{stem}_sample_efficiency.png", f"{stem}_single_task_{task}.png"]
    return written


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("report", type=Path, help="a report folder (holds marl_eval_<set>.json)")
    parser.add_argument("--out", type=Path, help="where the figures go (default: <report>/marl_eval_check)")
    args = parser.parse_args()
    out = args.out or args.report / "marl_eval_check"
    out.mkdir(parents=True, exist_ok=True)
    files = sorted(args.report.glob("marl_eval_*.json"))
    if not files:
        raise SystemExit(f"{args.report}: no marl_eval_<set>.json (a report of this suite)")
    failed = []
    for path in files:  # every file is checked and reported, whatever the others give
        try:
            print(f"{path.name}: ok, wrote {', '.join(check(path, out))}", flush=True)
        except Exception as error:  # noqa: BLE001 - marl-eval's own failure, reported per file
            failed.append(path.name)
            print(f"{path.name}: FAILED: {error}", flush=True)
    print(f"{len(files) - len(failed)} passed, {len(failed)} failed")
    if failed:
        raise SystemExit(1)


if __name__ == "__main__":
    main()
