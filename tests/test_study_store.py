"""A long study's stored runs (studies/headline/run.py): each finished run is copied with a
manifest of SHA-256 hashes, held runs are skipped, and a stored file off its hash is refused."""

from __future__ import annotations

import json
import subprocess
from datetime import UTC, datetime, timedelta

import pytest
from study_runs import write_finished

from studies.headline.run import (ARM_A, ARM_B, HEURISTICS, LEARNERS, PPO_COMMIT, STUDY_COMMIT, Cost, Run, deadline,
                                  expected_minutes, fixed_tree, held, job_minutes_left, main, protocol_queue,
                                  stored_costs, store_run, train_cost, where_it_is)


@pytest.mark.parametrize("method", ["lawnmower", "maddpg"])
def test_a_stored_run_is_held_with_its_hashes_and_refused_when_a_file_changes(tmp_path, method):
    tree, store = tmp_path / "tree", tmp_path / "store"
    run = Run(ARM_A, method, 0)
    write_finished(tree, run)
    assert not held(store, run)
    folder = store_run(tree, store, run)
    manifest = json.loads((folder / "MANIFEST.json").read_text())
    assert manifest["env_version"] == "auv_search_v2" and manifest["git_commit"] == "abc"
    assert set(manifest["files"]) == set(run.files()) and held(store, run)
    assert (manifest["train_wall_s"] == 2130.5) == (method == "maddpg")
    (folder / "final_episodes.csv").write_text("edited\n")
    with pytest.raises(SystemExit, match="not the file its MANIFEST.json hashed"):
        held(store, run)


def test_the_protocols_order_puts_whole_seeds_first():
    """PROTOCOL.md section 4: the heuristics, then seed by seed every learner and PS-PPO."""
    queue = protocol_queue()
    assert [r.method for r in queue[:4]] == list(HEURISTICS)
    first_seed = queue[4:9]
    assert [r.method for r in first_seed] == [*LEARNERS, "ps_ppo"] and {r.seed for r in first_seed} == {0}
    arm_a = [r for r in queue if r.name == "headline" and r.method in LEARNERS]
    assert len(arm_a) == 40 and sorted({r.seed for r in arm_a}) == list(range(10))
    assert sum(r.name == "headline_paper_text" and r.trained for r in queue) == 10


def test_the_driver_says_how_much_job_time_is_left_from_the_stored_runs_cpu_times(tmp_path):
    """A learner's stored CPU time (1065.25 s in the helper: it shared its core) stands for its runs to come,
    arm B's and arm C's included; a method with no stored run is named as not counted."""
    tree, store = tmp_path / "tree", tmp_path / "store"
    run = Run(ARM_A, "maddpg", 0)
    write_finished(tree, run)
    store_run(tree, store, run)
    todo = [r for r in protocol_queue() if not held(store, r)]
    minutes, unknown = job_minutes_left(store, todo)
    maddpg_left = sum(r.method == "maddpg" for r in todo)  # 9 of arm A and 5 of arm B
    assert maddpg_left == 14 and minutes == pytest.approx(maddpg_left * 1065.25 / 60)
    assert unknown == sum(r.trained and r.method != "maddpg" for r in todo)
    line = where_it_is(store, todo, jobs=2)
    assert line.startswith(f"1 of {len(protocol_queue())} runs stored, {len(todo)} to compute")
    assert f"({minutes / 120:.1f} h on 2 cores)" in line and f"{unknown} of them of a method" in line


def test_a_resumed_run_costs_its_sessions_wall_time_and_counts_only_where_no_one_session_run_exists(tmp_path):
    """Snakemake's benchmark times the last session alone; a run trained over two sessions counts all of its
    sessions' wall time, and only for a method without a run of one session."""
    tree, store = tmp_path / "tree", tmp_path / "store"
    two = Run(ARM_A, "cmaddpg", 0)
    write_finished(tree, two, segments=[[0.0, 600.0], [1000.0, 3130.5]])
    cost = train_cost(store_run(tree, store, two))
    assert cost == {"wall_min": pytest.approx(2730.5 / 60), "sessions": 2, "last_cpu_min": pytest.approx(1065.25 / 60),
                    "last_core_share": pytest.approx(0.5)}
    todo = [Run(ARM_A, "cmaddpg", 1)]
    assert job_minutes_left(store, todo) == (pytest.approx(2730.5 / 60), 0)
    one = Run(ARM_A, "cmaddpg", 2)
    write_finished(tree, one)
    store_run(tree, store, one)
    assert job_minutes_left(store, todo) == (pytest.approx(1065.25 / 60), 0)


def test_a_runs_expected_time_comes_from_the_stored_runs_most_like_it():
    """Same method, arm and CPU kind first, then same method and arm, then the method anywhere; arm C at
    PER-CMADDPG's until one of its own is stored; a run of one session before resumed ones."""
    avx2, avx512 = "AMD EPYC (AVX2)", "AMD EPYC (AVX512)"
    arm_a, grouped = Run(ARM_A, "per_cmaddpg", 1), Run(ARM_A, "per_cmaddpg_grouped", 0)
    costs = [Cost(arm_a.name, "per_cmaddpg", avx512, 45.0, True), Cost(Run(ARM_B, "per_cmaddpg", 0).name,
                                                                       "per_cmaddpg", avx2, 35.0, True)]
    assert expected_minutes(Run(ARM_B, "per_cmaddpg", 1), costs, avx512) == 35.0  # arm B's, though of AVX2
    assert expected_minutes(arm_a, costs, avx2) == 45.0  # arm A's settings, though of the other kind
    assert expected_minutes(grouped, costs, avx2) == 45.0  # no arm C run stored: PER-CMADDPG's, arm A's
    costs += [Cost(arm_a.name, "per_cmaddpg_grouped", avx2, 57.0, True),
              Cost(arm_a.name, "per_cmaddpg_grouped", avx2, 150.0, False),
              Cost(arm_a.name, "per_cmaddpg_grouped", avx512, 40.0, True)]
    assert expected_minutes(grouped, costs, avx2) == 57.0  # its own, of this kind, one session
    assert expected_minutes(grouped, costs, avx512) == 40.0
    assert expected_minutes(grouped, costs, "another kind") == pytest.approx((57.0 + 40.0) / 2)
    assert expected_minutes(Run(ARM_A, "maddpg", 0), costs, avx2) is None
    assert expected_minutes(Run(ARM_A, "lawnmower", 0), costs, avx2) == 0.0


def test_stored_costs_name_each_runs_arm_and_cpu_kind(tmp_path):
    tree, store = tmp_path / "tree", tmp_path / "store"
    run = Run(ARM_A, "maddpg", 0)
    write_finished(tree, run)
    store_run(tree, store, run)
    assert stored_costs(store) == [Cost(run.name, "maddpg", "AMD EPYC (AVX512)", pytest.approx(1065.25 / 60), True)]


def _checkout(path):
    """A one-commit repository (a stand-in for a study's fixed checkout); its commit."""
    path.mkdir()
    git = ["git", "-C", str(path), "-c", "user.name=t", "-c", "user.email=t@t"]
    subprocess.run([*git, "init", "-q"], check=True)
    subprocess.run([*git, "commit", "-q", "--allow-empty", "-m", "x"], check=True)
    return subprocess.run([*git, "rev-parse", "HEAD"], check=True, capture_output=True, text=True).stdout.strip()


def test_a_run_is_computed_only_in_a_checkout_of_its_protocol_commit(tmp_path):
    head = _checkout(tmp_path / "tree")
    assert fixed_tree(tmp_path / "tree", head[:7], "--tree") == tmp_path / "tree"
    with pytest.raises(SystemExit, match=f"--tree .* is at {head[:10]}, not at {STUDY_COMMIT}"):
        fixed_tree(tmp_path / "tree", STUDY_COMMIT, "--tree")


def test_ps_ppo_runs_left_need_their_own_checkout(tmp_path, monkeypatch, capsys):
    # amendment 3: PS-PPO is computed at PPO_COMMIT, never in the study's tree: the driver makes (or
    # checks) that checkout itself, so the study's reproduce command is one line
    made = []
    monkeypatch.setattr("studies.headline.run.fixed_tree", lambda tree, commit, flag: made.append((commit, flag)) or tree)
    _checkout(tmp_path / "tree")
    main(["--tree", str(tmp_path / "tree"), "--store", str(tmp_path / "store"), "--dry-run"])
    assert (PPO_COMMIT, "--ppo-tree") in made and len({c for c, _ in made}) == 2
    assert f"at {PPO_COMMIT}" in capsys.readouterr().out


def test_until_is_the_next_such_time_and_a_malformed_one_is_refused():
    now = datetime(2026, 12, 23, 16, 0, 30, tzinfo=UTC)
    assert deadline("16:20", now) == datetime(2026, 12, 23, 16, 20, tzinfo=UTC)
    assert deadline("01:05", now) == datetime(2026, 12, 24, 1, 5, tzinfo=UTC)
    with pytest.raises(SystemExit, match="--until '4pm': give the time as HH:MM"):
        deadline("4pm", now)


@pytest.mark.parametrize("minutes_ahead, started", [(10, []), (30, ["maddpg", "lawnmower"])])
def test_until_starts_no_run_expected_to_end_after_it_nor_any_after_that_one(tmp_path, monkeypatch, capsys,
                                                                            minutes_ahead, started):
    """A stored MADDPG run took 1065.25 s of CPU (17.8 min): with 10 minutes left neither the next MADDPG run
    nor the heuristic after it (the protocol's order) starts; with 30 both do."""
    tree, store = tmp_path / "tree", tmp_path / "store"
    write_finished(tree, Run(ARM_A, "maddpg", 0))
    store_run(tree, store, Run(ARM_A, "maddpg", 0))
    queue = [Run(ARM_A, "maddpg", 0), Run(ARM_A, "maddpg", 1), Run(ARM_A, "lawnmower", 0)]
    calls = []
    monkeypatch.setattr("studies.headline.run.protocol_queue", lambda: queue)
    monkeypatch.setattr("studies.headline.run.fixed_tree", lambda tree, commit, flag: tree)
    monkeypatch.setattr("studies.headline.run.subprocess.run", lambda *a, **k: None)  # the shared files' step
    monkeypatch.setattr("studies.headline.run.snakemake", lambda where, run, log: calls.append(run.method) or 1)
    until = (datetime.now(UTC) + timedelta(minutes=minutes_ahead)).strftime("%H:%M")
    args = ["--tree", str(tree), "--store", str(store), "--jobs", "1", "--until", until]
    if started:
        with pytest.raises(SystemExit, match="2 runs failed: headline maddpg seed 1, headline lawnmower seed 0"):  # the stand-in fails it
            main(args)
    else:
        main(args)
        assert "not started: 2 runs, from headline maddpg seed 1" in capsys.readouterr().out
    assert calls == started


def test_a_run_still_running_from_an_earlier_driver_is_adopted_not_started_twice(tmp_path, monkeypatch, capsys):
    """A driver restarted while its runs go on waits for each live one (even past --until: it is already
    running), then stores it; the commit names every session's training minutes, not the wait."""
    tree, store = tmp_path / "tree", tmp_path / "store"
    run = Run(ARM_A, "maddpg", 0)
    write_finished(tree, run)  # what the earlier driver's snakemake leaves when it ends
    live = iter([4242, 4242, None])
    calls, commits = [], []
    monkeypatch.setattr("studies.headline.run.protocol_queue", lambda: [run])
    monkeypatch.setattr("studies.headline.run.fixed_tree", lambda tree, commit, flag: tree)
    monkeypatch.setattr("studies.headline.run.subprocess.run", lambda *a, **k: None)
    monkeypatch.setattr("studies.headline.run.running", lambda where, r: next(live))
    monkeypatch.setattr("studies.headline.run.time.sleep", lambda s: None)
    monkeypatch.setattr("studies.headline.run.snakemake", lambda where, r, log: calls.append(r.method) or 0)
    monkeypatch.setattr("studies.headline.run.git", lambda repo, *a: str(tmp_path))
    monkeypatch.setattr("studies.headline.run.commit", lambda repo, folder, message: commits.append(message))
    until = (datetime.now(UTC) + timedelta(minutes=1)).strftime("%H:%M")
    main(["--tree", str(tree), "--store", str(store), "--until", until, "--commit"])
    out = capsys.readouterr().out
    assert "adopt  headline maddpg seed 0 (pid 4242" in out and "start  headline maddpg seed 0" not in out
    assert calls == ["maddpg"] and held(store, run)  # one snakemake after it ended: it finds the run done
    assert commits == [("Headline study: headline maddpg seed 0 (auv_search_v2, AMD EPYC AVX512, "
                        "35.5 min of training)")]


def test_running_finds_a_live_snakemake_of_that_run_in_that_tree_only(tmp_path):
    import sys
    import time
    from pathlib import Path

    from studies.headline.run import running
    run = Run(ARM_A, "maddpg", 0)
    (tmp_path / "tree").mkdir()
    (tmp_path / "other").mkdir()
    stand_in = [sys.executable, "-c", "import time; time.sleep(60)", "snakemake", "--", run.targets()[0]]
    proc = subprocess.Popen(stand_in, cwd=tmp_path / "tree")
    cmdline = Path(f"/proc/{proc.pid}/cmdline")
    for _ in range(500):  # until the child has exec'd: before, /proc shows the parent's arguments
        if b"snakemake" in cmdline.read_bytes().split(b"\0"):
            break
        time.sleep(0.01)
    try:
        assert running(tmp_path / "tree", run) == proc.pid
        assert running(tmp_path / "other", run) is None and running(tmp_path / "tree", Run(ARM_A, "maddpg", 1)) is None
    finally:
        proc.kill()
        proc.wait()
    assert running(tmp_path / "tree", run) is None


@pytest.mark.parametrize("fault", ["unlisted", "truncated manifest"])
def test_a_stored_run_with_a_planted_file_or_a_cut_manifest_is_refused_in_one_line(tmp_path, fault):
    """A planted best_episodes.csv (f1 0.999) beside a heuristic's run once entered the report."""
    tree, store = tmp_path / "tree", tmp_path / "store"
    run = Run(ARM_A, "lawnmower", 0)
    write_finished(tree, run)
    folder = store_run(tree, store, run)
    if fault == "unlisted":
        (folder / "best_episodes.csv").write_text("exploration_rate\n0.999\n")
    else:
        text = (folder / "MANIFEST.json").read_text()
        (folder / "MANIFEST.json").write_text(text[:40])
    with pytest.raises(SystemExit) as info:
        held(store, run)
    assert "\n" not in str(info.value) and str(folder) in str(info.value)
