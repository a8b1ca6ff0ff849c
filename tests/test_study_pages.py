"""Every study page opens with the same block, and the README's studies table is made from them."""

from __future__ import annotations

import re

import pytest

from tools import studies_table


@pytest.mark.parametrize("name", studies_table.studies())
def test_every_study_page_opens_with_its_block(name):
    block = studies_table.block(studies_table.ROOT / "studies" / name / "README.md")
    assert re.search(r"`[^`]+`", block["reproduce"]), f"{name}: the reproduce cell names no command"
    assert block["conclusion"] and block["question"], name


def test_the_readmes_studies_table_is_the_pages_blocks():
    readme = (studies_table.ROOT / "README.md").read_text()
    assert readme == studies_table.readme_with_table(readme), "python -m tools.studies_table"
