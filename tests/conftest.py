"""Shared fixtures: the read-only corpus of real scenes under ../shared/corpus."""

from __future__ import annotations

import csv
import os
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parent.parent
CORPUS = Path(os.environ.get("SCENEPORT_CORPUS", ROOT.parent / "shared" / "corpus"))


def corpus_entries(*formats: str) -> list[dict]:
    """INDEX.tsv rows of the corpus whose format is one of `formats` (empty
    when the corpus is absent: the tests that use it then skip)."""
    index = CORPUS / "INDEX.tsv"
    if not index.exists():
        return []
    with open(index, newline="", encoding="utf-8") as f:
        rows = list(csv.DictReader(f, delimiter="\t"))
    return [r for r in rows if r["format"] in formats]


def corpus_params(*formats: str):
    rows = corpus_entries(*formats)
    if not rows:
        return [pytest.param(None, marks=pytest.mark.skip(reason=f"corpus not found at {CORPUS}"))]
    return [pytest.param(r, id=r["path"]) for r in rows]


def entry_path(row: dict) -> Path:
    return CORPUS / row["path"] / row["entry"]


def pytest_runtest_teardown(item):
    """pyluxcore must never be imported into the test process: its wheel's
    tbbmalloc_proxy replaces malloc/free on import, and a later free of memory
    numpy, OpenEXR or Mitsuba allocated before aborts the whole run. Renders go
    through sceneport.verify.luxcore_process (a child process)."""
    import sys
    if "pyluxcore" in sys.modules:
        pytest.exit(f"{item.nodeid} imported pyluxcore into the test process; "
                    "use sceneport.verify.luxcore_process", returncode=3)
