"""tools/table6_topology_search.py on a restricted space (the full search: run the script)."""
import sys
from fractions import Fraction
from pathlib import Path

import numpy as np
import pytest

import rotortrain
from rotortrain.published import TABLE_6

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "tools"))
import table6_topology_search as search_tool  # noqa: E402

# the bundled model's tree at group level (groups of search_tool._groups: 0 = {d2, d3, d7},
# 1 = {d8, d9}, 2 = d1, 3 = d4, 4 = d5, 5 = d6, 6 = d10): s1 d1-d2, s2 d3-d4, s3 d4-d5,
# s4 d5-d6, s5 d7-d8, s6 d9-d10
BUNDLED_TREE = [(2, 0), (0, 3), (3, 4), (4, 5), (0, 1), (1, 6)]
TARGETS = {k: np.array(v) for k, v in TABLE_6.rows.items()}


def test_tree_counts_are_cayleys():
    """n^(n-2) labelled trees; disk-level trees = (sum of sizes)^(n-2) x prod(sizes)."""
    assert sum(1 for _ in search_tool._pruefer_trees(5)) == 5 ** 3
    groups = [((1, 2), (1.0, 2.0)), ((3,), (1.0,)), ((4, 5, 6), (1.0, 1.0, 1.0))]
    n = sum(len(b) for b, _, _ in search_tool.disk_trees(groups, batch=1))
    assert n == 6 ** 1 * 2 * 1 * 3


def test_bundled_tree_is_found_and_matches_fem():
    """Restricted to the bundled model's group tree (720 x 108 = 77 760 models: s1 and s2
    end on any of {d2, d3, d7}, s5 on any of those x {d8, d9}, s6 on {d8, d9}; every shaft
    order), 53/11 finds the bundled
    shafts at the model's own Table 6 deviation (8.5e-6, test_published_tables), and the
    reduced formulation equals fem.frequencies to rounding (measured 2e-14; 1e-12 allowed)."""
    n2 = Fraction(53, 11)
    hits, counts = search_tool.search(n2, TARGETS, tau=0.03, top=3, trees=[BUNDLED_TREE])
    assert counts["models"] == 720 * 3 * 3 * 6 * 2
    best = hits["Present (seed)"][0]
    model = rotortrain.load("wang_xia_2022")
    assert [tuple(sorted((a, b))) for a, b, _ in best.shafts] == [
        tuple(sorted(int(d[1:]) for d in s.between)) for s in model.shafts]
    omega = 2 * np.pi * rotortrain.fem.frequencies(model)[1:6]
    assert best.deviation == pytest.approx(np.max(np.abs(omega / TARGETS["Present (seed)"] - 1)),
                                           rel=1e-9)
    assert search_tool.fem_check(best, n2) < 1e-12


def test_printed_ratio_misses_on_the_bundled_tree():
    """With 51/11 the same restricted space has nothing within 1 % (2.53 % on Omega_3 for
    the bundled shafts, test_published_tables)."""
    hits, counts = search_tool.search(Fraction(51, 11), TARGETS, tau=0.03,
                                      trees=[BUNDLED_TREE])
    assert counts["within 0.01"]["Present (seed)"] == 0
    assert hits["Present (seed)"][0].deviation > 0.02
