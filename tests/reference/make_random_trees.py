"""Regenerate ``random_trees.json``: the 50-digit references of the 230 reference trees of
``tests/test_tmm_random_trees.py`` (200 undamped, 30 damped; ``reference_trees()``).

Run from the checkout:  ``.venv/bin/python tests/reference/make_random_trees.py``

Each entry is what the tests computed live before (issue 12): ``reference_omegas`` (mpmath
``eigsy`` of M^-1/2 K M^-1/2, 50 digits) or ``reference_eigenvalues`` (mpmath ``eig`` of the
first-order companion), built from the tree's description alone (``reference_matrices``,
no back-end code), rounded to float64, keyed by ``stored_reference.fingerprint`` of the
tree; ``free`` is the rigid-body flag. The tests recompute a tenth (undamped) and a fifth
(damped) live. Regenerate when the generator or the seeds change.
"""
from __future__ import annotations

import pathlib
import sys
import time

HERE = pathlib.Path(__file__).resolve().parent
sys.path.insert(0, str(HERE.parent))

import test_tmm_random_trees as trt  # noqa: E402
from stored_reference import encode, fingerprint, write  # noqa: E402


def main() -> int:
    t0 = time.perf_counter()
    live = {"undamped": trt.reference_omegas, "damped": trt.reference_eigenvalues}
    doc = {"what": "50-digit references of tests/test_tmm_random_trees.py's reference trees "
                   "(see tests/reference/make_random_trees.py)", "dps": trt.DPS}
    for table, models in trt.reference_trees().items():
        doc[table] = {}
        for model in models:
            ref, free = live[table](model)
            doc[table][fingerprint(model)] = {"free": bool(free), "ref": encode(ref)}
    write("random_trees", doc, f"{len(doc['undamped'])} + {len(doc['damped'])} trees", t0)
    return 0


if __name__ == "__main__":
    sys.exit(main())
