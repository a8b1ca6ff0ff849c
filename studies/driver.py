"""A study's runs in its protocol's order, a few at a time, each stored with its files' SHA-256
hashes and committed as it finishes (studies/<name>/run.py gives the order; this does the rest).

Every run is computed by the pipeline in a checkout fixed at the study's commit (a git worktree
the driver makes where it is missing), one ``snakemake`` per run, so the protocol's order holds
and a finished run is stored at once; the store (``studies/<name>/runs/``) and its commits are the
calling checkout's. A run already in the store (hashes checked) is skipped, so the same command
resumes in a later session, on a fresh clone too; a stored file whose hash does not match its
manifest is refused. A run killed midway resumes from its checkpoint in the tree
(``checkpoints/``) where the tree survives. A stored run keeps the policies it deployed (small
files), so any run can be scored again on new seeds.
"""

from __future__ import annotations

import argparse
import hashlib
import json
import os
import shutil
import subprocess
import sys
import threading
import time
from dataclasses import dataclass, field
from datetime import UTC, datetime, timedelta
from pathlib import Path
from statistics import median
from typing import Callable

ROOT = Path(__file__).resolve().parents[1]
HEURISTICS = ("lawnmower", "greedy", "formation", "random")
ENV_VERSION = "auv_search_v2"


@dataclass(frozen=True)
class Run:
    """One training seed of one method on one scenario of one config (heuristics: seed 0)."""
    name: str                    # the config's ``name``: results/<name>/
    configs: tuple[str, ...]     # --configfile, base first
    method: str
    seed: int
    scenario: str = "default"
    best: bool = True            # its best-on-validation policy is scored too
    snapshots: tuple[int, ...] = ()  # episodes whose snapshot policies are scored too
    eval_args: tuple[str, ...] = field(default=(), compare=False)  # auv-evaluate's seed flags, for snapshots

    @property
    def trained(self) -> bool:
        return self.method not in HEURISTICS

    @property
    def label(self) -> str:
        where = "" if self.scenario == "default" else f" at {self.scenario}"
        return f"{self.name} {self.method}{where} seed {self.seed}"

    def folder(self, kind: str) -> str:
        return f"results/{self.name}/{kind}/method~{self.method}/scenario~{self.scenario}/seed~{self.seed}"

    def targets(self) -> list[str]:
        out = [f"{self.folder('eval')}/episodes.csv"]
        if self.trained and self.best:
            out.append(f"{self.folder('eval_best')}/episodes.csv")
        return out

    def files(self) -> dict[str, str]:
        """Stored name -> the file in the tree a finished run leaves."""
        files = {"final_episodes.csv": f"{self.folder('eval')}/episodes.csv",
                 "final_provenance.json": f"{self.folder('eval')}/provenance.json"}
        if not self.trained:
            return files
        train = self.folder("train")
        files |= {"curve.csv": f"{train}/curve.csv", "train_provenance.json": f"{train}/provenance.json",
                  "policy.pt": f"{train}/policy.pt",
                  "train_benchmark.tsv": f"results/{self.name}/benchmarks/train/{self.method}/{self.scenario}/"
                                         f"seed{self.seed}.tsv",
                  "train.log": f"logs/{self.name}/train/{self.method}/{self.scenario}/seed{self.seed}.log"}
        if self.best:
            files |= {"best_episodes.csv": f"{self.folder('eval_best')}/episodes.csv",
                      "policy_best.pt": f"{train}/policy_best.pt"}
        for k in self.snapshots:
            files |= {f"ep{k}_episodes.csv": f"{self.folder(f'eval_ep{k}')}/episodes.csv",
                      f"ep{k}_best_episodes.csv": f"{self.folder(f'eval_best_ep{k}')}/episodes.csv",
                      f"policy_ep{k}.pt": f"{train}/policy_ep{k}.pt",
                      f"policy_best_ep{k}.pt": f"{train}/policy_best_ep{k}.pt"}
        return files


@dataclass(frozen=True)
class Study:
    """What a study's run.py hands the driver."""
    name: str
    commit: str                                   # every run's code (the protocol's)
    store: Path                                   # studies/<name>/runs
    queue: Callable[[Path], list[Run]]            # the runs in the protocol's order, given the store
    total: Callable[[], int]                      # how many runs the protocol has in all
    tree: Path = field(default=Path())            # the worktree fixed at ``commit`` (default .study-<name>)
    prior: Callable[[Run], float] | None = None   # a run's minutes as the protocol estimated them


def sha256(path: Path) -> str:
    return hashlib.sha256(path.read_bytes()).hexdigest()


def stored(store: Path, run: Run) -> Path:
    return store / run.name / run.scenario / run.method / f"seed{run.seed}"


def manifest_of(folder: Path) -> dict:
    """A stored run's manifest, every listed file's hash checked and no file unlisted; any fault is
    refused in one line naming the file (runner.manifest)."""
    from runner.manifest import verify

    return verify(folder, "stored run")


_VERIFIED: set[Path] = set()  # stored runs whose hashes this process has checked


def held(store: Path, run: Run) -> bool:
    """Whether the store holds the run whole (every hash checked, once a process)."""
    folder = stored(store, run)
    if folder in _VERIFIED:
        return True
    if not (folder / "MANIFEST.json").exists():
        return False
    manifest_of(folder)
    _VERIFIED.add(folder)
    return True


def train_minutes(folder: Path) -> float:
    """A stored learner run's training wall minutes over all its sessions (the provenance's
    ``segments``; Snakemake's benchmark times the last session only)."""
    segments = json.loads((folder / "train_provenance.json").read_text()).get("segments") or []
    if segments:
        return sum(end - start for start, end in segments) / 60
    head, row = ((folder / "train_benchmark.tsv").read_text().splitlines()[i].split("\t") for i in (0, 1))
    return float(dict(zip(head, row))["s"]) / 60


def expected_minutes(run: Run, store: Path, queue: list[Run], prior: Callable[[Run], float] | None = None
                     ) -> float | None:
    """The median training minutes of the stored runs of the same config, method and scenario,
    else of the same config and method, else the protocol's estimate (``prior``), else None
    (a heuristic: 0)."""
    if not run.trained:
        return 0.0
    done = [r for r in queue if r.trained and (stored(store, r) / "MANIFEST.json").exists()]
    for alike in (lambda r: r.name == run.name and r.method == run.method and r.scenario == run.scenario,
                  lambda r: r.name == run.name and r.method == run.method):
        pool = [train_minutes(stored(store, r)) for r in done if alike(r)]
        if pool:
            return median(pool)
    return prior(run) if prior else None


def where_it_is(study: Study, jobs: int) -> str:
    queue = study.queue(study.store)
    todo = [r for r in queue if not held(study.store, r)]
    each = [expected_minutes(r, study.store, queue, study.prior) for r in todo]
    known = sum(m for m in each if m is not None)
    line = f"{len(queue) - len(todo)} of {study.total()} runs stored"
    if todo:
        line += (f", {len(todo)} queued: about {known / 60:.1f} h of job time at the stored runs' median times "
                 f"(the protocol's estimate where none is stored; {known / 60 / max(1, jobs):.1f} h on {jobs} "
                 f"core{'s' if jobs != 1 else ''})")
    if len(queue) < study.total():
        line += f"; {study.total() - len(queue)} more queued once the runs they depend on are stored"
        unknown = sum(m is None for m in each)
        if unknown:
            line += f", {unknown} of a kind with no stored run yet, not counted"
    return line


def git(tree: Path, *args: str) -> str:
    return subprocess.run(["git", "-C", str(tree), *args], check=True, capture_output=True, text=True).stdout.strip()


def staged(tree: Path, folder: Path, files: dict[str, str]) -> Path:
    """A stored run's files copied beside its folder (``<folder>.tmp``), before its manifest."""
    tmp = folder.with_name(folder.name + ".tmp")
    shutil.rmtree(tmp, ignore_errors=True)
    tmp.mkdir(parents=True)
    for name, src in files.items():
        shutil.copy2(tree / src, tmp / name)
    return tmp


def sealed(tmp: Path, folder: Path, fields: dict) -> Path:
    """The staged files hashed into their manifest, written last, and moved into place: a folder
    without a manifest is not a result."""
    files = {name: sha256(tmp / name) for name in sorted(p.name for p in tmp.iterdir())}
    (tmp / "MANIFEST.json").write_text(json.dumps({**fields, "files": files}, indent=1, sort_keys=True) + "\n")
    shutil.rmtree(folder, ignore_errors=True)
    tmp.rename(folder)
    return folder


def provenances(tmp: Path, trained: bool) -> tuple[dict | None, dict]:
    """A staged run's training provenance (None for a heuristic) and its final evaluation's."""
    train = json.loads((tmp / "train_provenance.json").read_text()) if trained else None
    return train, json.loads((tmp / "final_provenance.json").read_text())


def store_run(tree: Path, store: Path, run: Run) -> Path:
    """Copy a finished run's files into the store with a manifest (written last: a folder
    without one is not a result)."""
    folder = stored(store, run)
    tmp = staged(tree, folder, run.files())
    train_prov, eval_prov = provenances(tmp, run.trained)
    prov = train_prov or eval_prov
    manifest = {
        "run": {"config": run.name, "configs": list(run.configs), "method": run.method, "scenario": run.scenario,
                "seed": run.seed},
        "env_version": prov.get("env_version", ENV_VERSION),
        "git_commit": prov["git_commit"],
        "cpu": prov["numerics"],
        "resumed_on_other_cpu": bool(train_prov and train_prov.get("resumed_on_other_cpu")),
        "resumed_at_other_commit": bool(train_prov and train_prov.get("resumed_at_other_commit")),
        "train_minutes": train_minutes(tmp) if run.trained else None,
        "stored": datetime.now(UTC).isoformat(timespec="seconds"),
    }
    return sealed(tmp, folder, manifest)


def commit(repo: Path, folder: Path, message: str) -> None:
    """Commit one stored run alone (other changes in the checkout stay as they are)."""
    for attempt in range(30):
        try:
            git(repo, "add", "--", str(folder))
            git(repo, "commit", "-q", "-m", message, "--", str(folder))
            return
        except subprocess.CalledProcessError as err:  # another git command holds the index
            if "index.lock" not in (err.stderr or "") or attempt == 29:
                raise SystemExit(f"git {' '.join(err.cmd[3:])}: {err.stderr.strip()}") from err
            time.sleep(2)


def _tree_env(tree: Path) -> dict[str, str]:
    return {**os.environ, "PYTHONPATH": str(tree)}


def compute(tree: Path, run: Run, log: Path) -> int:
    """The run's pipeline targets, then its snapshot policies scored as the final one is."""
    cmd = [sys.executable, "-m", "snakemake", "--cores", "1", "--nolock", "--rerun-incomplete",
           "--rerun-triggers", "mtime", "--configfile", *run.configs, "--", *run.targets()]
    with open(log, "a") as f:
        f.write(f"\n# {datetime.now(UTC).isoformat(timespec='seconds')} {' '.join(cmd)}\n")
        f.flush()
        rc = subprocess.run(cmd, check=False, cwd=tree, env=_tree_env(tree), stdout=f, stderr=subprocess.STDOUT)
        if rc.returncode != 0:
            return rc.returncode
        for k in run.snapshots:
            for policy, kind in ((f"policy_ep{k}.pt", f"eval_ep{k}"), (f"policy_best_ep{k}.pt", f"eval_best_ep{k}")):
                if (tree / run.folder(kind) / "episodes.csv").exists():
                    continue
                ev = [sys.executable, "-m", "runner.cli", "evaluate", "--method", run.method,
                      "--policy", f"{run.folder('train')}/{policy}",
                      "--scenario", f"results/{run.name}/scenarios/{run.scenario}.yaml",
                      "--scenario-name", run.scenario, "--seed", str(run.seed), *run.eval_args,
                      "--out", run.folder(kind)]
                f.write(f"# {' '.join(ev)}\n")
                f.flush()
                rc = subprocess.run(ev, check=False, cwd=tree, env=_tree_env(tree), stdout=f, stderr=subprocess.STDOUT)
                if rc.returncode != 0:
                    return rc.returncode
    return 0


def running(tree: Path, run: Run) -> int | None:
    """The pid of a live ``snakemake`` computing ``run`` in ``tree`` (an earlier driver's, stopped
    while its runs went on), or None: a second one would write the same files."""
    target = run.targets()[0]
    for proc in Path("/proc").glob("[0-9]*"):
        try:
            args = (proc / "cmdline").read_bytes().split(b"\0")
            if b"snakemake" in args and target.encode() in args and Path(os.readlink(proc / "cwd")) == tree:
                return int(proc.name)
        except OSError:
            continue
    return None


def fixed_tree(study: Study) -> Path:
    """The study's worktree at its commit, made where missing; refused where it is at another commit."""
    tree = (study.tree if study.tree != Path() else ROOT / f".study-{study.name}").resolve()
    if not study.commit:
        raise SystemExit(f"{study.name}: no study commit is set yet (run.py's STUDY_COMMIT); the protocol names it "
                         "before the first run")
    if not tree.exists():
        git(ROOT, "worktree", "add", "--detach", str(tree), study.commit)
        print(f"{study.name}: made the study's worktree {tree} at {study.commit}", flush=True)
    head = git(tree, "rev-parse", "HEAD")
    if not head.startswith(study.commit):
        raise SystemExit(f"{tree} is at {head[:10]}, not at the study's commit {study.commit} (PROTOCOL.md): "
                         f"remove it (git worktree remove {tree}) and run again")
    return tree


def deadline(text: str, now: datetime) -> datetime:
    """``--until HH:MM`` (UTC): the next such time from ``now``."""
    try:
        hour, minute = (int(part) for part in text.split(":"))
        at = now.replace(hour=hour, minute=minute, second=0, microsecond=0)
    except ValueError as err:
        raise SystemExit(f"--until {text!r}: give the time as HH:MM (UTC), e.g. --until 16:20") from err
    return at if at > now else at + timedelta(days=1)


def prepare(tree: Path, runs: list[Run]) -> None:
    """The files every run of a config reads, made once per config before runs share them."""
    logs = tree / "logs" / "study_driver"
    logs.mkdir(parents=True, exist_ok=True)
    for configs in sorted({r.configs for r in runs}):
        name = next(r.name for r in runs if r.configs == configs)
        scenarios = sorted({f"results/{name}/scenarios/{r.scenario}.yaml" for r in runs if r.configs == configs})
        with open(logs / f"{name}_prepare.log", "a") as log:
            subprocess.run([sys.executable, "-m", "snakemake", "--cores", "1", "--nolock", "--configfile", *configs,
                            "--", *scenarios, f"results/{name}/pipeline_config.yaml"], cwd=tree, env=_tree_env(tree),
                           check=True, stdout=log, stderr=subprocess.STDOUT)


def run_workers(worker: Callable[[], None], jobs: int) -> None:
    """``jobs`` threads of ``worker``, each taking runs from the queue until none is left."""
    threads = [threading.Thread(target=worker) for _ in range(max(1, jobs))]
    for t in threads:
        t.start()
    for t in threads:
        t.join()


def main(study: Study, argv: list[str] | None = None) -> None:
    ap = argparse.ArgumentParser(description=f"Run the {study.name} study's runs in its protocol's order "
                                             f"(studies/{study.name}/PROTOCOL.md).")
    ap.add_argument("--jobs", type=int, default=2, help="runs at a time (one core each)")
    ap.add_argument("--commit", action="store_true", help="commit each stored run in this checkout")
    ap.add_argument("--dry-run", action="store_true", help="print the runs queued and stop")
    ap.add_argument("--until", metavar="HH:MM", help="start no run expected (at the stored runs' median time) to end "
                                                    "after this time, UTC; the same command resumes the rest")
    args = ap.parse_args(argv)
    until = deadline(args.until, datetime.now(UTC)) if args.until else None
    study.store.mkdir(parents=True, exist_ok=True)
    print(f"{study.name} study: {where_it_is(study, args.jobs)}", flush=True)
    if args.dry_run:
        for r in study.queue(study.store):
            if not held(study.store, r):
                print(f"  {r.label}")
        return
    tree = fixed_tree(study)
    lock = threading.Lock()
    started: set[Run] = set()
    failed: list[Run] = []
    late: list[Run] = []

    def next_run() -> Run | None:
        """The first queued run neither stored nor started; None once nothing is left to start. A run
        that waits on others (a queue that grows as runs are stored) is found once they are."""
        while True:
            with lock:
                queue = study.queue(study.store)
                left = [r for r in queue if r not in started and not held(study.store, r)]
                if left and not late:
                    run = left[0]
                    minutes = expected_minutes(run, study.store, queue, study.prior) or 0.0
                    if until is None or running(tree, run) or datetime.now(UTC) + timedelta(minutes=minutes) <= until:
                        started.add(run)
                        return run
                    late.append(run)
                if late or not (started - {r for r in queue if held(study.store, r)} - set(failed)):
                    return None
            time.sleep(20)  # runs in flight may queue more (a selection that reads them)

    def worker() -> None:
        while (run := next_run()) is not None:
            t0 = time.time()
            pid = running(tree, run)
            if pid is not None:
                print(f"[{time.strftime('%H:%M:%S')}] adopt  {run.label} (pid {pid}, an earlier driver's: waiting)",
                      flush=True)
                while running(tree, run) is not None:
                    time.sleep(10)
            else:
                print(f"[{time.strftime('%H:%M:%S')}] start  {run.label}", flush=True)
            with lock:
                prepare(tree, [run])
            log = tree / "logs" / "study_driver" / f"{run.name}_{run.scenario}_{run.method}_seed{run.seed}.log"
            rc = compute(tree, run, log)
            with lock:
                if rc != 0:
                    failed.append(run)
                    print(f"[{time.strftime('%H:%M:%S')}] FAILED {run.label} (rc {rc}; {log})", flush=True)
                    continue
                folder = store_run(tree, study.store, run)
                meta = json.loads((folder / "MANIFEST.json").read_text())
                took = (f"{meta['train_minutes']:.1f} min of training" if run.trained
                        else f"{(time.time() - t0) / 60:.1f} min")
                if args.commit:
                    kind = meta["cpu"].get("cpu_kind") or meta["cpu"].get("cpu_model", "?")
                    commit(Path(git(study.store, "rev-parse", "--show-toplevel")), folder,
                           f"{study.name.capitalize()} study: {run.label} ({meta['env_version']}, {kind}, "
                           f"{meta['cpu'].get('setting', 'native')} numerics, {took})")
                print(f"[{time.strftime('%H:%M:%S')}] stored {run.label} ({took}); {where_it_is(study, args.jobs)}",
                      flush=True)

    run_workers(worker, args.jobs)
    if late:
        print(f"[{time.strftime('%H:%M:%S')}] not started: from {late[0].label} on, the first expected to end after "
              f"{until:%H:%M} UTC (--until); the same command resumes them", flush=True)
    if failed:
        raise SystemExit(f"{len(failed)} runs failed: {', '.join(r.label for r in failed)}")
