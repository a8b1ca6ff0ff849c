"""Does a method follow the paper's trends? Signs of f1, f2 and targets found along each sweep.

The paper (Tables 3-5) has PER-CMADDPG's f1 rise and f2 fall with fleet size, AUV speed and
sonar radius, and its targets found rise. For each sweep and metric this prints the sign of
the change from the smallest to the largest swept value, and of each step between neighbouring
values, for a method of ``summary.csv`` beside the paper's (``analysis.paper_numbers.PAPER_TABLE``).
A sign counts only where the two endpoints' 95% intervals are apart; where they overlap it is
``0`` and agrees with nothing. The same count for random and the lawnmower is printed beside,
so that a trend any fleet meets is not read as the method's. Usage::

    auv-bench trends [--report reports/default] [--method per_cmaddpg] [--out FILE.md]
"""

from __future__ import annotations

import argparse
from pathlib import Path

import numpy as np
import pandas as pd

from analysis.paper_numbers import PAPER_TABLE
from runner.methods import PAPER_METHOD
from benchmark.config import EnvConfig

SWEEPS = ("n_agents", "auv_speed", "sonar_radius")
METRICS = {"exploration_rate": 1, "uncertainty": 2, "targets_detected": 0}  # column of PAPER_TABLE's tuples


def _sign(delta: float) -> str:
    return "0" if not np.isfinite(delta) or abs(delta) < 1e-12 else ("+" if delta > 0 else "-")


def trend_table(summary: pd.DataFrame, method: str, centres: dict[str, float] | None = None) -> pd.DataFrame:
    """One row per sweep and metric; ``centres``: the swept keys' values at the config's default
    scenario (``EnvConfig``'s defaults when not given)."""
    centres = centres or {key: getattr(EnvConfig(), key) for key in SWEEPS}
    rows = []
    for key in SWEEPS:
        part = summary[(summary.method == method) & ((summary.sweep == key) | (summary.scenario == "default"))].copy()
        part.loc[part.scenario == "default", "value"] = centres[key]
        for metric, column in METRICS.items():
            ours = part[part.metric == metric].sort_values("value")
            values = ours.value.astype(float).tolist()
            means = ours["mean"].astype(float).tolist()
            lows, highs = ours["ci_low"].astype(float).tolist(), ours["ci_high"].astype(float).tolist()
            apart = lows[-1] > highs[0] or highs[-1] < lows[0] if len(values) >= 2 else False
            paper = [PAPER_TABLE.get((key, int(v) if key == "n_agents" else float(v)), (np.nan,) * 3)[column]
                     for v in values]
            if len(values) < 2:
                continue
            rows.append({"sweep": key, "metric": metric, "values": ", ".join(f"{v:g}" for v in values),
                         "ours": ", ".join(f"{m:.3g}" for m in means),
                         "ours_sign": _sign(means[-1] - means[0]) if apart else "0",
                         "intervals_apart": apart,
                         "ours_steps": " ".join(_sign(b - a) for a, b in zip(means, means[1:])),
                         "paper": ", ".join(f"{p:.3g}" for p in paper),
                         "paper_sign": _sign(paper[-1] - paper[0]),
                         "paper_steps": " ".join(_sign(b - a) for a, b in zip(paper, paper[1:]))})
    table = pd.DataFrame(rows)
    if not table.empty:
        table["agrees"] = (table.ours_sign == table.paper_sign) & table.intervals_apart
    return table


def agreement_line(summary: pd.DataFrame, method: str, beside: tuple[str, ...] = ("random", "lawnmower"),
                   centres: dict[str, float] | None = None) -> str:
    """``method``'s count of signs that agree with the paper's, and the same for ``beside``."""
    parts = []
    for m in (method, *beside):
        t = trend_table(summary, m, centres)
        if not t.empty:
            parts.append(f"{m} {int(t.agrees.sum())}/{len(t)}")
    return ("signs agreeing with the paper's, where the endpoints' 95% intervals are apart: " + ", ".join(parts))


def trend_lines(summary: pd.DataFrame, methods: tuple[str, ...], centres: dict[str, float] | None = None
                ) -> list[str]:
    """The report's section: each learned method that ran the sweeps, its signs beside the
    paper's, and its count beside random's and the lawnmower's."""
    lines: list[str] = []
    for method in methods:
        table = trend_table(summary, method, centres)
        if table.empty:
            continue
        if not lines:
            lines = ["## The paper's trends along the sweeps", "",
                     "The sign of each metric's change from the smallest to the largest swept value (the paper's "
                     "Tables 3-5: f1 rises, f2 falls and targets found rise with fleet size, speed and sonar "
                     "radius). A sign counts only where the two endpoints' 95% intervals are apart (otherwise 0); "
                     "random's and the lawnmower's counts stand beside, since a trend any fleet meets says little "
                     "about a method (`auv-bench trends`).", ""]
        lines += [f"### {method}", "",
                  table[["sweep", "metric", "values", "ours", "intervals_apart", "ours_sign", "paper", "paper_sign",
                         "agrees"]].to_markdown(index=False), "",
                  agreement_line(summary, method, centres=centres) + ".", ""]
    return lines


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--report", type=Path, default=Path("reports/default"))
    parser.add_argument("--method", default=PAPER_METHOD)
    parser.add_argument("--out", type=Path)
    args = parser.parse_args()
    summary = pd.read_csv(args.report / "summary.csv")
    table = trend_table(summary, args.method)
    if table.empty:
        raise SystemExit(f"{args.report}: no sweep of {args.method} in summary.csv")
    text = table.to_markdown(index=False)
    print(text)
    line = agreement_line(summary, args.method)
    print(line)
    if args.out:
        args.out.write_text(f"{text}\n\n{line}\n")


if __name__ == "__main__":
    main()
