"""Run the headline study (studies/headline/PROTOCOL.md): every run in the protocol's order, a
few at a time, each stored with its files' SHA-256 hashes and committed as it finishes.

    python studies/headline/run.py     # from the repository root, a fresh clone too

``--tree`` is a checkout fixed at the study's commit (``.study-headline``, a git worktree the
script makes where missing): every run is computed there by the pipeline (one ``snakemake`` per run, so the
protocol's order holds and a finished run is stored at once), while the store
(``studies/headline/runs/``) and its commits are this checkout's. PS-PPO's runs are computed in
``--ppo-tree`` (``.study-headline-ppo``, made so too), a checkout fixed at PS-PPO's commit (the protocol's third amendment: at the
study's commit a copied env handed PS-PPO blank observations). A run already in the store
(hashes checked) is skipped, so the same command resumes in a later session, on a fresh clone
too; a stored file whose hash does not match its manifest is refused. A run killed midway
resumes from its checkpoint in the tree (``checkpoints/``) where the tree survives.
"""

from __future__ import annotations

import argparse
import json
import math
import os
import queue
import subprocess
import sys
import threading
import time
from dataclasses import dataclass
from datetime import UTC, datetime, timedelta
from pathlib import Path
from statistics import median

sys.path.insert(0, str(Path(__file__).resolve().parents[2]))  # `python studies/headline/run.py` from the root
from runner.cpu_kind import recorded as cpu_kind  # noqa: E402
from studies.driver import (commit, deadline, git, provenances, run_workers, running, sealed,  # noqa: E402
                            staged)  # the shared study driver's helpers

HERE = Path(__file__).resolve().parent
ROOT = HERE.parents[1]
ARM_A = ("studies/headline/config.yaml",)
ARM_B = (*ARM_A, "studies/headline/paper_text.yaml")
NAMES = {ARM_A: "headline", ARM_B: "headline_paper_text"}
LEARNERS = ("maddpg", "cmaddpg", "per_cmaddpg", "per_maddpg")
HEURISTICS = ("lawnmower", "greedy", "formation", "random")
ENV_VERSION = "auv_search_v2"
STUDY_COMMIT = "f7242a306d"  # every run's code (PROTOCOL.md) ...
PPO_COMMIT = "cc91e5d1bd"  # ... but PS-PPO's (amendment 3: the copied env's blank observations fixed)


@dataclass(frozen=True)
class Run:
    configs: tuple[str, ...]
    method: str
    seed: int

    @property
    def name(self) -> str:
        return NAMES[self.configs]

    @property
    def trained(self) -> bool:
        return self.method not in HEURISTICS

    @property
    def commit(self) -> str:
        """The commit the protocol computes this run at."""
        return PPO_COMMIT if self.method == "ps_ppo" else STUDY_COMMIT

    @property
    def label(self) -> str:
        return f"{self.name} {self.method} seed {self.seed}"

    def folder(self, kind: str) -> str:
        return f"results/{self.name}/{kind}/method~{self.method}/scenario~default/seed~{self.seed}"

    def targets(self) -> list[str]:
        out = [f"{self.folder('eval')}/episodes.csv"]
        if self.trained and self.method != "ps_ppo":
            out.append(f"{self.folder('eval_best')}/episodes.csv")
        return out

    def files(self) -> dict[str, str]:
        """Stored name -> the file in the tree a finished run leaves."""
        files = {"final_episodes.csv": f"{self.folder('eval')}/episodes.csv",
                 "final_provenance.json": f"{self.folder('eval')}/provenance.json"}
        if self.trained:
            base = "ps_ppo" if self.method == "ps_ppo" else self.method
            files |= {"curve.csv": f"{self.folder('train')}/curve.csv",
                      "train_provenance.json": f"{self.folder('train')}/provenance.json",
                      "train_benchmark.tsv": f"results/{self.name}/benchmarks/train/{base}/default/seed{self.seed}.tsv",
                      "train.log": f"logs/{self.name}/train/{base}/default/seed{self.seed}.log"}
            if self.method != "ps_ppo":
                files |= {"best_episodes.csv": f"{self.folder('eval_best')}/episodes.csv"}
        return files


def protocol_queue() -> list[Run]:
    """The runs in PROTOCOL.md's order (section 4)."""
    runs = [Run(ARM_A, h, 0) for h in HEURISTICS]
    runs += [Run(ARM_A, m, s) for s in range(10) for m in (*LEARNERS, "ps_ppo")]
    runs += [Run(ARM_B, h, 0) for h in ("lawnmower", "random")]
    runs += [Run(ARM_B, m, s) for s in range(5) for m in ("per_cmaddpg", "maddpg")]
    runs += [Run(ARM_A, "per_cmaddpg_grouped", s) for s in range(10)]
    return runs


def stored(store: Path, run: Run) -> Path:
    return store / run.name / run.method / f"seed{run.seed}"


def held(store: Path, run: Run) -> bool:
    """Whether the store holds the run whole; a file that does not match its hash, a listed file
    missing, a file the manifest does not list, or a manifest cut short is refused in one line
    (studies/driver.py)."""
    from studies.driver import manifest_of

    folder = stored(store, run)
    if not (folder / "MANIFEST.json").exists():
        return False
    manifest_of(folder)
    return True


def train_cost(folder: Path) -> dict[str, float | int]:
    """A stored learner run's cost: the training's wall minutes over all its sessions (the
    provenance's ``segments``; Snakemake's benchmark times the last session only), the number of
    sessions, and the last session's CPU minutes and share of one core (the benchmark's
    ``cpu_time`` over its seconds: below 1 when the run shared its core)."""
    segments = json.loads((folder / "train_provenance.json").read_text()).get("segments") or []
    head, row = (line.split("\t") for line in (folder / "train_benchmark.tsv").read_text().splitlines()[:2])
    bench = dict(zip(head, row))
    seconds, cpu = float(bench["s"]), float(bench.get("cpu_time", "nan"))
    wall = sum(end - start for start, end in segments) if segments else seconds
    return {"wall_min": wall / 60, "sessions": max(1, len(segments)), "last_cpu_min": cpu / 60,
            "last_core_share": cpu / seconds if seconds > 0 else float("nan")}


def this_cpu_kind() -> str:
    """This machine's CPU kind (``runner.cpu_kind.recorded``), as a run started here would record it."""
    from runner.provenance import numerics  # torch, only once the driver asks
    return cpu_kind(numerics())


@dataclass(frozen=True)
class Cost:
    """A stored learner run's cost, with what it depends on: arm (config), method and CPU kind."""
    config: str
    method: str
    kind: str
    minutes: float  # the one session's CPU minutes, or every session's wall minutes (``one_session`` False)
    one_session: bool


def stored_costs(store: Path) -> list[Cost]:
    """Every stored learner run's cost (``train_cost``): CPU minutes where it trained in one session (a
    run that shared its core took longer on the clock), all its sessions' wall minutes where not."""
    costs = []
    for manifest in store.glob("*/*/seed*/MANIFEST.json"):
        meta = json.loads(manifest.read_text())
        if meta.get("train_wall_s"):
            cost = train_cost(manifest.parent)
            one = cost["sessions"] == 1 and not math.isnan(cost["last_cpu_min"])
            costs.append(Cost(meta["run"]["config"], meta["run"]["method"], cpu_kind(meta["cpu"]),
                              cost["last_cpu_min"] if one else cost["wall_min"], one))
    return costs


def expected_minutes(run: Run, costs: list[Cost], kind: str | None = None) -> float | None:
    """``run``'s expected job minutes on a quiet core: the median over the stored runs most like it, None
    where its method has none. Most like it: the same method, arm and CPU ``kind``, else the same method and
    arm, else the same method (an arm's settings and a CPU kind each move the cost: arm B's PER-CMADDPG runs
    took 34-41 CPU min on AVX2, arm A's 40-58 on AVX-512); arm C's runs count at PER-CMADDPG's until one of
    theirs is stored. Runs of one session count before resumed ones. A heuristic run counts as nothing."""
    if not run.trained:
        return 0.0
    methods = [run.method, "per_cmaddpg"] if run.method == "per_cmaddpg_grouped" else [run.method]
    for method in methods:
        for alike in (lambda c: c.config == run.name and c.kind == kind, lambda c: c.config == run.name,
                      lambda c: True):
            pool = [c for c in costs if c.method == method and alike(c)]
            if pool:
                return median([c.minutes for c in pool if c.one_session] or [c.minutes for c in pool])
    return None


def job_minutes_left(store: Path, todo: list[Run], kind: str | None = None) -> tuple[float, int]:
    """Expected job minutes of the runs still to compute, on a quiet core of ``kind``
    (``expected_minutes``), and how many of ``todo`` had no stored time to go on."""
    costs = stored_costs(store)
    each = [expected_minutes(run, costs, kind) for run in todo]
    return sum(m for m in each if m is not None), sum(m is None for m in each)


def starts_in_time(run: Run, store: Path, until: datetime | None, now: datetime, kind: str | None = None) -> bool:
    """Whether ``run`` may start now under ``--until``: its expected minutes on this ``kind`` end by ``until``
    (a run of a method with no stored time is started: nothing says it will not end in time)."""
    if until is None:
        return True
    minutes = expected_minutes(run, stored_costs(store), kind)
    return now + timedelta(minutes=minutes or 0.0) <= until


def where_it_is(store: Path, todo: list[Run], jobs: int, kind: str | None = None) -> str:
    """One line: runs stored, runs left and their expected job time on ``kind`` (``expected_minutes``), for
    the start and each stored run."""
    total = len(protocol_queue())
    minutes, unknown = job_minutes_left(store, todo, kind)
    line = f"{total - len(todo)} of {total} runs stored, {len(todo)} to compute"
    if todo:
        line += (f", about {minutes / 60:.1f} h of job time left on quiet cores at the stored runs' median CPU times"
                 + (f" on {kind}" if kind else "") +
                 f" ({minutes / 60 / max(1, jobs):.1f} h on {jobs} core{'s' if jobs != 1 else ''})")
        if unknown:
            line += f", {unknown} of them of a method with no stored run yet, not counted"
    return line


def store_run(tree: Path, store: Path, run: Run) -> Path:
    """Copy a finished run's files into the store with a manifest (written last: a folder
    without one is not a result)."""
    folder = stored(store, run)
    tmp = staged(tree, folder, run.files())
    train_prov, eval_prov = provenances(tmp, run.trained)
    wall = None
    if run.trained:
        lines = (tmp / "train_benchmark.tsv").read_text().splitlines()
        wall = float(lines[1].split("\t")[0])
    manifest = {
        "run": {"config": run.name, "configs": list(run.configs), "method": run.method, "seed": run.seed},
        "env_version": ENV_VERSION,
        "git_commit": (train_prov or eval_prov)["git_commit"],
        "cpu": (train_prov or eval_prov)["numerics"],
        "resumed_on_other_cpu": bool(train_prov and train_prov.get("resumed_on_other_cpu")),
        "train_wall_s": wall,
        "stored": datetime.now(UTC).isoformat(timespec="seconds"),
    }
    return sealed(tmp, folder, manifest)


def snakemake(tree: Path, run: Run, log: Path) -> int:
    cmd = [sys.executable, "-m", "snakemake", "--cores", "1", "--nolock", "--rerun-incomplete",
           "--rerun-triggers", "mtime", "--configfile", *run.configs, "--", *run.targets()]
    env = {**os.environ, "PYTHONPATH": str(tree)}
    with open(log, "a") as f:
        f.write(f"\n# {datetime.now(UTC).isoformat(timespec='seconds')} {' '.join(cmd)}\n")
        f.flush()
        return subprocess.run(cmd, check=False, cwd=tree, env=env, stdout=f, stderr=subprocess.STDOUT).returncode


def fixed_tree(tree: Path, commit: str, flag: str) -> Path:
    """``tree``, a checkout of ``commit`` (made where missing), refused at any other commit: a run
    computed elsewhere is not the protocol's."""
    root = HERE.parents[1]
    if not tree.exists():
        git(root, "worktree", "add", "--detach", str(tree), commit)
        print(f"headline study: made the worktree {tree} at {commit}", flush=True)
    head = git(tree, "rev-parse", "HEAD")
    if not head.startswith(commit):
        raise SystemExit(f"{flag} {tree} is at {head[:10]}, not at {commit} (PROTOCOL.md): "
                         f"remove it (git worktree remove {tree}) and run again")
    return tree


def main(argv: list[str] | None = None) -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    root = HERE.parents[1]
    ap.add_argument("--tree", type=Path, default=root / ".study-headline",
                    help=f"the checkout fixed at the study's commit ({STUDY_COMMIT}); made where missing")
    ap.add_argument("--ppo-tree", type=Path, default=root / ".study-headline-ppo",
                    help=f"the checkout fixed at PS-PPO's commit ({PPO_COMMIT}), made where missing while a PS-PPO "
                         "run is left")
    ap.add_argument("--store", type=Path, default=HERE / "runs", help="where finished runs are stored")
    ap.add_argument("--jobs", type=int, default=2, help="runs at a time (one core each)")
    ap.add_argument("--commit", action="store_true", help="commit each stored run in the store's repository")
    ap.add_argument("--dry-run", action="store_true", help="print the runs still to compute and stop")
    ap.add_argument("--until", metavar="HH:MM", help="start no run expected (at its method's median CPU time) to "
                                                    "end after this time, UTC: for a session that ends then, so "
                                                    "no run is cut midway; the same command resumes the rest")
    args = ap.parse_args(argv)
    until = deadline(args.until, datetime.now(UTC)) if args.until else None
    store = args.store.resolve()
    store.mkdir(parents=True, exist_ok=True)
    todo = [r for r in protocol_queue() if not held(store, r)]
    trees = {STUDY_COMMIT: fixed_tree(args.tree.resolve(), STUDY_COMMIT, "--tree")}
    if any(r.commit == PPO_COMMIT for r in todo):  # PROTOCOL.md, amendment 3
        trees[PPO_COMMIT] = fixed_tree(args.ppo_tree.resolve(), PPO_COMMIT, "--ppo-tree")
    kind = this_cpu_kind()
    print(f"headline study: {where_it_is(store, todo, args.jobs, kind)} ("
          + "; ".join(f"tree {t} at {commit}" for commit, t in trees.items()) + ")", flush=True)
    if args.dry_run or not todo:
        for r in todo:
            print(f"  {r.label}")
        return
    # the files every run reads, made once in each tree before runs share them
    for where, configs in sorted({(trees[r.commit], r.configs) for r in todo}):
        name = NAMES[configs]
        logs = where / "logs" / "headline_driver"
        logs.mkdir(parents=True, exist_ok=True)
        with open(logs / f"{name}_prepare.log", "a") as log:
            subprocess.run([sys.executable, "-m", "snakemake", "--cores", "1", "--nolock", "--configfile", *configs,
                            "--", f"results/{name}/scenarios/default.yaml", f"results/{name}/pipeline_config.yaml"],
                           cwd=where, env={**os.environ, "PYTHONPATH": str(where)}, check=True, stdout=log,
                           stderr=subprocess.STDOUT)
    work: queue.Queue[Run] = queue.Queue()
    for r in todo:
        work.put(r)
    lock = threading.Lock()
    failed: list[Run] = []
    unstarted: list[Run] = []

    def worker() -> None:
        while True:
            with lock:  # once a run is left for lack of time, so is every run after it (the protocol's order)
                try:
                    run = work.get_nowait()
                except queue.Empty:
                    return
                where = trees[run.commit]
                pid = running(where, run)
                if pid is None and (unstarted or not starts_in_time(run, store, until, datetime.now(UTC), kind)):
                    unstarted.append(run)
                    continue
            start = time.time()
            if pid is not None:
                print(f"[{time.strftime('%H:%M:%S')}] adopt  {run.label} (pid {pid}, still running from an earlier "
                      "driver: waiting for it)", flush=True)
                while running(where, run) is not None:
                    time.sleep(10)
            else:
                print(f"[{time.strftime('%H:%M:%S')}] start  {run.label}", flush=True)
            logs = where / "logs" / "headline_driver"
            rc = snakemake(where, run, logs / f"{run.name}_{run.method}_seed{run.seed}.log")
            with lock:
                if rc != 0:
                    failed.append(run)
                    print(f"[{time.strftime('%H:%M:%S')}] FAILED {run.label} (rc {rc}; "
                          f"{logs}/{run.name}_{run.method}_seed{run.seed}.log)", flush=True)
                    continue
                folder = store_run(where, store, run)
                took = (f"{train_cost(folder)['wall_min']:.1f} min of training" if run.trained
                        else f"{(time.time() - start) / 60:.1f} min")  # training: every session's, adopted or not
                if args.commit:
                    cpu = json.loads((folder / "MANIFEST.json").read_text())["cpu"]
                    commit(Path(git(store, "rev-parse", "--show-toplevel")), folder,
                           f"Headline study: {run.label} ({ENV_VERSION}, {cpu['cpu_model']} "
                           f"{cpu['torch_cpu_capability']}, {took})")
                left = [r for r in protocol_queue() if not held(store, r)]
                print(f"[{time.strftime('%H:%M:%S')}] stored {run.label} ({took}); "
                      f"{where_it_is(store, left, args.jobs, kind)}", flush=True)

    run_workers(worker, args.jobs)
    if unstarted:
        print(f"[{time.strftime('%H:%M:%S')}] not started: {len(unstarted)} runs, from {unstarted[0].label}, "
              f"the first expected to end after {until:%H:%M} UTC (--until); the same command resumes them",
              flush=True)
    if failed:
        raise SystemExit(f"{len(failed)} runs failed: {', '.join(r.label for r in failed)}")


if __name__ == "__main__":
    main()
