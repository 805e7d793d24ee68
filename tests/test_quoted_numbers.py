"""The README and the documentation quote only numbers their results files hold.

``docs/index.rst``'s "Where it stands" table names, in its last column, the
file under ``benchmarks/results/`` each row comes from (as the README's table
does, checked by ``tests/test_docs.py``). A number typed by hand or left from
an older run fails here, so the front page cannot drift from the benchmarks.

The prose follows one rule, on README.md and every docs page but
``docs/user_guide/design_decisions.rst`` (the evidence page, whose "then"
numbers are history by design). In a paragraph that names a results file
(``benchmarks/results/peers.md``, or ``peers.md``), every measured number,
that is every decimal (0.435) and every number with a %, s, ms, frames/s or
MB after it, is one a named file holds: as written (``30,776`` for 30776,
``100 %`` for 100.00), or rounded from the file's more precise number
(97.62 from 97.618; an integer is never a rounding). A paragraph that names
no results file may quote no measured percentage with decimals. Parameters
are no measurements: numbers in inline code or math (``relaxed_margin=0.03``)
and "N % wider" / "N % of its width" (the relaxed search's margin said in
words) are not checked; a parameter written as a plain decimal in a citing
paragraph is, so write it as code. A history number (a before/after of an
older run or of a probe) belongs on the evidence page, not here.
"""

from __future__ import annotations

import re
from decimal import ROUND_HALF_UP, Decimal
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


# ---------------------------------------------------------------------------
# Prose: every paragraph of the README and of the docs pages (but the evidence
# page, design_decisions.rst, whose "before" numbers are history by design).

DOC_PAGES = [ROOT / "README.md", *sorted((ROOT / "docs").glob("*.rst")),
             *sorted((ROOT / "docs" / "user_guide").glob("*.rst"))]
PROSE_PAGES = [p for p in DOC_PAGES if p.name != "design_decisions.rst"]

# A number as written: 30,776 / 0.435 / 99 (a letter glued to it, as in
# HC040A14 or 1e-4, makes it no quoted number).
_NUMBER = re.compile(r"(?<![\w.,])(\d{1,3}(?:,\d{3})+|\d+)(\.\d+)?(?![\w]|\.\d)")
# Parameter values, not measurements: a number inside inline code
# (``relaxed_margin=0.03``, `--target-hit-rate 0.999`) or math, and "N % of
# its width" / "N % wider", the way the relaxed search's margin is said in words.
_CODE = re.compile(r"``.*?``|:math:`[^`]*`|`[^`]*`", re.S)
_WIDTH_SHARE = re.compile(r"\d+ ?% (?:wider|of (?:its|the interval's|their) width)")
# A measurement's unit after an integer: a share or a time (40 mm, 8 markers
# or 3 folds are the data's and the protocol's, not the method's result).
_UNIT = re.compile(r"\s?(?:%|s\b|ms\b|frames/s\b|MB\b)")
_CITED = re.compile(r"(?<![\w/.-])(?:benchmarks/results/)?([\w.-]+\.(?:md|csv|json))\b")


def _paragraphs(text):
    """The prose paragraphs of a page's text, each with the text of the table after it.

    Code (fenced or indented literal blocks, doctests, directives' bodies) and
    the README's Markdown tables (``tests/test_docs.py`` checks its results
    table) are left out; an RST table is read with the paragraph that
    introduces it, whose citation it shares.
    """
    text = re.sub(r"```.*?```", "", text, flags=re.S)  # Markdown code
    blocks = re.split(r"\n[ \t]*\n", text)
    paragraphs, in_code = [], False
    for block in blocks:
        lines = block.strip("\n").splitlines()
        if not lines:
            continue
        indented = lines[0][:1].isspace()
        if in_code and indented:  # the body of a literal block or directive
            continue
        in_code = False
        first = lines[0].lstrip()
        if first.startswith((">>>", "|", ".. ")):  # doctests, Markdown tables, directives
            # a directive's indented body (code-block, list-table, image) is no prose
            in_code = first.startswith(".. ") and not first.startswith(".. _")
            continue
        if block.rstrip().endswith("::"):
            in_code = True
        if re.fullmatch(r"=+(?:\s+=+)+", lines[0].strip()) and paragraphs:  # an RST table
            paragraphs[-1] = (paragraphs[-1][0], paragraphs[-1][1] + "\n" + block)
            continue
        paragraphs.append((lines[0].strip()[:70], block))
    return paragraphs


def _quoted_numbers(block):
    """The measured numbers a paragraph quotes: decimals, and numbers with %."""
    prose = _WIDTH_SHARE.sub("", _CODE.sub(" ", block))
    numbers = []
    for match in _NUMBER.finditer(prose):
        whole, decimals = match.group(1), match.group(2) or ""
        if decimals or _UNIT.match(prose, match.end()):
            numbers.append(whole.replace(",", "") + decimals)
    return numbers


def _file_numbers(files):
    text = "".join((RESULTS / f).read_text(encoding="utf-8") for f in files)
    return {m.group(1).replace(",", "") + (m.group(2) or "") for m in _NUMBER.finditer(text)}


def _held(number, held):
    """Whether the files hold the number: as written, or more precise and rounding to it.

    An integer (``100 %``) may be written with zeros (``100.00``) but is not
    a rounding: ``66 %`` is not taken from ``65.71``.
    """
    if number in held:
        return True
    decimals = len(number.partition(".")[2])
    for value in held:
        if len(value.partition(".")[2]) > decimals:
            if Decimal(value) == Decimal(number):
                return True
            rounded = Decimal(value).quantize(Decimal(1).scaleb(-decimals), rounding=ROUND_HALF_UP)
            if decimals and str(rounded) == number:
                return True
    return False


def _cited_files(block):
    return sorted({f for f in _CITED.findall(block) if (RESULTS / f).is_file()})


def _misquotes(text):
    """(paragraph, number, files) for every number a page's text quotes that no file it cites holds."""
    wrong = []
    for start, block in _paragraphs(text):
        files = _cited_files(block)
        if files:
            held = _file_numbers(files)
            wrong += [(start, n, files) for n in _quoted_numbers(block) if not _held(n, held)]
        else:  # a measured percentage (0.44 %) must say where it comes from
            wrong += [(start, n, "no results file") for n in _quoted_numbers(block)
                      if "." in n and re.search(re.escape(n) + r"\s?%", block)]
    return wrong


# The one page left out, and why: it is being rewritten on another branch
# (issue 34, item 2); drop it from here when that branch is merged.
_PENDING = {}


@pytest.mark.parametrize("page", PROSE_PAGES, ids=lambda p: str(p.relative_to(ROOT)))
def test_prose_numbers_come_from_the_cited_results_files(page):
    if page.name in _PENDING:
        pytest.skip(_PENDING[page.name])
    wrong = _misquotes(page.read_text(encoding="utf-8"))
    assert not wrong, "numbers the cited results files do not hold:\n" + "\n".join(
        f"  {n}  in the paragraph {start!r} (cites {files})" for start, n, files in wrong
    )


def test_the_prose_check_fails_on_a_number_typed_by_hand():
    readme = (ROOT / "README.md").read_text(encoding="utf-8")
    assert "fixed 0.609 %" in readme and not _misquotes(readme)
    typed = readme.replace("fixed 0.609 %", "fixed 0.608 %")
    assert [n for _, n, _ in _misquotes(typed)] == ["0.608"]
    # a rounding of the file's number passes, a number no file holds fails
    cited = "Raw clouds (``benchmarks/results/completion-modes.md``): recall {} at FA 0.395 %."
    assert not _misquotes(cited.format("97.90 %"))  # the file: 97.901
    assert [n for _, n, _ in _misquotes(cited.format("97.95 %"))] == ["97.95"]
    assert [n for _, n, _ in _misquotes(cited.format("98 %"))] == ["98"]  # an integer is no rounding
    # a measured percentage with no file named fails; parameters do not count
    assert [n for _, n, _ in _misquotes("It labels 97.62 % of the markers.")] == ["97.62"]
    parameters = ("Raw clouds (``peers.md``): recall 97.90 % with ``relaxed_margin=0.03``, every"
                  " interval 3 % wider, target 0.9999 in `--target-hit-rate 0.9999`, 40 mm.")
    assert [n for _, n, _ in _misquotes(parameters)] == ["0.9999"]  # in prose, a decimal is checked
