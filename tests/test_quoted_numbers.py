"""The README and the documentation quote only numbers their results files hold.

``docs/index.rst``'s "Where it stands" table names, in its last column, the
file under ``benchmarks/results/`` each row comes from (as the README's table
does, checked by ``tests/test_docs.py``). A number typed by hand or left from
an older run fails here, so the front page cannot drift from the benchmarks.
"""

from __future__ import annotations

import re
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parent.parent
INDEX = ROOT / "docs" / "index.rst"
RESULTS = ROOT / "benchmarks" / "results"

pytestmark = pytest.mark.skipif(not INDEX.is_file(), reason=f"no docs/index.rst beside the tests ({INDEX})")


def _list_table_rows(text):
    """The rows of the page's list-tables, each a list of its cells' text."""
    rows, in_table = [], False
    for line in text.splitlines():
        if line.startswith(".. list-table::"):
            in_table = True
        elif line and not line[0].isspace():
            in_table = False  # the table ends at the next unindented line
        elif in_table and line.strip() and not line.lstrip().startswith(":"):
            row_start = re.match(r"^\s*\* - (.*)$", line)
            cell_start = re.match(r"^\s+- (.*)$", line)
            if row_start:
                rows.append([row_start.group(1)])
            elif cell_start:
                rows[-1].append(cell_start.group(1))
            else:  # a cell's text wrapped onto the next line
                rows[-1][-1] += " " + line.strip()
    return rows


def _numbers(cell):
    return [n.rstrip(",") for n in re.findall(r"\d[\d,]*(?:\.\d+)?", cell)]


def test_front_page_table_rows_name_a_results_file():
    rows = _list_table_rows(INDEX.read_text(encoding="utf-8"))
    results_rows = rows[1:]  # the first row is the header
    assert results_rows, "docs/index.rst has no results table"
    for row in results_rows:
        assert len(row) == 3, f"a row of the front page's table is not what / result / source: {row}"
        files = re.findall(r"[\w.-]+\.md", row[2])
        assert files and all((RESULTS / f).is_file() for f in files), f"no results file named in {row}"


def test_front_page_numbers_come_from_the_results_files():
    for what, result, source in _list_table_rows(INDEX.read_text(encoding="utf-8"))[1:]:
        text = "".join((RESULTS / f).read_text(encoding="utf-8") for f in re.findall(r"[\w.-]+\.md", source))
        for number in _numbers(result):
            found = number in text or number.replace(",", "") in text
            assert found, f"{number} (docs front page: {what!r}) is not in {source}"
