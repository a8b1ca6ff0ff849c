"""The committed quiet learner records (``perf/records/*.json``, one per CPU kind) as the
tables docs/performance.md shows: ``python -m perf.records``.

Each record is what ``python -m perf.learner --agents 3 6 9 --rounds 3 --steps 5 --threads 1
--flops --record FILE`` wrote with nothing else running (its ``conditions``): milliseconds per
full training step of PER-CMADDPG (env step, acting, storing, one update of every agent) at
batch 256, one thread.
"""

from __future__ import annotations

import json
from pathlib import Path

RECORDS = Path(__file__).resolve().parent / "records"


def table(record: dict) -> str:
    machine = record["machine"]
    peak = record.get("sgemm_peak_gflops_per_s")
    lines = [f"**{machine['cpu_model']} ({machine['torch_cpu_capability']})**, recorded {record['date'][:10]}"
             + (f", fp32 sgemm peak {peak:.0f} GFLOP/s at one thread" if peak else "") + ":", "",
             "| AUVs | full step (ms) | per-agent loop (ms) | speed-up | one update: GFLOP, ms, share of peak "
             "| paper-scale run (h) | replay at 5e5 (GiB) |", "|---|---|---|---|---|---|---|"]
    for n, e in sorted(record["agents"].items(), key=lambda kv: int(kv[0])):
        update = (f"{e['update_gflop']:.2f}, {e['update_ms']:.1f}, {e['update_gflops_per_s'] / peak:.0%}"
                  if "update_gflop" in e and peak else "not measured")
        lines.append(f"| {n} | {e['batched_ms_per_step']:.1f} | {e['reference_ms_per_step']:.1f} | "
                     f"{e['reference_ms_per_step'] / e['batched_ms_per_step']:.2f}x | {update} | "
                     f"{e['paper_scale_hours']:.1f} | {e['replay_gib_at_5e5']:.2f} |")
    return "\n".join(lines)


def main() -> None:
    for path in sorted(RECORDS.glob("*.json")):
        print(table(json.loads(path.read_text())) + f"\n\n(`perf/records/{path.name}`)\n")


if __name__ == "__main__":
    main()
