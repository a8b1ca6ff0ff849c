"""A rerun of one stored headline run against what the store holds: every number of its curve
(wall times aside) and of its final and best-on-validation test episodes, identical or not.

    python studies/headline/retrace.py RESULTS METHOD SEED     # RESULTS: a tree's results/headline

Used to check that a run stored in several sessions (resumed from its checkpoints) is the run an
uninterrupted session computes, on its CPU kind (or under that kind's kernel settings).
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

import numpy as np
import pandas as pd

HERE = Path(__file__).resolve().parent
sys.path.insert(0, str(HERE.parents[1]))
from studies.headline.run import ARM_A, Run, held, stored  # noqa: E402


def identical(a: Path, b: Path) -> tuple[bool, int]:
    """Whether two result tables hold the same numbers (wall times aside), and their rows."""
    x, y = pd.read_csv(a), pd.read_csv(b)
    cols = [c for c in x.select_dtypes("number").columns if c in y.columns and c != "wall_s"]
    u, v = x[cols].to_numpy(float), y[cols].to_numpy(float)
    return x.shape == y.shape and bool(((u == v) | (np.isnan(u) & np.isnan(v))).all()), len(x)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("results", type=Path)
    ap.add_argument("method")
    ap.add_argument("seed", type=int)
    args = ap.parse_args()
    run = Run(ARM_A, args.method, args.seed)
    store = HERE / "runs"
    if not held(store, run):
        raise SystemExit(f"{stored(store, run)}: not stored")
    folder, where = stored(store, run), f"method~{args.method}/scenario~default/seed~{args.seed}"
    for name, rerun in (("curve.csv", f"train/{where}/curve.csv"), ("final_episodes.csv", f"eval/{where}/episodes.csv"),
                        ("best_episodes.csv", f"eval_best/{where}/episodes.csv")):
        same, rows = identical(args.results / rerun, folder / name)
        print(f"{name}: {rows} rows, {'identical' if same else 'DIFFER'}")


if __name__ == "__main__":
    main()
