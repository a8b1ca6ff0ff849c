"""Rows of the budget study side by side: does a change make each learner keep what it learned?

Each row is a committed budget report (``budget_stability.csv``, ``budget_test.csv``, written by
``analysis.budget``) of the same learners and training seeds at one setting. Usage::

    python studies/budget/compare_rows.py studies/budget/historical_v1/budget studies/budget/historical_v1/budget_lr [...]
    python studies/budget/compare_rows.py --curves .study/results/budget .study2/results/budget_lr
    python studies/budget/compare_rows.py --retrace .study2/results/budget_lr .study5/results/budget_lr_avg
    python studies/budget/compare_rows.py --retrace --evaluations studies/budget/historical_v1/budget_lr_avg results/budget_lr_avg

The second form reads the runs' validation curves (``train/*/curve.csv``) of a row still
running: its finished runs beside the base row's same seeds (no test-seed figures yet). The
third checks that a row whose change leaves learning alone (``policy_average``) learns exactly
what the base row learned: every training column of each run's curve (returns, losses, Q,
the training episodes' metrics; not the evaluations, not the wall time), finished or as far
as its last checkpoint (``checkpoints/<row>/`` beside the results folder), against the base
row's run of the same learner and seed over their common episodes. Either folder may be a
committed report instead, whose ``budget_curves.csv.gz`` holds its runs' curves; with
``--evaluations`` the periodic evaluations count too, which is how a rerun from a fresh clone
(the same config, any subset of its runs) is checked against the committed row. A base report
from before reports kept their curves (the first two rows') is compared on what it kept: its
behaviour table's learning columns over the last 50 episodes (Q, the returns collected,
their difference, saturation), recomputed from the row's curves and compared exactly.

Prints, per learner and row: the stability bar on the validation curves (the mean over seeds
of the last evaluation's f1 over the mean of each seed's best), each seed's last / best, the
final policies' f1 and f2 on the test seeds, and the change of each seed's last f1 against the
first row (the same seeds, so the pairs are the seeds' own).
"""

from __future__ import annotations

import argparse
import functools
from pathlib import Path

import numpy as np
import pandas as pd

from studies.budget.report import LATE_EPISODES, behaviour_table
from runner.cpu_kind import recorded as cpu_kind
from studies.budget.budget_runs import CURVES_FILE, recorded_provenance

BAR = 0.95  # the stability bar: the last evaluation at least 0.95 of the best, mean over seeds


def rows(folders: list[Path]) -> str:
    stab = {f.name: pd.read_csv(f / "budget_stability.csv") for f in folders}
    test = {f.name: pd.read_csv(f / "budget_test.csv") for f in folders}
    first = folders[0].name
    lines = ["| learner | row | mean best f1 | mean last f1 | last / best | bar | per seed last / best "
             "| last f1 change per seed (vs " + first + ") | test f1, final | test f2, final |",
             "|---|---|---|---|---|---|---|---|---|---|"]
    for method in sorted(stab[first].method.unique()):
        base = stab[first][stab[first].method == method].set_index("seed")
        for name in stab:
            s = stab[name][stab[name].method == method].set_index("seed")
            if s.empty:  # a row over a subset of the learners
                continue
            ratio = s.last_f1.mean() / s.best_f1.mean()
            change = " ".join(f"{d:+.3f}" for d in (s.last_f1 - base.last_f1.reindex(s.index)))
            t = test[name][(test[name].method == method) & (test[name].policy == "final")]
            tested = (f"{t.exploration_rate.iloc[0]:.3f} | {t.uncertainty.iloc[0]:.1f}" if len(t)
                      else "- | -")  # runs carried without their test episodes
            lines.append(
                f"| {method} | {name} | {s.best_f1.mean():.3f} | {s.last_f1.mean():.3f} | {ratio:.3f} | "
                f"{'holds' if ratio >= BAR else 'fails'} | {' '.join(f'{r:.3f}' for r in s.last_over_best)} | "
                f"{change if name != first else ''} | {tested} |")
    lines += ["", "Over the learners (each learner's mean over its seeds, then the mean over learners; the "
              "figures the budget rows' decision rules read):", "",
              "| row | learners | runs | mean over learners: last / best | mean last f1 |", "|---|---|---|---|---|"]
    for name, frame in stab.items():
        per = frame.groupby("method").agg(best=("best_f1", "mean"), last=("last_f1", "mean"))
        lines.append(f"| {name} | {', '.join(per.index)} | {len(frame)} | {(per['last'] / per.best).mean():.3f} | "
                     f"{per['last'].mean():.3f} |")
    return "\n".join(lines)


def _best_last(curve: Path) -> tuple[float, float] | None:
    """A finished run's best and last evaluated f1 on the validation seeds (None if unfinished)."""
    frame = pd.read_csv(curve)
    f1 = frame.eval_exploration_rate.dropna()
    return (float(f1.max()), float(f1.iloc[-1])) if len(f1) else None


def rows_from_curves(base: Path, row: Path) -> str:
    """The finished runs of ``row`` (results folders) beside ``base``'s runs of the same seeds."""
    runs: dict[str, dict[int, tuple[tuple[float, float], tuple[float, float]]]] = {}
    for curve in sorted((row / "train").glob("method~*/scenario~default/seed~*/curve.csv")):
        method, seed = curve.parts[-4].split("~")[1], int(curve.parts[-2].split("~")[1])
        other = base / "train" / curve.parts[-4] / curve.parts[-3] / curve.parts[-2] / "curve.csv"
        got, ref = _best_last(curve), _best_last(other)
        if got and ref:
            runs.setdefault(method, {})[seed] = (got, ref)
    lines = [f"| learner | seeds | {row.name}: per seed best / last (last / best) | mean best | mean last | last / best "
             f"| {base.name}, the same seeds: mean last | last / best |", "|---|---|---|---|---|---|---|---|"]
    ratios, base_ratios, lasts, base_lasts = [], [], [], []
    for method, seeds in sorted(runs.items()):
        best = sum(g[0] for g, _ in seeds.values()) / len(seeds)
        last = sum(g[1] for g, _ in seeds.values()) / len(seeds)
        ref_best = sum(r[0] for _, r in seeds.values()) / len(seeds)
        ref_last = sum(r[1] for _, r in seeds.values()) / len(seeds)
        per = ", ".join(f"{k}: {g[0]:.3f} / {g[1]:.3f} ({g[1] / g[0]:.3f})" for k, (g, _) in sorted(seeds.items()))
        lines.append(f"| {method} | {len(seeds)} ({', '.join(map(str, sorted(seeds)))}) | {per} | {best:.3f} | "
                     f"{last:.3f} | {last / best:.3f} | {ref_last:.3f} | {ref_last / ref_best:.3f} |")
        ratios.append(last / best)
        base_ratios.append(ref_last / ref_best)
        lasts += [g[1] for g, _ in seeds.values()]
        base_lasts += [r[1] for _, r in seeds.values()]
    if ratios:
        lines += ["", f"Over the {len(lasts)} runs: the mean over learners of last / best {sum(ratios) / len(ratios):.3f} "
                  f"({base.name}: {sum(base_ratios) / len(base_ratios):.3f}); the mean last f1 "
                  f"{sum(lasts) / len(lasts):.3f} ({sum(base_lasts) / len(base_lasts):.3f})."]
    return "\n".join(lines)


@functools.lru_cache(maxsize=None)  # read once per folder, not once per run (callers only filter it)
def _report_curves(folder: Path) -> pd.DataFrame | None:
    path = folder / CURVES_FILE
    return pd.read_csv(path) if path.exists() else None


def _runs(folder: Path) -> set[tuple[str, int]]:
    """The (learner, seed) runs of a results folder (started ones) or of a committed report."""
    committed = _report_curves(folder)
    if committed is not None:
        return {(str(m), int(s)) for m, s in committed[["method", "seed"]].drop_duplicates().itertuples(index=False)}
    return {(p.parts[-3].split("~")[1], int(p.parts[-1].split("~")[1]))
            for p in (folder / "train").glob("method~*/scenario~default/seed~*")}


def _training_curve(results: Path, method: str, seed: int) -> pd.DataFrame | None:
    """A run's curve: a committed report's rows for it, its ``curve.csv`` when finished, else its
    last checkpoint's."""
    committed = _report_curves(results)
    if committed is not None:
        run = committed[(committed.method == method) & (committed.seed == seed)]
        return run.sort_values("episode").reset_index(drop=True) if len(run) else None
    curve = results / "train" / f"method~{method}" / "scenario~default" / f"seed~{seed}" / "curve.csv"
    if curve.exists():
        return pd.read_csv(curve)
    checkpoints = sorted((results.parent.parent / "checkpoints" / results.name / method / "default" /
                          f"seed{seed}").glob("checkpoint-*.pt"))
    if not checkpoints:
        return None
    from runner.files import load_checkpoint

    return pd.DataFrame(load_checkpoint(checkpoints[-1])["curves"][0])


LEARNING = ("q", "collected", "q_bias", "saturation")  # the behaviour table's columns that learning alone sets


def _report_behaviour(folder: Path) -> pd.DataFrame | None:
    """A committed report's behaviour table, where the report keeps no curves."""
    path = folder / "budget_behaviour.csv"
    return pd.read_csv(path) if _report_curves(folder) is None and path.exists() else None


def _behaviour_verdict(curve: pd.DataFrame, behaviour: pd.DataFrame, method: str, seed: int, episodes: int) -> str:
    """Against a report that kept only its behaviour table: the run's critic and actions over
    the last episodes (Q, the returns collected, their difference, saturation), exactly; a run
    short of the base's ``episodes`` has no last episodes to compare yet."""
    ref = behaviour[(behaviour.method == method) & (behaviour.seed == seed)]
    if ref.empty:
        return "no base run"
    if len(curve) < episodes:
        return f"not finished: {len(curve)} of {episodes} episodes (the base keeps no curves to compare them with)"
    got = behaviour_table(curve.assign(method=method, scenario="default"), late=LATE_EPISODES)
    differ = [c for c in LEARNING if got[c].iloc[0] != ref[c].iloc[0]]
    verdict = f"differ in {', '.join(differ)}" if differ else "identical"
    return f"{verdict}: {', '.join(LEARNING)} over the last {LATE_EPISODES} episodes (the base keeps no curves)"


def _cpu_note(base: Path, row: Path, method: str, seed: int) -> str:
    """Why two runs of the same settings may differ: the CPU kinds that computed them."""
    mine, theirs = (cpu_kind(recorded_provenance(f, method, seed)) for f in (row, base))
    if mine and theirs:
        return "" if mine == theirs else f"; computed on {mine}, the base on {theirs}: float kernels differ"
    return f"; the {'base' if mine else 'row'}'s CPU kind is not recorded" if mine or theirs else ""


def retrace(base: Path, row: Path, evaluations: bool = False) -> str:
    """Per run of ``row``: are its training columns (with ``evaluations``, its evaluations too)
    those of ``base``'s run, episode for episode?"""
    what = "training and evaluation columns" if evaluations else "training columns"
    lines = [f"| learner | seed | episodes compared | {what} of {row.name} against {base.name} |",
             "|---|---|---|---|"]
    behaviour = _report_behaviour(base)
    episodes = int(pd.read_csv(base / "budget_stability.csv").last_episode.max()) if behaviour is not None else 0
    for method, seed in sorted(_runs(row)):
        got, ref = _training_curve(row, method, seed), _training_curve(base, method, seed)
        if got is not None and ref is None and behaviour is not None:  # a report from before curves were kept
            verdict = _behaviour_verdict(got, behaviour, method, seed, episodes)
            verdict += _cpu_note(base, row, method, seed) if verdict.startswith("differ") else ""
            lines.append(f"| {method} | {seed} | {LATE_EPISODES} | {verdict} |")
            continue
        if got is None or ref is None:
            lines.append(f"| {method} | {seed} | 0 | {'no run yet' if got is None else 'no base run'} |")
            continue
        n = min(len(got), len(ref))
        columns = [c for c in got.columns if c in ref.columns and (evaluations or not c.startswith("eval_"))
                   and c not in ("wall_s", "method", "seed")]
        differ = [c for c in columns if not np.array_equal(got[c].iloc[:n].to_numpy(float),
                                                          ref[c].iloc[:n].to_numpy(float), equal_nan=True)]
        if differ:
            first = min(int(np.flatnonzero(~np.isclose(got[c].iloc[:n], ref[c].iloc[:n], rtol=0, atol=0,
                                                       equal_nan=True))[0]) for c in differ)
            verdict = f"differ from episode {first} ({', '.join(differ[:4])}{', ...' if len(differ) > 4 else ''})"
            verdict += _cpu_note(base, row, method, seed)
        else:
            verdict = f"identical ({len(columns)} columns)"
        lines.append(f"| {method} | {seed} | {n} | {verdict} |")
    return "\n".join(lines)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("reports", nargs="+", type=Path, help="committed budget report folders, the first the base; "
                        "with --curves, two results folders: the base row's and the row's")
    parser.add_argument("--curves", action="store_true", help="read the runs' validation curves (a row still running)")
    parser.add_argument("--retrace", action="store_true", help="two results or committed report folders: does the "
                        "row's learning retrace the base row's exactly?")
    parser.add_argument("--evaluations", action="store_true", help="with --retrace: the periodic evaluations must "
                        "match too (a rerun of the same row)")
    args = parser.parse_args()
    if args.retrace:
        if len(args.reports) != 2:
            parser.error("--retrace takes two results or report folders: the base row's and the row's")
        print(retrace(*args.reports, evaluations=args.evaluations))
    elif args.curves:
        if len(args.reports) != 2:
            parser.error("--curves takes two results folders: the base row's and the row's")
        print(rows_from_curves(*args.reports))
    else:
        print(rows(args.reports))


if __name__ == "__main__":
    main()
