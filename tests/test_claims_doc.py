"""docs/claims.md (the README claim -> test map of issue #14) cannot silently rot: every
claim it quotes between « » is in README.md verbatim (whitespace-normalised), every
`tests/FILE.py::NAME` it cites is a module-level function, class or constant of that file
(ast, nothing imported), every benchmark or tool script it names exists, and no row is
left "being changed". Costs ~0.1 s."""
import ast
import functools
import re
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
DOC = (ROOT / "docs" / "claims.md").read_text()
README = " ".join((ROOT / "README.md").read_text().split())
ROWS = [line for line in DOC.splitlines()
        if line.startswith("| ") and not line.startswith("| claim (README")]
FRAGMENT = re.compile(r"«(.+?)»")
REFERENCE = re.compile(r"tests/(test_\w+)\.py::(\w+)")


def fragments(row):
    """The « » quotes of a table row, markdown's escaped pipes restored."""
    return [" ".join(f.replace("\\|", "|").split()) for f in FRAGMENT.findall(row)]


@functools.lru_cache(maxsize=None)
def module_names(stem):
    path = ROOT / "tests" / f"{stem}.py"
    assert path.is_file(), path
    names = set()
    for node in ast.parse(path.read_text()).body:
        if isinstance(node, (ast.FunctionDef, ast.ClassDef)):
            names.add(node.name)
        elif isinstance(node, (ast.Assign, ast.AnnAssign)):
            targets = node.targets if isinstance(node, ast.Assign) else [node.target]
            names |= {t.id for t in targets if isinstance(t, ast.Name)}
    return frozenset(names)


def test_the_map_has_rows_and_every_row_quotes_the_readme():
    assert len(ROWS) > 80
    for row in ROWS:
        assert fragments(row), f"row quotes no README claim: {row[:80]}"


def test_every_quoted_claim_is_in_the_readme():
    missing = [f for row in ROWS for f in fragments(row) if f not in README]
    assert not missing, missing


def test_every_cited_test_exists():
    refs = {m.groups() for m in REFERENCE.finditer(DOC)}
    assert len(refs) > 100
    missing = sorted(f"tests/{s}.py::{n}" for s, n in refs if n not in module_names(s))
    assert not missing, missing


def test_every_cited_script_exists():
    scripts = set(re.findall(r"\b((?:benchmarks|tools)/\w+\.py)", DOC))
    assert scripts
    assert not [s for s in scripts if not (ROOT / s).is_file()]


@pytest.mark.parametrize("stale", ["being changed", "README line"])
def test_no_row_is_left_pending_or_keyed_by_line_number(stale):
    assert stale.lower() not in DOC.lower()
