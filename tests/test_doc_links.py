"""Every pointer the repository's pages and comments give to another page still leads there.

Two kinds are checked over the tracked files: a Markdown link to a relative path (and its
``#anchor``, as GitHub spells a heading's anchor), and a section named in prose, ``path.md,
"A heading"``, whose quoted words must begin a heading of that page. Pages move between
sessions (the study logs left docs/model.md); a pointer that no longer resolves sends a reader
to nothing. The CHANGELOG and the ``historical_v1/`` reports are history: they name where
things were when they were written, and are not checked.
"""

from __future__ import annotations

import re
import subprocess
from functools import cache
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
LINK = re.compile(r"\[[^\]]*\]\(([^)\s]+)\)")
SECTION = re.compile(r"([\w./-]+\.md),? \"([^\"]+)\"")
FENCE = re.compile(r"^\s*(```|~~~)")


def tracked(*patterns: str) -> list[Path]:
    """The tracked files matching ``patterns``, less the history pages."""
    try:
        out = subprocess.run(["git", "ls-files", "--", *patterns], cwd=ROOT, capture_output=True, text=True,
                             check=True).stdout
    except (OSError, subprocess.CalledProcessError):
        pytest.skip("not a git checkout: the tracked files are unknown")
    return [ROOT / f for f in out.splitlines()
            if f != "CHANGELOG.md" and "historical_v1/" not in f and (ROOT / f).is_file()]


def slug(heading: str) -> str:
    """GitHub's anchor for a heading: lower case, punctuation dropped, spaces as hyphens."""
    text = re.sub(r"[^\w\- ]", "", heading.strip().lower())
    return text.replace(" ", "-")


@cache
def headings(page: Path) -> tuple[str, ...]:
    """The headings of a Markdown page, outside code fences."""
    out, fenced = [], False
    for line in page.read_text().splitlines():
        if FENCE.match(line):
            fenced = not fenced
        elif not fenced and line.startswith("#"):
            out.append(line.lstrip("#").strip())
    return tuple(out)


@cache
def anchors(page: Path) -> frozenset[str]:
    """Every anchor GitHub gives the page's headings (a repeated heading gets -1, -2, ...)."""
    seen: dict[str, int] = {}
    out = set()
    for h in headings(page):
        s = slug(h)
        out.add(s if s not in seen else f"{s}-{seen[s]}")
        seen[s] = seen.get(s, 0) + 1
    return frozenset(out)


def resolve(source: Path, target: str) -> Path | None:
    """A relative path from ``source``'s folder, else from the repository's root."""
    for base in (source.parent, ROOT):
        path = (base / target).resolve()
        if path.exists():
            return path
    return None


def name(path: Path) -> str:
    return str(path.relative_to(ROOT)) if path.is_relative_to(ROOT) else path.name


def link_problems(page: Path) -> list[str]:
    problems = []
    text = re.sub(r"```.*?```", "", page.read_text(), flags=re.S)
    for m in LINK.finditer(text):
        target = m.group(1)
        if re.match(r"[a-z]+:", target) or target.startswith("<"):
            continue
        path_part, _, anchor = target.partition("#")
        path = (page.parent / path_part).resolve() if path_part else page
        if not path.exists():
            problems.append(f"{target}: no such file")
        elif anchor and path.is_file() and path.suffix == ".md" and anchor not in anchors(path):
            problems.append(f"{target}: no heading with that anchor in {name(path)}")
    return problems


def section_problems(source: Path) -> list[str]:
    # a quote may run over a line break, past a comment's '#' or a docstring's indent
    text = re.sub(r"\s*\n\s*(#+\s*)?", " ", source.read_text())
    problems = []
    for m in SECTION.finditer(text):
        target, quoted = m.groups()
        path = resolve(source, target)
        if path is None:
            problems.append(f'{target}, "{quoted}": no such file')
        elif not any(h.lower().startswith(quoted.lower().rstrip(".,;:")) for h in headings(path)):
            problems.append(f'{target}, "{quoted}": no heading of {name(path)} begins so')
    return problems


def test_markdown_links_lead_to_a_file_and_heading():
    pages = tracked("*.md")
    assert pages
    problems = {str(p.relative_to(ROOT)): link_problems(p) for p in pages}
    assert not {k: v for k, v in problems.items() if v}


def test_a_section_named_in_prose_is_a_heading_of_that_page():
    sources = [p for p in tracked("*.md", "*.py", "*.yaml", "*.yml", "Snakefile", "*.smk")
               if p != Path(__file__).resolve()]  # this file's own examples name pages that do not exist
    problems = {str(p.relative_to(ROOT)): section_problems(p) for p in sources}
    assert not {k: v for k, v in problems.items() if v}


def test_the_checks_see_a_stale_pointer(tmp_path):
    page = tmp_path / "page.md"
    (tmp_path / "other.md").write_text("# Title\n\n## The env, by CPU kind\n\n```\n# not a heading\n```\n")
    page.write_text('[gone](missing.md) [ok](other.md#the-env-by-cpu-kind) [bad](other.md#not-a-heading)\n'
                    'see other.md, "The env,\n# by CPU kind" and other.md, "The floor"\n')
    assert link_problems(page) == ["missing.md: no such file",
                                   "other.md#not-a-heading: no heading with that anchor in other.md"]
    assert section_problems(page) == ['other.md, "The floor": no heading of other.md begins so']
