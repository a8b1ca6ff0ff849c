"""A study's driver (studies/driver.py) and the regime study's order and selection
(studies/regime/): each finished run is stored with its hashes and policies, a stored run is read
only whole, the protocol's order holds, and the factorial's choice follows its written rule."""

from __future__ import annotations

import json

import pandas as pd
import pytest
from study_runs import write_finished

from studies import driver
from studies.regime import run as regime
from studies.regime import selection


def _stored(tmp_path, run):
    tree, store = tmp_path / "tree", tmp_path / "store"
    write_finished(tree, run)
    return store, driver.store_run(tree, store, run)


@pytest.mark.parametrize("method", ["lawnmower", "maddpg"])
def test_a_stored_run_keeps_its_policies_and_hashes(tmp_path, method):
    run = driver.Run("regime", regime.BASE, method, 0, scenario="n_agents-3")
    store, folder = _stored(tmp_path, run)
    manifest = json.loads((folder / "MANIFEST.json").read_text())
    assert set(manifest["files"]) == set(run.files()) and driver.held(store, run)
    assert ("policy.pt" in manifest["files"]) == (method == "maddpg")
    assert manifest["run"]["scenario"] == "n_agents-3" and folder.parts[-3:] == ("n_agents-3", method, "seed0")


@pytest.mark.parametrize("fault", ["edited", "missing", "unlisted", "truncated manifest"])
def test_a_stored_run_off_its_manifest_is_refused_in_one_line_naming_the_file(tmp_path, fault):
    run = driver.Run("regime", regime.BASE, "maddpg", 1)
    store, folder = _stored(tmp_path, run)
    if fault == "edited":
        (folder / "curve.csv").write_text("episode,eval_exploration_rate\n0,0.999\n")
    elif fault == "missing":
        (folder / "policy.pt").unlink()
    elif fault == "unlisted":
        (folder / "extra_episodes.csv").write_text("exploration_rate\n0.999\n")
    else:
        text = (folder / "MANIFEST.json").read_text()
        (folder / "MANIFEST.json").write_text(text[: len(text) // 2])
    with pytest.raises(SystemExit) as info:
        driver.held(store, run)
    message = str(info.value)
    assert "\n" not in message and str(folder) in message


def test_snapshot_runs_store_their_episode_400_policies_and_scores():
    run = regime.long_runs()[4]
    assert (run.method, run.seed, run.snapshots) == ("per_cmaddpg", 0, (400,))
    files = run.files()
    assert {"policy_ep400.pt", "policy_best_ep400.pt", "ep400_episodes.csv", "ep400_best_episodes.csv"} <= set(files)
    assert "--first-episode" in run.eval_args and "portable" in run.eval_args


def test_the_protocols_order_is_factorial_then_long_then_grids_in_whole_seeds(tmp_path):
    queue = regime.queue(tmp_path)
    names = [r.name for r in queue]
    assert names[:2] == ["regime_factorial"] * 2 and {r.method for r in queue[:2]} == {"lawnmower", "random"}
    first_seed = queue[2:14]
    assert {r.seed for r in first_seed} == {0} and len({r.method for r in first_seed}) == 12
    assert "regime_confirm" not in names  # queued once the factorial is stored
    assert names.index("regime_long") < names.index("regime")
    grid = [r for r in queue if r.name == "regime" and r.trained]
    assert len(grid) == 70 and [(r.scenario, r.method) for r in grid[:2]] == [("default", "per_cmaddpg"),
                                                                          ("default", "maddpg")]
    assert regime.total() == 174 and len(queue) == 160


def _table(values):
    rows = []
    for learner, cells in selection.CELLS.items():
        for cell in cells:
            v, turn = values.get(cell, (0.26, 1.0))
            rows.append({"learner": learner, "cell": cell, "n_keys": len(selection.keys_set(cell)),
                         "validation_f1": v, "learns": v >= 0.434 + selection.LEARNS_BY and turn < selection.CIRCLING})
    return pd.DataFrame(rows)


def test_the_factorial_chooses_the_fewest_keys_that_learn_then_the_higher_f1():
    two_keys = {"per_cmaddpg_p1_r1_c0": (0.70, 0.1), "per_cmaddpg_p1_r1_c1": (0.80, 0.1),
                "per_cmaddpg_p0_r1_c1": (0.60, 0.2), "per_cmaddpg_p1_r0_c0": (0.50, 0.1),  # 0.50: below r + 0.10
                "maddpg_p1_r0": (0.60, 0.7)}  # learns by f1 but circles
    assert selection.choose(_table(two_keys)) == {"per_cmaddpg": "per_cmaddpg_p1_r1_c0", "maddpg": None}
    one_key = {**two_keys, "per_cmaddpg_p0_r0_c1": (0.55, 0.3), "maddpg_p1_r1": (0.65, 0.1)}
    assert selection.choose(_table(one_key)) == {"per_cmaddpg": "per_cmaddpg_p0_r0_c1", "maddpg": "maddpg_p1_r1"}
    assert selection.keys_set("per_cmaddpg_p0_r1_c1") == ("policy_reg", "critic_reads_obs")
    assert selection.keys_set("per_cmaddpg") == () and selection.keys_set("maddpg_p1_r1") == ("obs_pose", "policy_reg")
