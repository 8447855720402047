"""Regenerate ``damped_property.json``: the 40-digit reference eigenvalues of the 1 200
random damped trees of ``tests/test_damped_property.py``.

Run from the checkout:  ``.venv/bin/python tests/reference/make_damped_property.py``

For each tree (``test_damped_property.trees()``, fixed seeds) the reference is what the test
computed live before (issue 12: ~1/3 of its time): ``reference_roots`` -- the polynomial
det(s^2 M + s C + K) of the minimal coordinates in 40-digit mpmath, built from the tree's
description alone, each float root that ``fem.modes`` or ``tmm.modes`` returns refined on it
by Newton, the refined roots checked distinct and complete (count = degree less the
rigid-body zeros; ``mpmath.polyroots`` when a guess is missing). The back-ends only seed
Newton: a wrong guess converges to a true root or is dropped, and the completeness check
fails if any root is not found. Stored per tree: a fingerprint of the model (the test
refuses a stale file when the generator changes), ``free`` (a rigid-body mode) and the
roots (Im >= 0) rounded to float64, as [Re, Im]. The test recomputes every
``SPOT_EVERY``-th tree live and holds it to the stored roots.
Regenerate when the generator (``damped_tree``, ``SEEDS``, ``TREES``) changes, never to make
a back-end failure go away: the reference does not depend on the back-ends' numbers.
"""
from __future__ import annotations

import pathlib
import sys
import time

HERE = pathlib.Path(__file__).resolve().parent
sys.path.insert(0, str(HERE.parent))

import test_damped_property as tdp  # noqa: E402
from stored_reference import encode, fingerprint, write  # noqa: E402


def main() -> int:
    t0 = time.perf_counter()
    trees = {}
    for name, model, ref, free in tdp.live_references(tdp.trees()):
        trees[name] = {"model": fingerprint(model), "free": bool(free), "roots": encode(ref)}
    doc = {"what": "40-digit reference eigenvalues of tests/test_damped_property.py's trees "
                   "(see tests/reference/make_damped_property.py)",
           "dps": tdp.DPS, "seeds": list(tdp.SEEDS), "trees": trees}
    write("damped_property", doc, f"{len(trees)} trees", t0)
    return 0


if __name__ == "__main__":
    sys.exit(main())
