"""The README's table of studies, made from the block every study page opens with (question,
state, env version, config, cost, reproduce, conclusion), so the two never disagree.

    python -m tools.studies_table          # rewrite the README's table
    python -m tools.studies_table --check  # exit 1 if it differs (tests/test_study_pages.py)
"""

from __future__ import annotations

import argparse
import re
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
FIELDS = ("question", "state", "env version", "config", "cost", "reproduce", "conclusion")
ORDER = ("headline", "regime", "budget", "budget_fit", "ablations", "benchmarl", "learning", "detection", "speed")
START, END = "<!-- studies table: python -m tools.studies_table -->", "<!-- end of the studies table -->"


def block(page: Path) -> dict[str, str]:
    """The opening block of a study page: its title, then a two-column table of FIELDS in order."""
    lines = page.read_text().splitlines()
    rows = {}
    for line in lines[2:4 + len(FIELDS)]:
        m = re.fullmatch(r"\| ([a-z ]+) \| (.*) \|", line)
        if m and m.group(1) in FIELDS:
            rows[m.group(1)] = m.group(2)
    missing = [f for f in FIELDS if f not in rows]
    if lines[2:4] != ["| | |", "|---|---|"] or missing or list(rows) != list(FIELDS):
        raise ValueError(f"{page}: must open with its title, then the block | field | value | of {list(FIELDS)} in "
                         f"that order (missing: {missing})")
    return rows


def studies() -> list[str]:
    found = sorted(p.parent.name for p in (ROOT / "studies").glob("*/README.md"))
    return [s for s in ORDER if s in found] + [s for s in found if s not in ORDER]


def table() -> str:
    out = ["| study | question | state | env version |", "|---|---|---|---|"]
    for name in studies():
        b = block(ROOT / "studies" / name / "README.md")
        out.append(f"| [`studies/{name}/`](studies/{name}/) | {b['question']} | {b['state']} | {b['env version']} |")
    return "\n".join(out)


def readme_with_table(text: str) -> str:
    head, _, rest = text.partition(START)
    _, _, tail = rest.partition(END)
    if not rest:
        raise ValueError(f"README.md: no {START!r} marker")
    return f"{head}{START}\n{table()}\n{END}{tail}"


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--check", action="store_true")
    args = ap.parse_args()
    readme = ROOT / "README.md"
    now, new = readme.read_text(), readme_with_table(readme.read_text())
    if args.check:
        sys.exit(0 if now == new else "README.md: the studies table differs from the study pages' blocks; "
                                      "python -m tools.studies_table")
    readme.write_text(new)


if __name__ == "__main__":
    main()
