"""Stored independent references of the suite (tests/reference/*.json).

A reference that costs seconds of mpmath per run (a third of tests/test_damped_property.py,
a quarter of tests/test_tmm_random_trees.py) is computed once by the script beside its file
(``tests/reference/make_*.py``, from the same test-side functions the tests used live) and
stored rounded to float64, keyed by :func:`fingerprint` of the model it belongs to; each
test module recomputes a fixed share of its entries live and holds them to the stored ones,
so a stale or hand-edited file fails. A fingerprint not in the file (the generator changed)
is an error naming the script that regenerates it, never a silent live fallback.
"""
from __future__ import annotations

import functools
import hashlib
import json
from pathlib import Path

import numpy as np

FOLDER = Path(__file__).resolve().parent / "reference"
EPS = 2.220446049250313e-16


def fingerprint(model) -> str:
    """A short hash of everything of a lumped model that its eigenvalues depend on."""
    parts = ([(d.id, d.inertia, d.damping, d.grounded) for d in model.disks]
             + [(s.id, tuple(s.between), s.stiffness, s.damping) for s in model.shafts]
             + [(g.id, tuple(g.between), g.ratio) for g in model.gears])
    return hashlib.sha256(repr(parts).encode()).hexdigest()[:16]


@functools.lru_cache(maxsize=None)
def load(name: str) -> dict:
    """The parsed tests/reference/NAME.json."""
    return json.loads((FOLDER / f"{name}.json").read_text())


def encode(values) -> list:
    """float64 or complex values as JSON: [Re, Im] pairs (floats round-trip exactly)."""
    return [[float(np.real(z)), float(np.imag(z))] for z in values]


def decode(pairs, dtype=complex) -> np.ndarray:
    z = np.array([complex(a, b) for a, b in pairs], complex)
    return z if dtype is complex else z.real.astype(dtype)


def lookup(name: str, table: str, model, script: str):
    """The stored entry of ``model`` in table ``table`` of NAME.json."""
    key = fingerprint(model)
    entry = load(name)[table].get(key)
    assert entry is not None, (
        f"no stored reference for this model in tests/reference/{name}.json ({table}): the "
        f"generator changed? regenerate it with {script}")
    return entry


def write(name: str, doc: dict, summary: str, started: float) -> Path:
    """Write tests/reference/NAME.json (compact; floats exactly) and print one line:
    ``summary``, its size and the seconds since ``started`` (time.perf_counter())."""
    import time

    path = FOLDER / f"{name}.json"
    path.write_text(json.dumps(doc, separators=(",", ":"), allow_nan=False) + "\n")
    print(f"{summary}, {path.stat().st_size / 1024:.0f} kB, "
          f"{time.perf_counter() - started:.1f} s")
    return path
