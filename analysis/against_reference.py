"""A run's report against the committed reference report of the same config name.

Runs are bit-identical only on the same CPU kind at the same thread count (torch picks its
float kernels by instruction set, and training amplifies the last bit); on another machine,
or after a change to the code, a rerun reproduces the reference statistically or not at all.
The comparison says which, number by number: identical, within the reference's 95%
interval, or with an overlapping interval. The pipeline's report carries it for its own
config's reference; for any two report folders::

    auv-bench compare-reference [--run reports/default] [--reference reports/reference/default]
                                [--metrics exploration_rate uncertainty targets_detected] [--out FILE.md]

Reports of two env versions are never compared; a CPU kind that differs is said.
"""

from __future__ import annotations

import argparse
from pathlib import Path

import numpy as np
import pandas as pd

from runner.manifest import verify

KEY = ["method", "scenario", "metric"]
METRICS = ["exploration_rate", "uncertainty", "targets_detected"]
REFERENCE_ROOT = Path(__file__).resolve().parents[1] / "reports" / "reference"


def compare(run: pd.DataFrame, reference: pd.DataFrame, metrics: list[str]) -> pd.DataFrame:
    """One row per method x scenario x metric present in both summaries."""
    cols = KEY + ["mean", "ci_low", "ci_high", "n"]
    both = run[run.metric.isin(metrics)][cols].merge(reference[reference.metric.isin(metrics)][cols], on=KEY,
                                                     suffixes=("_run", "_ref"))
    both["identical"] = np.isclose(both.mean_run, both.mean_ref, rtol=0, atol=1e-12)
    # a reference without an interval (one run) is met only by the identical value
    both["within_reference_ci"] = both.identical | ((both.mean_run >= both.ci_low_ref)
                                                    & (both.mean_run <= both.ci_high_ref))
    both["intervals_overlap"] = (both.ci_low_run <= both.ci_high_ref) & (both.ci_low_ref <= both.ci_high_run)
    return both[KEY + ["mean_ref", "ci_low_ref", "ci_high_ref", "n_ref", "mean_run", "ci_low_run", "ci_high_run",
                       "n_run", "identical", "within_reference_ci", "intervals_overlap"]]


def counts_line(table: pd.DataFrame) -> str:
    n = len(table)
    return (f"{int(table.identical.sum())}/{n} identical, {int(table.within_reference_ci.sum())}/{n} within the"
            f" reference's 95% interval, {int(table.intervals_overlap.sum())}/{n} with overlapping intervals")


RUN_INFO = "run_info.json"  # a report's env version, CPU kind and commit (analysis.report writes it)


def run_info(folder: Path) -> dict:
    """A report folder's env version, CPU kind and commit; ``{}`` for a report made before
    reports recorded them (those are auv_search_v1's)."""
    import json

    path = Path(folder) / RUN_INFO
    return json.loads(path.read_text()) if path.is_file() else {}


def reference_lines(summary: pd.DataFrame, name: str, out: Path, root: Path = REFERENCE_ROOT,
                    info: dict | None = None) -> list[str]:
    """The report's section on how this run differs from ``root/<name>``, the committed
    reference of its config (nothing when there is none, or when the report is that folder).
    A reference of another env version is not compared: the section says so, loudly; one of
    another CPU kind is compared, and the section says that it cannot be identical."""
    ref_dir = root / name
    if not (ref_dir / "summary.csv").is_file() or ref_dir.resolve() == Path(out).resolve():
        return []
    shown = f"reports/reference/{name}" if root == REFERENCE_ROOT else str(ref_dir)
    verify(ref_dir, "committed reference")  # an edited reference is refused, not read as a rerun that differs
    info = info or {}
    ref = run_info(ref_dir)
    ours_env, ref_env = info.get("env_version", "unrecorded"), ref.get("env_version", "auv_search_v1 (unrecorded)")
    if ours_env != ref.get("env_version"):
        return ["## Against the committed reference", "",
                f"**Not compared: `{shown}` is `{ref_env}`, this run `{ours_env}`.** Results of two env versions "
                "are two tasks; no number of one is read against the other.", ""]
    table = compare(summary, pd.read_csv(ref_dir / "summary.csv"), METRICS)
    lines = ["## Against the committed reference", ""]
    if info.get("cpu_kind") != ref.get("cpu_kind"):
        lines += [f"The reference ran on {ref.get('cpu_kind', 'an unrecorded CPU kind')}, this run on "
                  f"{info.get('cpu_kind', 'an unrecorded CPU kind')}: float kernels differ between CPU kinds, so "
                  "no number can be identical; each should fall within the reference's interval.", ""]
    lines += [
             f"This run's f1, f2 and targets found beside `{shown}/summary.csv`, method by method and"
             " scenario by scenario (the same comparison as `auv-bench compare-reference`). On the"
             " reference's CPU kind, thread count and code a rerun is identical; elsewhere it should fall"
             " within the reference's intervals.", ""]
    if table.empty:
        return lines + ["The two reports share no method x scenario x metric.", ""]
    lines += [f"**{counts_line(table)}.**", ""]
    off = table[~table.within_reference_ci]
    if off.empty:
        return lines + ["Every number lies within the reference's 95% interval.", ""]
    return lines + ["Outside the reference's interval:", "", off.drop(columns=["identical"]).round(3).to_markdown(
        index=False), ""]


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--run", type=Path, default=Path("reports/default"))
    parser.add_argument("--reference", type=Path, default=Path("reports/reference/default"))
    parser.add_argument("--metrics", nargs="+", default=METRICS)
    parser.add_argument("--out", type=Path, help="also write the table as Markdown here")
    args = parser.parse_args()
    for folder in (args.run, args.reference):
        if not (folder / "summary.csv").is_file():
            raise SystemExit(f"{folder}: no summary.csv (a report folder of the pipeline)")
        verify(folder, "report folder")
    run, ref = run_info(args.run), run_info(args.reference)
    run_env, ref_env = run.get("env_version", "auv_search_v1 (unrecorded)"), ref.get("env_version", "auv_search_v1 (unrecorded)")
    if run_env != ref_env:
        raise SystemExit(f"not compared: {args.run} is {run_env}, {args.reference} {ref_env}; results of two env "
                         "versions are two tasks")
    if run.get("cpu_kind") != ref.get("cpu_kind"):
        print(f"note: {args.run} ran on {run.get('cpu_kind', 'an unrecorded CPU kind')}, {args.reference} on "
              f"{ref.get('cpu_kind', 'an unrecorded CPU kind')}: no number can be identical")
    table = compare(pd.read_csv(args.run / "summary.csv"), pd.read_csv(args.reference / "summary.csv"), args.metrics)
    if table.empty:
        raise SystemExit("the two reports share no method x scenario x metric")
    text = table.round(4).to_markdown(index=False)
    print(text)
    if args.out:
        args.out.write_text(text + "\n")
    print(counts_line(table))


if __name__ == "__main__":
    main()
