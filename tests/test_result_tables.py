"""A result table is read only whole: a row cut mid-line, or a row of another width, is refused
in one line naming the file and the line (runner.files.read_table), wherever the suite reads
results: the aggregate, load_results, and a study's stored runs."""

from __future__ import annotations

import pandas as pd
import pytest

from analysis.aggregate import ResultError, read_result
from analysis.load import load_results
from runner.files import TableError, read_table, write_table


def _table(path):
    write_table(path, pd.DataFrame({"method": ["a", "b", "c"], "exploration_rate": [0.5, 0.25, 0.125],
                                    "uncertainty": [1.0, 2.0, 3.0]}))
    return path


@pytest.mark.parametrize("name", ["episodes.csv", "series.csv.gz"])
def test_a_whole_table_reads_as_pandas_reads_it(tmp_path, name):
    path = _table(tmp_path / name)
    pd.testing.assert_frame_equal(read_table(path), pd.read_csv(path))


def test_a_row_cut_mid_line_is_refused_naming_the_file_and_line(tmp_path):
    path = _table(tmp_path / "episodes.csv")
    text = path.read_text()
    path.write_text(text[:-4])  # inside the last row's number: "3.0\n" -> "3" would read as another number
    with pytest.raises(TableError, match=r"episodes.csv:4: the last line is cut"):
        read_table(path)
    path.write_text(text.replace("b,0.25,2.0", "b,0.25"))
    with pytest.raises(TableError, match=r"episodes.csv:3: 2 fields where the header has 3"):
        read_table(path)


def test_the_aggregate_and_load_results_refuse_a_cut_row_in_one_line(tmp_path):
    folder = tmp_path / "run"
    folder.mkdir()
    path = _table(folder / "episodes.csv")
    path.write_text(path.read_text()[:-6])
    with pytest.raises(ResultError) as info:
        read_result(path, ("method",))
    assert "\n" not in str(info.value) and "episodes.csv:4" in str(info.value)
    with pytest.raises(TableError, match="episodes.csv:4"):
        load_results(folder)


def test_a_cut_gzip_table_is_refused(tmp_path):
    path = _table(tmp_path / "series.csv.gz")
    path.write_bytes(path.read_bytes()[:-8])
    with pytest.raises(TableError, match="unreadable"):
        read_table(path)
