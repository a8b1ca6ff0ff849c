"""Where a result came from: config, seed, versions, git commit, threads."""

from __future__ import annotations

import platform
import subprocess
import sys
from datetime import datetime, timezone
from importlib import metadata
from pathlib import Path
from typing import Any

import torch

PACKAGES = ("numpy", "torch", "gymnasium", "pettingzoo", "stable-baselines3", "supersuit", "pandas")


def git_commit() -> str:
    root = Path(__file__).resolve().parents[1]
    try:
        out = subprocess.run(["git", "-C", str(root), "rev-parse", "HEAD"], capture_output=True, text=True, timeout=10)
        # generated reports are outputs, not code: rewriting them does not make a run dirty
        dirty = subprocess.run(["git", "-C", str(root), "status", "--porcelain", "--untracked-files=no",
                                "--", ".", ":(exclude)reports"], capture_output=True, text=True, timeout=10)
        if out.returncode != 0:
            return "unknown"
        return out.stdout.strip() + ("-dirty" if dirty.stdout.strip() else "")
    except (OSError, subprocess.SubprocessError):
        return "unknown"


# Environment variables that change which float kernels run (and so the last bits of a
# training run): torch's dispatch level, MKL's conditional numerical reproducibility,
# oneDNN's ISA cap, OpenBLAS's core type, numpy's SIMD dispatch (the env's own arithmetic:
# its digest changes with it, tools/env_digest.py).
NUMERICS_ENV = ("ATEN_CPU_CAPABILITY", "MKL_CBWR", "ONEDNN_MAX_CPU_ISA", "DNNL_MAX_CPU_ISA", "OPENBLAS_CORETYPE",
                "NPY_DISABLE_CPU_FEATURES", "NPY_ENABLE_CPU_FEATURES", "MKL_ENABLE_INSTRUCTIONS", "AUV_NUMERICS",
                "OMP_NUM_THREADS", "MKL_NUM_THREADS", "OPENBLAS_NUM_THREADS")


def numpy_simd() -> list[str]:
    """numpy's SIMD dispatch targets in use (``numpy.show_runtime``'s "found"): the env's
    transcendental functions and reductions run the kernels of the highest."""
    try:
        from numpy._core._multiarray_umath import __cpu_dispatch__, __cpu_features__
    except ImportError:  # another numpy layout: not recorded
        return []
    return [f for f in __cpu_dispatch__ if __cpu_features__.get(f)]


def cpu_model() -> str:
    """The CPU's model name (``/proc/cpuinfo``; ``platform.processor()`` elsewhere)."""
    try:
        for line in Path("/proc/cpuinfo").read_text().splitlines():
            if line.startswith("model name"):
                return line.split(":", 1)[1].strip()
    except OSError:
        pass
    return platform.processor() or "unknown"


def numerics() -> dict[str, Any]:
    """What decides the float kernels a run uses: results are bit-identical only where the CPU
    kind's fingerprint (runner.cpu_kind) and the thread count match; the rest says why."""
    import os

    from runner import cpu_kind, numerics_setting

    return {
        "cpu_kind": cpu_kind.cpu_kind(),
        "fingerprint": cpu_kind.fingerprint(),
        "setting": numerics_setting.current(),
        "openblas_core": cpu_kind.openblas_core(),
        "cpu_model": cpu_model(),
        "torch_cpu_capability": torch.backends.cpu.get_cpu_capability(),
        "numpy_simd": numpy_simd(),
        "mkldnn_enabled": torch.backends.mkldnn.is_available(),
        "env": {k: os.environ.get(k) for k in NUMERICS_ENV if os.environ.get(k) is not None},
    }


def provenance(config: dict[str, Any], seed: int | None, threads: int) -> dict[str, Any]:
    versions = {}
    for name in PACKAGES:
        try:
            versions[name] = metadata.version(name)
        except metadata.PackageNotFoundError:
            versions[name] = None
    from benchmark.env import AUVSearchEnv

    return {
        "config": config,
        "env_version": AUVSearchEnv.metadata["name"],  # the task's version: results of two versions never mix
        "seed": seed,
        "threads": threads,
        "torch_threads": torch.get_num_threads(),
        "versions": {"python": sys.version.split()[0], **versions},
        "git_commit": git_commit(),
        "platform": platform.platform(),
        "numerics": numerics(),
        "created": datetime.now(timezone.utc).isoformat(timespec="seconds"),
    }


def _kind(machine: dict[str, Any]) -> Any:
    """What names a session's CPU kind: its fingerprint, or for a session recorded before kinds
    were fingerprints, its model, torch level and numpy dispatch."""
    return machine.get("fingerprint") or (machine.get("cpu_model"), machine.get("torch_cpu_capability"),
                                          tuple(machine.get("numpy_simd", [])))


def resumed_line(label: str, episode: int, machines: list[dict[str, Any]], commits: list[str],
                 of: int | None = None) -> str:
    """The resume line of a training run: where it resumes, and whether an earlier session ran at
    another commit or on another CPU kind (then the run is no longer one computation of one code
    on one kind: its numbers are not what an uninterrupted run gives)."""
    line = f"resuming {label} from episode {episode}" + (f" of {of}" if of is not None else "")
    now_commit, now_kind = commits[-1], _kind(machines[-1])
    other_commits = sorted({c for c in commits[:-1] if c != now_commit})
    other_kinds = [m.get("cpu_kind") or m.get("cpu_model", "?") for m in machines[:-1] if _kind(m) != now_kind]
    notes = []
    if other_commits:
        notes.append(f"earlier sessions ran at commit {', '.join(c[:10] for c in other_commits)}, this one at "
                     f"{now_commit[:10]}")
    if other_kinds:
        notes.append(f"earlier sessions ran on CPU kind {other_kinds[0]}, this one on "
                     f"{machines[-1].get('cpu_kind', '?')}")
    if notes:
        line += " (" + "; ".join(notes) + ": the run's numbers are no longer one computation's)"
    return line


def mark_sessions(prov: dict[str, Any], machines: list[dict[str, Any]], commits: list[str]) -> None:
    """Each session's CPU kind and commit in a run's provenance, and whether any differs from the last."""
    prov["machines"], prov["commits"] = machines, commits
    prov["resumed_on_other_cpu"] = any(_kind(m) != _kind(prov["numerics"]) for m in machines)
    prov["resumed_at_other_commit"] = any(c != prov["git_commit"] for c in commits)
