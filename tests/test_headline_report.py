"""The headline study's report (studies/headline/report.py) on a synthetic store: the verdicts
follow PROTOCOL.md section 7, the rounding control is read as its amendment fixes, and the
descriptive comparisons carry no verdict."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pandas as pd
import pytest
from study_runs import write_finished

from studies.headline import report
from studies.headline.run import protocol_queue, store_run

EPISODES = 20


def _store(tmp_path, f1, control=None):
    """A store holding every run of the protocol; ``f1(config, method, seed)`` sets a run's mean
    f1 and ``control(seed)`` arm C's (None: arm C's episodes are arm A's PER-CMADDPG's)."""
    tree, store = tmp_path / "tree", tmp_path / "store"
    noise = np.random.default_rng(0).normal(0, 0.01, EPISODES)
    for run in protocol_queue():
        if run.method == "per_cmaddpg_grouped":
            level = f1(run.name, "per_cmaddpg", run.seed) if control is None else control(run.seed)
        else:
            level = f1(run.name, run.method, run.seed)
        write_finished(tree, run, lambda name, run, level=level: _table(name, run, level, noise))
        store_run(tree, store, run)
    return store


def _table(name, run, level, noise):
    if name.endswith("episodes.csv"):
        f = np.round(level + noise, 6)
        return pd.DataFrame({"seed": run.seed, "episode": range(EPISODES), "eval_seed": 1_000_000 + np.arange(EPISODES),
                             "exploration_rate": f, "uncertainty": 100 * (1 - f), "targets_detected": 6 * f}
                            ).to_csv(index=False)
    if name == "curve.csv":
        return pd.DataFrame({"seed": run.seed, "episode": [9, 19], "team_return": [0.0, 1.0],
                             "eval_exploration_rate": [level - 0.1, level]}).to_csv(index=False)
    return "log\n"


def _flat(config, method, seed):
    """Every learner alike, up to a seed's own offset; heuristics at fixed levels."""
    return {"lawnmower": 0.66, "greedy": 0.66, "formation": 0.89, "random": 0.46}.get(method, 0.8 + 0.01 * seed)


def _per_cmaddpg_wins(config, method, seed):
    return _flat(config, method, seed) + (0.1 if method == "per_cmaddpg" else 0.0)


@pytest.fixture(autouse=True)
def _few_resamples(monkeypatch):
    monkeypatch.setattr(report, "REPS", 300)


def _report(tmp_path, f1, control=None):
    store, out = _store(tmp_path, f1, control), tmp_path / "report"
    report.main(["--store", str(store), "--out", str(out)])
    return (out / "report.md").read_text(), pd.read_csv(out / "comparisons.csv")


def test_a_clear_win_reproduces_every_claim_and_a_void_control_leaves_it_standing(tmp_path):
    text, table = _report(tmp_path, _per_cmaddpg_wins)
    primary = table[(table.family.str.startswith("C")) & (table.family != "C0 rounding control") & table.primary]
    c1 = primary[primary.family == "C1 PER effect, CNN"].iloc[0]
    assert c1.verdict == "reproduces" and c1["mean"] == pytest.approx(0.1)
    assert "**C4 PER-CMADDPG best**: reproduces" in text
    assert "**C3 CNN effect**: contradicts" in text  # no difference at all: the interval inside +-delta
    assert "Void: every test episode of arm C equals arm A's" in text
    assert report.NOISE_FLOOR not in text
    f2 = table[(table.family == "C1 PER effect, CNN") & (table.metric == "uncertainty")].iloc[0]
    assert f2["mean"] == pytest.approx(10.0)  # PER-CMADDPG's f2 is 10 lower: positive favours the first method
    assert "positive favours the first method" in text


def test_a_control_that_moves_f1_by_the_rule_makes_every_verdict_inconclusive(tmp_path):
    text, table = _report(tmp_path, _per_cmaddpg_wins, control=lambda seed: 0.9 + 0.01 * seed - 0.05)
    control = table[(table.family == "C0 rounding control") & table.primary].iloc[0]
    assert control["mean"] == pytest.approx(-0.05)  # the control below arm A: read the other way round
    assert f"**C4 PER-CMADDPG best**: {report.NOISE_FLOOR}; the rule alone: reproduces" in text
    assert "Rounding alone moves f1 as much as the rule counts" in text


def test_a_control_inside_delta_lets_the_verdicts_stand_and_says_which_effects_are_within_its_reach(tmp_path):
    wiggle = np.random.default_rng(3).normal(0, 0.003, 10)
    text, _ = _report(tmp_path, _per_cmaddpg_wins, control=lambda seed: 0.9 + 0.01 * seed + wiggle[seed])
    assert ("By the second amendment's reading the control moves f1 less than the rule counts. Read as section 7 "
            "is written (either end of its interval beyond +-delta) it does not either") in text
    assert "**C4 PER-CMADDPG best**: reproduces" in text
    reach = text.split("main comparisons whose mean difference is inside")[1].split("\n")[0]
    assert "C3 CNN effect" in reach and "C1 PER effect" not in reach


def test_the_descriptive_comparisons_carry_no_verdict(tmp_path):
    _, table = _report(tmp_path, _flat)
    beside = table[table.family.str.startswith("beside")]
    assert set(beside["second"]) == {"lawnmower", "formation", "per_cmaddpg"}
    assert (beside.verdict == "10 seeds, no verdict").all()
    formation = beside[(beside["first"] == "maddpg") & (beside["second"] == "formation") & beside.primary].iloc[0]
    assert formation["mean"] == pytest.approx(np.mean(0.8 + 0.01 * np.arange(10)) - 0.89)
    arm_b = table[table.family == "B a strict reading"]
    assert len(arm_b) == 3 and (arm_b.verdict == "5 seeds, no verdict").all()


def test_an_interim_report_says_how_much_job_time_is_left(tmp_path):
    """With MADDPG seed 0 alone stored (1065.25 s of CPU in the helper), its 14 runs to come count at that time
    and every other learned run is named as not counted."""
    from studies.headline.run import ARM_A, Run

    tree, store, out = tmp_path / "tree", tmp_path / "store", tmp_path / "report"
    run = Run(ARM_A, "maddpg", 0)
    write_finished(tree, run, lambda name, run: _table(name, run, 0.8, np.zeros(EPISODES)))
    store_run(tree, store, run)
    report.main(["--store", str(store), "--out", str(out)])
    text = (out / "report.md").read_text()
    unknown = sum(r.trained and r.method != "maddpg" for r in protocol_queue())
    assert (f"about {14 * 1065.25 / 3600:.1f} h on idle cores" in text
            and f"{unknown} of them of a method with no stored run, not counted" in text)


def test_voided_runs_are_named_and_read_by_nothing(tmp_path):
    """Amendment 3: PS-PPO's blind runs sit in void/ beside the store; the report names them and
    no table holds them."""
    from studies.headline.run import ARM_A, Run

    tree, store, out = tmp_path / "tree", tmp_path / "runs", tmp_path / "report"
    for method, level in (("maddpg", 0.8), ("ps_ppo", 0.1)):
        run = Run(ARM_A, method, 0)
        write_finished(tree, run, lambda name, run, level=level: _table(name, run, level, np.zeros(EPISODES)))
        store_run(tree, store if method == "maddpg" else tmp_path / "void", run)
    report.main(["--store", str(store), "--out", str(out)])
    text = (out / "report.md").read_text()
    assert "Void (PROTOCOL.md, amendment 3): 1 PS-PPO run trained on blank observations" in text
    assert "headline ps_ppo seed 0" in text
    assert set(pd.read_csv(out / "endpoints_by_seed.csv").method) == {"maddpg"}


def test_the_control_names_the_cpu_kinds_of_its_pairs():
    """PROTOCOL.md, amendment 4: a pair computed on two CPU kinds is named as such."""
    rows = [("per_cmaddpg", s, "AMD EPYC (AVX512)") for s in range(3)]
    rows += [("per_cmaddpg_grouped", 0, "AMD EPYC (AVX512)"), ("per_cmaddpg_grouped", 1, "AMD EPYC (AVX2)")]
    runs = pd.DataFrame([{"config": "headline", "method": m, "seed": s, "stored": True, "cpu_kind": k}
                         for m, s, k in rows])
    text = report.control_kinds(runs)
    assert "arm A on AMD EPYC (AVX512), arm C on AMD EPYC (AVX2) (1)" in text
    assert "arm A on AMD EPYC (AVX512), arm C on AMD EPYC (AVX512) (1)" in text
    assert "1 of 2 pairs ran on two CPU kinds" in text
    assert report.control_kinds(runs[runs.method == "per_cmaddpg"]) == ""
    same = runs[~((runs.method == "per_cmaddpg_grouped") & (runs.seed == 1))]
    assert report.control_kinds(same).endswith("Every pair ran on one CPU kind.")


def test_the_pairing_figures_are_the_per_seed_moves_and_the_standard_errors():
    """Arm C moves seed 0 by +0.1 and seed 1 by -0.3; MADDPG is PER-MADDPG plus 0.1 at every seed, so their
    paired SE is 0 while the unpaired one is the seeds' spread."""
    rows = []
    for seed, base in enumerate([0.5, 0.7, 0.9]):
        f1 = {"per_cmaddpg": base, "per_cmaddpg_grouped": base + [0.1, -0.3, 0.0][seed], "cmaddpg": base,
              "maddpg": base + 0.1, "per_maddpg": base}
        rows += [{"config": "headline", "policy": "final", "seed": seed, "method": m, "exploration_rate": v}
                 for m, v in f1.items()]
    lines = report.pairing_lines(pd.DataFrame(rows))
    assert lines[0].startswith("Per seed (descriptive, not read by the rule): rounding alone moved f1 by 0.133 on "
                               "average and by up to 0.300 (seed 1); per_cmaddpg's f1 has sd 0.200 over seeds")
    table = {line.split(" | ")[0].strip("| "): line.split(" | ")[1:] for line in lines if line.startswith("| per_")}
    assert table["per_maddpg - maddpg"] == ["1.00", "0.000", "0.163 |"]  # sqrt(2 x 0.04 / 3)
    assert len([line for line in lines if line.startswith("| per_cmaddpg - cmaddpg")]) == 1  # C1's pair is C4's too


def test_the_reading_again_gives_t_and_bca_intervals_and_the_strict_control_rule():
    from studies.headline import reading

    d = np.array([0.01, -0.02, 0.05, 0.03, -0.01, 0.02, 0.04, 0.00, 0.01, 0.03])
    iv = reading.other_intervals(d)
    half = 2.2621571627409915 * d.std(ddof=1) / np.sqrt(10)  # t(0.975, 9)
    assert iv["t_low"] == pytest.approx(d.mean() - half) and iv["t_high"] == pytest.approx(d.mean() + half)
    assert iv["bca_low"] < d.mean() < iv["bca_high"]
    # section 7 as written: either end beyond +-delta moves f1 as much as the rule counts
    assert reading.control_strictly(-0.064, 0.094) and reading.control_strictly(-0.04, 0.01)
    assert not reading.control_strictly(-0.02, 0.025)


def test_the_committed_report_reads_c4_again_with_arm_cs_runs():
    """The numbers the study's README quotes: arm C's PER-CMADDPG in place of arm A's leaves C4 inconclusive."""
    robust = pd.read_csv(Path(__file__).resolve().parents[1] / "studies/headline/report/robustness.csv")
    sub = robust[robust.reading == "arm C's PER-CMADDPG in place of arm A's"].set_index(["first", "second"])
    assert sub.loc[("per_cmaddpg", "maddpg"), "verdict"] == "inconclusive"
    assert sub.loc[("per_cmaddpg", "maddpg"), "mean"] == pytest.approx(-0.077, abs=5e-4)
