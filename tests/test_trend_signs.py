"""The paper's trends along the sweeps (analysis.trend_signs): a sign counts only where the two
endpoints' intervals are apart, and random's and the lawnmower's counts stand beside."""

from __future__ import annotations

import pandas as pd

from analysis.trend_signs import agreement_line, trend_lines, trend_table

SWEEPS = {"n_agents": (3, 6, 9), "auv_speed": (1.0, 2.0, 3.0), "sonar_radius": (100.0, 200.0, 300.0)}


def summary(method: str, f1: tuple[float, float, float], half_width: float) -> pd.DataFrame:
    """Rows as summary.csv holds them: the same three f1 values along every sweep, f2 = 100 f1
    (rising, against the paper's fall) and targets found flat."""
    rows = []
    for sweep, values in SWEEPS.items():
        for i, value in enumerate(values):
            scenario = "default" if i == 1 else f"{sweep}-{value:g}"
            for metric, mean in (("exploration_rate", f1[i]), ("uncertainty", 100 * f1[i]), ("targets_detected", 4.0)):
                width = half_width * (100 if metric == "uncertainty" else 1)
                rows.append({"method": method, "scenario": scenario, "sweep": "default" if i == 1 else sweep,
                             "value": None if i == 1 else value, "metric": metric, "mean": mean,
                             "ci_low": mean - width, "ci_high": mean + width})
    return pd.DataFrame(rows).drop_duplicates(["method", "scenario", "metric"])


def test_a_rise_counts_only_where_the_endpoints_intervals_are_apart():
    apart = trend_table(summary("m", (0.5, 0.6, 0.7), half_width=0.05), "m")
    assert len(apart) == 9
    f1 = apart[apart.metric == "exploration_rate"]
    assert (f1.ours_sign == "+").all() and f1.intervals_apart.all() and f1.agrees.all()
    f2 = apart[apart.metric == "uncertainty"]
    assert (f2.ours_sign == "+").all() and not f2.agrees.any()  # the paper's f2 falls
    assert not apart[apart.metric == "targets_detected"].agrees.any()  # flat: sign 0
    overlapping = trend_table(summary("m", (0.5, 0.6, 0.7), half_width=0.15), "m")
    assert (overlapping.ours_sign == "0").all() and not overlapping.agrees.any()


def test_the_count_stands_beside_random_and_the_lawnmower():
    both = pd.concat([summary("per_cmaddpg", (0.5, 0.6, 0.7), 0.05), summary("random", (0.5, 0.6, 0.7), 0.2),
                      summary("lawnmower", (0.6, 0.6, 0.6), 0.0)])
    line = agreement_line(both, "per_cmaddpg")
    assert line.endswith("per_cmaddpg 3/9, random 0/9, lawnmower 0/9")
    lines = trend_lines(both, ("per_cmaddpg", "maddpg"))  # maddpg ran no sweep: no table of it
    assert lines[0] == "## The paper's trends along the sweeps" and "### per_cmaddpg" in lines
    assert "### maddpg" not in lines and trend_lines(both, ("maddpg",)) == []


def test_the_default_scenario_sits_at_the_configs_centre_of_each_sweep():
    """A config whose default scenario has 9 AUVs and a sweep point at 3: the sweep runs 3 -> 9, with 9 the
    default scenario's row, not EnvConfig's 6."""
    rows = summary("m", (0.5, 0.6, 0.7), half_width=0.01)
    rows = rows[(rows.sweep != "n_agents") | (rows.value != 9)]
    table = trend_table(rows, "m", centres={"n_agents": 9, "auv_speed": 2.0, "sonar_radius": 200.0})
    fleet = table[(table.sweep == "n_agents") & (table.metric == "exploration_rate")].iloc[0]
    assert fleet["values"] == "3, 9" and fleet["ours"] == "0.5, 0.6" and fleet["paper"] == "0.825, 0.942"
