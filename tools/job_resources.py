"""What each rule's jobs ask a SLURM cluster for, read from the pipeline's own dry run through
``profiles/slurm`` (so the figures are the profile's and the Snakefile's, never written by hand; the workflow
profile's compact console is turned off, so every job's resources are printed).

Usage: ``python -m tools.job_resources config/paper.yaml [more configs]``.
"""

from __future__ import annotations

import re
import subprocess
import sys
from collections import defaultdict
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]


def resources(config: str) -> dict[str, dict[str, list[int]]]:
    """rule -> {"runtime": [...], "mem_mb": [...]} of every job a dry run lists."""
    out = subprocess.run([sys.executable, "-m", "snakemake", "-n", "--forceall", "--profile", "profiles/slurm",
                          "--workflow-profile", "none", "--configfile", config], cwd=ROOT, capture_output=True, text=True, check=True).stdout
    found: dict[str, dict[str, list[int]]] = defaultdict(lambda: defaultdict(list))
    rule = None
    for line in out.splitlines():
        if m := re.match(r"\s*(?:local)?rule (\w+):", line):
            rule = m.group(1)
        elif rule and "resources:" in line:
            for key in ("runtime", "mem_mb"):
                if m := re.search(rf"\b{key}=(\d+)", line):
                    found[rule][key].append(int(m.group(1)))
    return found


def main() -> None:
    for config in sys.argv[1:] or ["config/paper.yaml"]:
        print(f"{config} (through profiles/slurm):")
        for rule, res in sorted(resources(config).items()):
            if not res.get("runtime"):
                continue
            rt, mem = res["runtime"], res.get("mem_mb", [0])
            print(f"  {rule:<26} {len(rt):4d} jobs  runtime {min(rt)}-{max(rt)} min ({max(rt) / 60:.1f} h at most)"
                  f"  mem {min(mem) / 1000:.1f}-{max(mem) / 1000:.1f} GB")


if __name__ == "__main__":
    main()
