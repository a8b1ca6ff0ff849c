"""The factorial's pre-registered selection (studies/regime/PROTOCOL.md, section 5.1): for each
learner, the cell that learns with the fewest keys set over the strict reading, from the stored
factorial runs alone. The driver queues the confirmation runs of the cells it names; the report
prints the same table.

A cell learns when, over its 3 seeds, the mean f1 of its final policy on the 20 validation
episodes is at least random's mean on the same episodes plus LEARNS_BY, and the mean share of
actions at the turn limit in its last periodic evaluation is below CIRCLING (a fleet that circles
at the turn limit has not learnt to search, whatever f1 its circles sweep).
"""

from __future__ import annotations

import re
from pathlib import Path

import pandas as pd

LEARNS_BY = 0.10
CIRCLING = 0.5
PER_CMADDPG_CELLS = ("per_cmaddpg", "per_cmaddpg_p1_r0_c0", "per_cmaddpg_p0_r1_c0", "per_cmaddpg_p0_r0_c1",
                     "per_cmaddpg_p1_r1_c0", "per_cmaddpg_p1_r0_c1", "per_cmaddpg_p0_r1_c1", "per_cmaddpg_p1_r1_c1")
MADDPG_CELLS = ("maddpg", "maddpg_p1_r0", "maddpg_p0_r1", "maddpg_p1_r1")
CELLS = {"per_cmaddpg": PER_CMADDPG_CELLS, "maddpg": MADDPG_CELLS}
SEEDS = (0, 1, 2)
KEYS = {"p": "obs_pose", "r": "policy_reg", "c": "critic_reads_obs"}


def keys_set(cell: str) -> tuple[str, ...]:
    """The keys a cell sets over the strict reading: its name's p/r/c digits that are 1."""
    return tuple(KEYS[k] for k, v in re.findall(r"_([prc])([01])(?=_|$)", cell) if v == "1")


def cell_table(folder_of, random_f1: float) -> pd.DataFrame:
    """One row per cell: its seeds' mean validation f1, turn-limit share, and whether it learns.
    ``folder_of(cell, seed)`` is the stored run's folder."""
    rows = []
    for learner, cells in CELLS.items():
        for cell in cells:
            f1, turn = [], []
            for seed in SEEDS:
                folder: Path = folder_of(cell, seed)
                f1.append(pd.read_csv(folder / "final_episodes.csv").exploration_rate.mean())
                curve = pd.read_csv(folder / "curve.csv")
                turn.append(curve.dropna(subset=["eval_exploration_rate"]).eval_turn_limit_share.iloc[-1])
            mean_f1, mean_turn = sum(f1) / len(f1), sum(turn) / len(turn)
            rows.append({"learner": learner, "cell": cell, "keys_set": " + ".join(keys_set(cell)) or "(none)",
                         "n_keys": len(keys_set(cell)), "validation_f1": mean_f1,
                         "validation_f1_seeds": " ".join(f"{v:.3f}" for v in f1), "turn_limit_share": mean_turn,
                         "random_f1": random_f1,
                         "learns": bool(mean_f1 >= random_f1 + LEARNS_BY and mean_turn < CIRCLING)})
    return pd.DataFrame(rows)


def choose(table: pd.DataFrame) -> dict[str, str | None]:
    """Each learner's cell: the fewest keys among those that learn, then the higher validation f1,
    then the earlier in the listed order; None where no cell learns."""
    out: dict[str, str | None] = {}
    for learner, cells in CELLS.items():
        ok = table[(table.learner == learner) & table.learns].copy()
        if ok.empty:
            out[learner] = None
            continue
        ok["order"] = [cells.index(c) for c in ok.cell]
        out[learner] = ok.sort_values(["n_keys", "validation_f1", "order"], ascending=[True, False, True]).cell.iloc[0]
    return out
