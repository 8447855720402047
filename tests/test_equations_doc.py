"""docs/equations.md cannot rot silently: every `path.py::name` it cites exists, every seed
equation has a row, and every module of common/, fem/, tmm/ has a Layout line.

Static (ast of the cited files, no import, no solve): about 0.1 s.
"""
import ast
import re
from functools import lru_cache
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
DOC = (ROOT / "docs" / "equations.md").read_text()
REF = re.compile(r"`([\w/]+\.py)::([\w.]+)`")
REFS = sorted(set(REF.findall(DOC)))

# The seed's numbered equations (thesis summary, sections 2.1-2.4; there is no eq. 23, and the
# system printed before 41b is unnumbered), as the first-column labels of the doc's rows.
SEED_EQUATIONS = (["1a", "1b", "1c"] + [str(i) for i in range(2, 7)]
                  + ["7a", "7b", "7c", "7d", "7e", "8", "9a", "9b", "9c", "10", "11", "12", "13",
                     "14a", "14b", "14c"]
                  + [str(i) for i in range(15, 23)] + ["24", "25a", "25b", "26a", "26b", "27",
                                                       "28a", "28b", "28c", "28d"]
                  + [str(i) for i in range(29, 41)] + ["41b", "42", "43", "44", "45", "46a",
                                                       "46b", "46c", "46d"]
                  + [str(i) for i in range(47, 53)])


@lru_cache(maxsize=None)
def _tree(path):
    return ast.parse((ROOT / path).read_text())


def _defines(body, name):
    """The def / class / assigned name ``name`` among the statements ``body``, or None."""
    for node in body:
        if isinstance(node, (ast.FunctionDef, ast.AsyncFunctionDef, ast.ClassDef)):
            if node.name == name:
                return node
        elif isinstance(node, ast.Assign):
            if any(isinstance(t, ast.Name) and t.id == name for t in node.targets):
                return node
        elif isinstance(node, ast.AnnAssign):
            if isinstance(node.target, ast.Name) and node.target.id == name:
                return node
    return None


def test_doc_cites_many_functions():
    # a parsing slip (e.g. a changed quoting style) must not make the check below vacuous
    assert len(REFS) >= 100, len(REFS)


@pytest.mark.parametrize("path,name", REFS, ids=[f"{p}::{n}" for p, n in REFS])
def test_reference_exists(path, name):
    assert (ROOT / path).is_file(), f"{path} does not exist"
    body = _tree(path).body
    node = None
    for part in name.split("."):
        node = _defines(body, part)
        assert node is not None, f"{path} defines no {name!r} (missing part {part!r})"
        body = getattr(node, "body", [])


def _labels(cell):
    """'7a' -> {7a}; '1b, 1c' -> {1b, 1c}; '15-18' -> {15 .. 18}; '46a-46d' -> {46a .. 46d}."""
    out = set()
    for item in cell.split(","):
        item = item.strip()
        m = re.fullmatch(r"(\d+)([a-e]?)-(\d+)([a-e]?)", item)
        if m:
            lo, la, hi, ha = m.groups()
            if la and ha and lo == hi:
                out |= {f"{lo}{chr(c)}" for c in range(ord(la), ord(ha) + 1)}
            else:
                out |= {str(i) for i in range(int(lo), int(hi) + 1)}
        elif item:
            out.add(item)
    return out


def test_every_seed_equation_has_a_row():
    covered = set()
    for line in DOC.splitlines():
        if line.startswith("| ") and not line.startswith("| eq.") and not line.startswith("|---"):
            covered |= _labels(line.split("|")[1])
    # an equation with lettered parts counts when all parts or its bare number has a row
    missing = [e for e in SEED_EQUATIONS if e not in covered
               and not (e[-1].isalpha() and e[:-1] in covered)]
    assert not missing, f"no row in docs/equations.md for seed eq. {missing}"


def test_layout_lists_every_module():
    modules = sorted(str(p.relative_to(ROOT)) for folder in ("common", "fem", "tmm")
                     for p in (ROOT / folder).glob("*.py") if p.name != "__init__.py")
    layout = DOC.split("## Layout", 1)[1]
    missing = [m for m in modules if f"* `{m}`:" not in layout]
    assert not missing, f"docs/equations.md Layout has no line for {missing}"


def test_readme_links_the_doc():
    readme = (ROOT / "README.md").read_text()
    layout = readme.split("## Layout", 1)[1]
    assert "docs/equations.md" in layout
