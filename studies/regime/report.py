"""The regime study's report (studies/regime/PROTOCOL.md), computed from the stored runs alone.

    python studies/regime/report.py        # writes studies/regime/report/ (report.md, factorial.csv)

Every stored run's hashes are checked before it is read (studies/driver.py). An arm's verdicts,
and the factorial's selection, are computed only once every run of the arm is stored (PROTOCOL.md,
section 7); before that the report lists what is stored, and the factorial's cells with the seeds
they have, as descriptive figures.
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

import pandas as pd

HERE = Path(__file__).resolve().parent
sys.path.insert(0, str(HERE.parents[1]))
from runner import manifest  # noqa: E402
from runner.files import atomic_write_bytes, write_table  # noqa: E402
from studies import driver  # noqa: E402
from studies.regime import run as plan  # noqa: E402
from studies.regime import selection  # noqa: E402

ARMS = {"regime_factorial": "F: the factorial on the strict reading", "regime_confirm": "F': its confirmation",
        "regime_long": "L: toward the paper's regime", "regime": "G: the grids"}


def status(store: Path) -> pd.DataFrame:
    """Runs stored of each arm's queue (the confirmation's runs counted once its cells are chosen)."""
    queue = plan.queue(store)
    rows = []
    for arm, title in ARMS.items():
        runs = [r for r in queue if r.name == arm]
        rows.append({"arm": title, "stored": sum(driver.held(store, r) for r in runs), "runs": len(runs)})
    return pd.DataFrame(rows)


def factorial_cells(store: Path) -> tuple[pd.DataFrame, float | None]:
    """One row per stored factorial learner run: its cell, seed, validation f1 of the final policy
    (20 validation episodes), turn-limit share of its last periodic evaluation and return; and
    random's f1 on the same episodes (None until stored)."""
    runs = plan.factorial_runs()
    rand = next(r for r in runs if r.method == "random")
    random_f1 = (pd.read_csv(driver.stored(store, rand) / "final_episodes.csv").exploration_rate.mean()
                 if driver.held(store, rand) else None)
    rows = []
    for r in runs:
        if not r.trained or not driver.held(store, r):
            continue
        folder = driver.stored(store, r)
        final = pd.read_csv(folder / "final_episodes.csv")
        curve = pd.read_csv(folder / "curve.csv").dropna(subset=["eval_exploration_rate"])
        learner = "per_cmaddpg" if r.method.startswith("per_cmaddpg") else "maddpg"
        rows.append({"learner": learner, "cell": r.method, "keys_set": " + ".join(selection.keys_set(r.method))
                     or "(none)", "seed": r.seed, "validation_f1": final.exploration_rate.mean(),
                     "turn_limit_share": curve.eval_turn_limit_share.iloc[-1],
                     "validation_return": final.team_return.mean()})
    return pd.DataFrame(rows), random_f1


def factorial_lines(cells: pd.DataFrame, random_f1: float | None, complete: bool, store: Path) -> list[str]:
    """The factorial's table: each cell's seeds, their mean, and (once the arm is whole) the rule's reading."""
    md = ["## Arm F: the factorial on the strict reading", "",
          "Each cell's final policy on the 20 validation episodes (f1), and the share of its actions at the turn "
          "limit in its last periodic evaluation; a cell **learns** when its 3 seeds' mean f1 is at least "
          f"random's + {selection.LEARNS_BY} and its mean turn-limit share below {selection.CIRCLING} "
          "(PROTOCOL.md, section 5.1)."
          + (f" Random's f1 on these episodes: {random_f1:.3f}." if random_f1 is not None else ""), ""]
    if cells.empty:
        return md + ["No factorial run is stored yet.", ""]
    grouped = cells.groupby(["learner", "cell", "keys_set"], sort=False).agg(
        seeds=("seed", lambda s: " ".join(map(str, sorted(s)))), f1_seeds=("validation_f1", lambda v: " ".join(
            f"{x:.3f}" for x in v)), f1=("validation_f1", "mean"), turn=("turn_limit_share", "mean"),
        ret=("validation_return", "mean")).reset_index()
    lines = ["| learner | keys set | seeds | f1 per seed | mean f1 | turn-limit share | return |", "|---|---|---|---|---|---|---|"]
    lines += [f"| {r.learner} | {r.keys_set} | {r.seeds} | {r.f1_seeds} | {r.f1:.3f} | {r.turn:.2f} | {r.ret:.0f} |"
              for r in grouped.itertuples()]
    md += lines + [""]
    if not complete:
        return md + ["**Interim**: the arm is not whole, so no cell is read by the rule and none is chosen; these "
                     "figures are descriptive.", ""]
    table = selection.cell_table(lambda cell, seed: driver.stored(store, driver.Run(
        "regime_factorial", plan.FACTORIAL, cell, seed)), random_f1)
    chosen = selection.choose(table)
    md += ["By the rule: " + "; ".join(f"{learner} {'learns in ' + cell if cell else 'learns in no cell'}"
                                        for learner, cell in chosen.items()) + ".", ""]
    return md


def main(argv: list[str] | None = None) -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--store", type=Path, default=HERE / "runs")
    ap.add_argument("--out", type=Path, default=HERE / "report")
    args = ap.parse_args(argv)
    store = args.store.resolve()
    arms = status(store)
    cells, random_f1 = factorial_cells(store)
    complete = bool(arms.stored.iloc[0] == arms.runs.iloc[0])
    args.out.mkdir(parents=True, exist_ok=True)
    write_table(args.out / "factorial.csv", cells)
    md = ["# The regime study's report", "",
          "Computed from `studies/regime/runs/` alone (`python studies/regime/report.py`); env `auv_search_v2`, "
          "portable numerics (the AVX2 kind's bits on every x86-64 machine with AVX2).", "",
          "## Where the study is", "", arms.to_markdown(index=False), "",
          "An arm's verdicts are computed once all its runs are stored (PROTOCOL.md, section 7).", "",
          *factorial_lines(cells, random_f1, complete, store)]
    atomic_write_bytes(args.out / "report.md", "\n".join(md).encode())
    manifest.write(args.out)  # the folder is read only whole (runner/manifest.py)
    print(f"wrote {args.out / 'report.md'}")


if __name__ == "__main__":
    main()
