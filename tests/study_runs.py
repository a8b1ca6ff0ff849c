"""The files a finished headline-study run leaves in its checkout, written for tests of the store and the report."""

from __future__ import annotations

import json


def write_finished(tree, run, table=lambda name, run: f"{name},seed\n1,{run.seed}\n", segments=None) -> None:
    """Every file of ``run.files()`` under ``tree``: provenance and the benchmark line as the pipeline writes
    them (the last session 2130.5 s on the clock, 1065.25 s of CPU; ``segments`` the training's sessions),
    every other file from ``table(name, run)`` (its text)."""
    for name, rel in run.files().items():
        path = tree / rel
        path.parent.mkdir(parents=True, exist_ok=True)
        if name.endswith("provenance.json"):
            path.write_text(json.dumps({"git_commit": "abc", "numerics": {"cpu_model": "AMD EPYC",
                                                                          "torch_cpu_capability": "AVX512"},
                                        "resumed_on_other_cpu": False,
                                        "segments": segments or [[0.0, 2130.5]]}))
        elif name.endswith(".tsv"):
            path.write_text("s\th:m:s\tmean_load\tcpu_time\n2130.5\t0:35:30\t50.0\t1065.25\n")
        else:
            path.write_text(table(name, run))
