"""Run the regime study (studies/regime/PROTOCOL.md): every run in the protocol's order, two at a
time, each stored with its files' SHA-256 hashes and its policies, and committed as it finishes.

    python studies/regime/run.py --commit          # from the repository root, a fresh clone too

The runs are computed in a git worktree fixed at the study's commit (``.study-regime``, made where
missing; studies/driver.py); the store is ``studies/regime/runs/``. The confirmation arm's runs
are queued once the factorial's are stored: studies/regime/selection.py names its cells.
"""

from __future__ import annotations

import sys
from pathlib import Path

import pandas as pd

HERE = Path(__file__).resolve().parent
sys.path.insert(0, str(HERE.parents[1]))
from studies import driver  # noqa: E402
from studies.driver import HEURISTICS, Run  # noqa: E402
from studies.regime import selection  # noqa: E402

STUDY_COMMIT = "35c9513"  # every run's code: the commit of PROTOCOL.md's final text
BASE = ("studies/regime/config.yaml",)
FACTORIAL = (*BASE, "studies/regime/factorial.yaml")
CONFIRM = (*BASE, "studies/regime/confirm.yaml")
LONG = (*BASE, "studies/regime/long.yaml")
GRID_POINTS = ("default", "n_agents-3", "n_agents-9", "auv_speed-1", "auv_speed-3", "sonar_radius-100",
               "sonar_radius-300")
# auv-evaluate's flags for a snapshot policy: as the pipeline scores the final one (config.yaml)
TEST_EVAL = ("--episodes", "20", "--on", "test", "--first-episode", "100", "--numerics", "portable", "--threads", "1")


def factorial_runs() -> list[Run]:
    runs = [Run("regime_factorial", FACTORIAL, h, 0) for h in ("lawnmower", "random")]
    cells = [*selection.PER_CMADDPG_CELLS, *selection.MADDPG_CELLS]
    return runs + [Run("regime_factorial", FACTORIAL, c, s, best=False) for s in selection.SEEDS for c in cells]


def chosen_cells(store: Path) -> dict[str, str | None] | None:
    """The confirmation's cells by the protocol's rule, None until every factorial run is stored."""
    runs = factorial_runs()
    if not all(driver.held(store, r) for r in runs):
        return None
    random = Run("regime_factorial", FACTORIAL, "random", 0)
    random_f1 = pd.read_csv(driver.stored(store, random) / "final_episodes.csv").exploration_rate.mean()
    table = selection.cell_table(lambda cell, seed: driver.stored(store, Run("regime_factorial", FACTORIAL, cell, seed)),
                              random_f1)
    return selection.choose(table)


def confirm_runs(store: Path) -> list[Run]:
    chosen = chosen_cells(store)
    if chosen is None:
        return []
    runs = [Run("regime_confirm", CONFIRM, h, 0) for h in HEURISTICS]
    cells = [chosen[learner] for learner in ("per_cmaddpg", "maddpg") if chosen[learner]]
    return runs + [Run("regime_confirm", CONFIRM, c, s) for s in range(5) for c in cells]


def long_runs() -> list[Run]:
    runs = [Run("regime_long", LONG, h, 0) for h in HEURISTICS]
    return runs + [Run("regime_long", LONG, m, s, snapshots=(400,), eval_args=TEST_EVAL)
                   for s in range(10) for m in ("per_cmaddpg", "maddpg")]


def grid_runs() -> list[Run]:
    runs = [Run("regime", BASE, h, 0, scenario=p) for p in GRID_POINTS for h in HEURISTICS]
    return runs + [Run("regime", BASE, m, s, scenario=p) for s in range(5) for p in GRID_POINTS
                   for m in ("per_cmaddpg", "maddpg")]


def queue(store: Path) -> list[Run]:
    """PROTOCOL.md's order (section 7): the factorial, its confirmation, the long arm, the grids."""
    return [*factorial_runs(), *confirm_runs(store), *long_runs(), *grid_runs()]


def total() -> int:
    """Every run the protocol has: the confirmation counted at two cells (14 runs)."""
    return len(factorial_runs()) + len(HEURISTICS) + 10 + len(long_runs()) + len(grid_runs())


# PROTOCOL.md, section 8: minutes per training episode on a quiet core (the headline study's arm A at
# an update every 5 steps, AMD EPYC with AVX-512, plus 10% for the portable numerics); warm-up episodes
# (no updates) at 0.1 min; 9 AUVs cost 1.5 times 6, 3 AUVs half
PER_EPISODE = {"per_cmaddpg": 0.25, "maddpg": 0.09}
FLEET = {"n_agents-3": 0.5, "n_agents-9": 1.5}


def prior_minutes(run: Run) -> float:
    base = "per_cmaddpg" if run.method.startswith("per_cmaddpg") else "maddpg"
    episodes, warmup = {"regime_factorial": (50, 5), "regime_long": (600, 100)}.get(run.name, (200, 5))
    return ((episodes - warmup) * PER_EPISODE[base] + warmup * 0.1) * FLEET.get(run.scenario, 1.0)


STUDY = driver.Study(name="regime", commit=STUDY_COMMIT, store=HERE / "runs", queue=queue, total=total,
                     prior=prior_minutes)

if __name__ == "__main__":
    driver.main(STUDY)
