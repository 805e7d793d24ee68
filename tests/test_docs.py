"""The documentation: its code runs, its API page is complete, and it builds without a warning.

* ``test_docs_pages_doctests`` runs the ``>>>`` examples of the hand-written
  pages (``docs/*.rst``, ``docs/user_guide/*.rst``) with the standard
  library's doctest: fast, no Sphinx needed.
* ``test_api_page_lists_every_public_name`` checks that ``docs/api.rst`` names
  every entry of every public module's ``__all__``.
* ``test_docs_build`` builds the HTML documentation with ``sphinx -W
  --keep-going`` (warnings are errors) from a copy of ``docs/`` in a temporary
  folder, running the example gallery, in two processes (``-j 2``; the
  gallery follows it, ``parallel=True`` in ``docs/conf.py``).
  It needs ``sphinx``, ``numpydoc``, ``sphinx_gallery`` and ``matplotlib``
  (``pip install ".[docs]"``) and is skipped without them; deselect it with
  ``-k "not docs_build"``. ``SKLEARN_MOCAP_DOCS_NO_GALLERY=1`` builds without
  running the gallery scripts. The scripts run with
  ``SKLEARN_MOCAP_GALLERY_QUICK=1``: every step of every example, on less data
  than the published pages show (each script's hidden ``sphinx_gallery_start_ignore``
  block reads it).
"""

from __future__ import annotations

import doctest
import importlib
import os
import pkgutil
import re
import shutil
import subprocess
import sys
from pathlib import Path

import pytest

import sklearn_mocap

DOCS = Path(__file__).resolve().parent.parent / "docs"

pytestmark = pytest.mark.skipif(not DOCS.is_dir(), reason=f"no docs/ folder beside the tests ({DOCS})")

#: What the build writes into the source folder; never copied.
_GENERATED = ("_build", "generated", "auto_examples", "sg_execution_times.rst", "__pycache__")


def _require(module: str):
    reason = f"building the docs needs {module} (pip install '.[docs]')"
    try:
        return pytest.importorskip(module, reason=reason)
    except TypeError:  # pytest < 8.2 has no reason=
        return pytest.importorskip(module)


def _pages():
    pages = sorted(DOCS.glob("*.rst")) + sorted((DOCS / "user_guide").glob("*.rst"))
    return [p for p in pages if p.name not in _GENERATED]


@pytest.mark.parametrize("page", _pages(), ids=lambda p: str(p.relative_to(DOCS)))
def test_docs_pages_doctests(page):
    result = doctest.testfile(
        str(page),
        module_relative=False,
        optionflags=doctest.ELLIPSIS | doctest.NORMALIZE_WHITESPACE,
        verbose=False,
        report=True,
    )
    assert result.failed == 0, f"{result.failed} of {result.attempted} examples of {page.name} failed (see above)"


def _public_modules():
    """The package and its public modules (no leading underscore, not the command line)."""
    modules = [sklearn_mocap]
    for info in pkgutil.iter_modules(sklearn_mocap.__path__):
        if info.name.startswith("_") or info.name in ("cli",):
            continue
        modules.append(importlib.import_module(f"sklearn_mocap.{info.name}"))
    return [m for m in modules if hasattr(m, "__all__")]


def test_api_page_lists_every_public_name():
    text = (DOCS / "api.rst").read_text(encoding="utf-8")
    missing = [
        f"{module.__name__}.{name}"
        for module in _public_modules()
        for name in module.__all__
        if not re.search(rf"(?<![\w.]){re.escape(name)}(?!\w)", text)
        and not re.search(rf"\b{re.escape(module.__name__)}\.{re.escape(name)}\b", text)
    ]
    assert not missing, f"docs/api.rst does not list: {', '.join(missing)}"


def test_docs_build(tmp_path):
    for module in ("sphinx", "numpydoc", "sphinx_gallery", "matplotlib"):
        _require(module)
    source = tmp_path / "docs"
    shutil.copytree(DOCS, source, ignore=shutil.ignore_patterns(*_GENERATED))
    # The user guide shows figures the benchmarks wrote (../../benchmarks/results/*.png).
    figures = tmp_path / "benchmarks" / "results"
    figures.mkdir(parents=True)
    for png in (DOCS.parent / "benchmarks" / "results").glob("*.png"):
        shutil.copy(png, figures)
    # Two processes read and write the pages and run the gallery's examples (docs/conf.py:
    # sphinx-gallery's parallel=True follows -j), one per core of a developer's laptop or CI.
    command = [sys.executable, "-m", "sphinx", "-W", "--keep-going", "-q", "-j", "2", "-b", "html"]
    if os.environ.get("SKLEARN_MOCAP_DOCS_NO_GALLERY"):
        command += ["-D", "plot_gallery=0"]
    command += [str(source), str(tmp_path / "html")]
    env = dict(os.environ, MPLBACKEND="agg", SKLEARN_MOCAP_GALLERY_QUICK="1")
    run = subprocess.run(command, capture_output=True, text=True, env=env, timeout=1200)
    assert run.returncode == 0, (
        f"sphinx-build failed (exit {run.returncode}):\n{run.stderr[-6000:]}\n{run.stdout[-2000:]}"
    )
    assert (tmp_path / "html" / "index.html").is_file()
    assert (tmp_path / "html" / "api.html").is_file()


README = DOCS.parent / "README.md"


@pytest.mark.skipif(not README.is_file(), reason="no README.md beside docs/")
def test_readme_numbers_come_from_benchmark_results():
    """Every number of a README results row is in the benchmark result file the row names.

    The README's "Where it stands" table quotes measurements; a number that
    the named file does not contain (typed by hand, or from an older run)
    fails here.
    """
    rows = [line for line in README.read_text().splitlines()
            if line.startswith("|") and "benchmarks/results/" in line]
    assert rows, "the README quotes no benchmark result"
    for line in rows:
        cells = [c.strip() for c in line.strip().strip("|").split("|")]
        files = re.findall(r"benchmarks/results/[\w.-]+\.md", cells[-1])
        assert files, f"no result file named in: {line}"
        text = "".join((DOCS.parent / f).read_text() for f in files)
        for number in re.findall(r"\d[\d,]*(?:\.\d+)?", cells[1]):
            number = number.rstrip(",")
            found = number in text or number.replace(",", "") in text  # 30,776 or 30776
            assert found, f"{number} (README: {cells[0]!r}) is not in {files}"
