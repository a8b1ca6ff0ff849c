"""The tiny config through the SLURM profile on a live cluster, end to end, and its faults.

Usage (as root, on a machine of this kind; the cluster from ``tools/local_slurm.sh``)::

    tools/local_slurm.sh up
    python -m tools.slurm_e2e [--skip-faults]
    tools/local_slurm.sh down

1. Copies the working tree twice into a temp folder; runs ``config/tiny.yaml`` in one with
   ``snakemake --cores 2`` and in the other with ``snakemake --profile profiles/slurm``
   (every job an ``sbatch`` job; job status from ``squeue``, as the local cluster has no
   accounting database), and checks that every table of the two reports is byte-identical.
2. Faults, on a copy whose training is long enough to interrupt (``config`` below):
   a training job killed by ``scancel`` mid-run is resubmitted (the profile's ``retries``)
   and resumes from its checkpoint; a job over its ``runtime`` and one over its ``mem_mb``
   fail: Snakemake names the SLURM state (TIMEOUT; FAILED for memory, as this cluster has
   no cgroups, so slurmstepd kills the job itself) and the job's SLURM log, which says
   "Exceeded job memory limit".

Prints each step's wall time; exits non-zero on the first check that fails.
"""

from __future__ import annotations

import argparse
import filecmp
import re
import shutil
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import yaml

ROOT = Path(__file__).resolve().parents[1]
# the executor's status lines are read below; the workflow profile's compact console is turned off
SLURM = ["--profile", "profiles/slurm", "--workflow-profile", "none", "--slurm-status-command", "squeue",
         "--slurm-no-account", "--slurm-init-seconds-before-status-checks", "5"]
TABLES = ["summary.csv", "table3_fleet_size.csv", "table4_auv_speed.csv", "table5_sonar_radius.csv",
          "convergence.csv", "aggregate_iqm.csv", "probability_of_improvement.csv", "headline.md"]


def copy_tree(dest: Path) -> Path:
    """The working tree as git sees it (tracked and untracked files that are not ignored)."""
    files = subprocess.run(["git", "ls-files", "--cached", "--others", "--exclude-standard", "-z"], cwd=ROOT,
                           check=True, capture_output=True).stdout.decode().split("\0")
    for name in filter(None, files):
        src = ROOT / name
        if src.is_file():
            (dest / name).parent.mkdir(parents=True, exist_ok=True)
            shutil.copy2(src, dest / name)
    return dest


def snakemake(where: Path, *args: str, check: bool = True, log: Path | None = None) -> subprocess.CompletedProcess:
    cmd = [sys.executable, "-m", "snakemake", *args]
    print("+ (in", where.name + ")", " ".join(cmd), flush=True)
    with open(log or where / "snakemake.out", "w") as out:
        proc = subprocess.run(cmd, cwd=where, stdout=out, stderr=subprocess.STDOUT)
    if check and proc.returncode != 0:
        raise SystemExit(f"snakemake failed in {where}; see {log or where / 'snakemake.out'}")
    return proc


def same_tables(a: Path, b: Path) -> None:
    for name in TABLES:
        fa, fb = a / name, b / name
        if fa.exists() != fb.exists():
            raise SystemExit(f"{name}: present in one report only")
        if fa.exists() and not filecmp.cmp(fa, fb, shallow=False):
            raise SystemExit(f"{name}: the SLURM run's table differs from the local run's ({fa} vs {fb})")
    print(f"tables byte-identical: {', '.join(n for n in TABLES if (a / n).exists())}")


def fault_config(where: Path) -> Path:
    """tiny, one learner, training long enough to interrupt (checkpoints every episode)."""
    cfg = yaml.safe_load((where / "config/tiny.yaml").read_text())
    # --configfile merges over config/config.yaml key by key: restate every nested key
    cfg.update(name="faults", methods=["maddpg", "greedy"], train_seeds=[0], batch_seeds=False, gif=False,
               sweeps={"n_agents": [6], "auv_speed": [2.0], "sonar_radius": [200.0]},
               sensitivity={"methods": [], "sweeps": []}, scenario={"max_cycles": 200},
               sweep_learners=["maddpg"], ablations=[], plugins=[], grid={})  # tiny's paths need per_cmaddpg
    cfg["learner"] = {**cfg["learner"], "episodes": 80, "warmup_episodes": 1}
    path = where / "config/faults.yaml"
    path.write_text(yaml.safe_dump(cfg))
    return path


def wait_for(predicate, timeout: float, what: str) -> None:
    end = time.time() + timeout
    while time.time() < end:
        if predicate():
            return
        time.sleep(1)
    raise SystemExit(f"timed out waiting for {what}")


def squeue_ids(name_part: str) -> list[str]:
    out = subprocess.run(["squeue", "-h", "-t", "RUNNING", "-o", "%i %j %k"], capture_output=True, text=True).stdout
    return [line.split()[0] for line in out.splitlines() if name_part in line]


def faults(tmp: Path) -> None:
    where = copy_tree(tmp / "faults")
    fault_config(where)
    ckpts = where / "checkpoints/faults"
    # (a) scancel mid-training: resubmitted (the profile's retries) and resumed from the checkpoint
    started = time.time()
    log = where / "scancel.out"
    proc = subprocess.Popen([sys.executable, "-m", "snakemake", *SLURM, "--configfile", "config/faults.yaml",
                             "--allowed-rules", "resolved_config", "scenario_file", "train_maddpg_family",
                             "--", "results/faults/train/method~maddpg/scenario~default/seed~0/policy.pt"],
                            cwd=where, stdout=open(log, "w"), stderr=subprocess.STDOUT)
    def first_checkpoint() -> bool:
        if proc.poll() is not None:  # Snakemake ended before any training checkpoint: say why at once
            raise SystemExit(f"snakemake exited ({proc.returncode}) before the first checkpoint; see {log}:\n"
                             + "\n".join(log.read_text().splitlines()[-8:]))
        return any(ckpts.rglob("checkpoint-*.pt"))

    wait_for(first_checkpoint, 600, "the first checkpoint")
    wait_for(lambda: squeue_ids("train_maddpg_family") or squeue_ids("maddpg"), 60, "the running training job")
    time.sleep(3)
    job = (squeue_ids("train_maddpg_family") or squeue_ids("maddpg"))[0]
    subprocess.run(["scancel", job], check=True)
    print(f"scancel {job} after its first checkpoints")
    if proc.wait(timeout=1200) != 0:
        raise SystemExit(f"the scancelled job was not resubmitted to success; see {log}")
    train_log = where / "logs/faults/train/maddpg/default/seed0.log"
    if "resuming maddpg seed 0 from episode" not in train_log.read_text():
        raise SystemExit(f"the resubmitted job did not resume from its checkpoint; see {train_log}")
    print(f"(a) scancel: resubmitted and resumed from its checkpoint ({time.time() - started:.0f} s)")

    # (b) over runtime, (c) over mem_mb: SLURM ends the job, Snakemake says how
    for tag, resource, state, in_slurm_log in (
            ("timeout", "train_maddpg_family:runtime=1", "TIMEOUT", "DUE TO TIME LIMIT"),
            ("memory", "train_maddpg_family:mem_mb=60", "FAILED", "Exceeded job memory limit")):
        shutil.rmtree(where / "results/faults/train", ignore_errors=True)
        shutil.rmtree(ckpts, ignore_errors=True)
        started = time.time()
        log = where / f"{tag}.out"
        proc = snakemake(where, *SLURM, "--configfile", "config/faults.yaml", "--retries", "0",
                         "--set-resources", resource, "--allowed-rules", "resolved_config", "scenario_file",
                         "train_maddpg_family", "--",
                         "results/faults/train/method~maddpg/scenario~default/seed~0/policy.pt", check=False, log=log)
        text = log.read_text()
        if proc.returncode == 0 or f"SLURM status is: '{state}'" not in text:
            raise SystemExit(f"({tag}) expected a failure naming {state}; see {log}")
        slurm_log = Path(re.search(r"(/\S+/slurm_logs/\S+\.log)", text).group(1))
        if in_slurm_log not in slurm_log.read_text():
            raise SystemExit(f"({tag}) the job's SLURM log does not say {in_slurm_log!r}: {slurm_log}")
        line = next(l for l in text.splitlines() if state in l)
        print(f"({tag}) failed as it must ({time.time() - started:.0f} s): {line.strip()[:110]}; "
              f"its SLURM log: {in_slurm_log!r}")


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--skip-faults", action="store_true")
    parser.add_argument("--faults-only", action="store_true")
    parser.add_argument("--keep", action="store_true", help="keep the temp folder")
    args = parser.parse_args()
    if subprocess.run(["sinfo", "-h"], capture_output=True).returncode != 0:
        raise SystemExit("no SLURM cluster answers (sinfo); start one: tools/local_slurm.sh up")
    tmp = Path(tempfile.mkdtemp(prefix="slurm_e2e_"))
    try:
        if args.faults_only:
            faults(tmp)
            print("slurm faults ok")
            return
        local, slurm = copy_tree(tmp / "local"), copy_tree(tmp / "slurm")
        started = time.time()
        snakemake(local, "--cores", "2", "--configfile", "config/tiny.yaml")
        print(f"local run: {time.time() - started:.0f} s")
        started = time.time()
        snakemake(slurm, *SLURM, "--configfile", "config/tiny.yaml")
        print(f"SLURM run: {time.time() - started:.0f} s")
        same_tables(local / "reports/tiny", slurm / "reports/tiny")
        if not args.skip_faults:
            faults(tmp)
        print("slurm e2e ok")
    finally:
        if args.keep:
            print(f"kept {tmp}")
        else:
            shutil.rmtree(tmp, ignore_errors=True)


if __name__ == "__main__":
    main()
