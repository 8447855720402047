"""Readable terminal text for the CLI: labelled lines instead of Python reprs.

Nothing here computes a result: these functions only format numbers, flags and the
``diagnostics`` record of a :class:`~rotortrain.common.results.ModalResult` (the JSON
``diagnostics`` object is unchanged; only its text rendering lives here). No negative zero
is ever printed (``number``).
"""
from __future__ import annotations

import math

# labels of diagnostics keys whose generic rendering (underscores to spaces) reads badly
_LABELS = {
    "dof": "degrees of freedom",
    "rigid_body_modes": "rigid-body modes",
    "first_order": "first-order form",
    "eigen_solver": "eigen-solver",
    "modes_total": "modes computed",
    "certificate_ok": "certificate",
    "aberth_converged": "Aberth converged",
    "cyclic_pairs": "cyclic pairs",
    "winding_certificate": "complex roots",
    "roots_at_zero": "roots at s = 0",
}
_LIST_MAX = 6          # lists of numbers longer than this are summarised (count, range)


def number(x, fmt: str = ".6g") -> str:
    """A float without negative zero ('0', never '-0'); ints as they are."""
    if isinstance(x, bool):
        return "yes" if x else "no"
    if isinstance(x, int):
        return str(x)
    x = float(x) + 0.0
    if math.isnan(x):
        return "nan"
    return format(x, fmt)


def label(key: str) -> str:
    """'search_range_hz' -> 'search range [Hz]', 'rigid_body_modes' -> 'rigid-body modes'."""
    if key in _LABELS:
        return _LABELS[key]
    unit = ""
    for suffix, name in (("_hz", "Hz"), ("_rad_s", "rad/s"), ("_rpm", "rpm")):
        if key.endswith(suffix):
            key, unit = key[: -len(suffix)], f" [{name}]"
            break
    return key.replace("_", " ") + unit


def value(key: str, v, nested: bool = False) -> str:
    """One diagnostics value as text: yes/no, '-', numbers, ranges, 'N entries'."""
    if v is None:
        return "-"
    if isinstance(v, bool):
        if key == "certificate_ok":
            return "ok" if v else "FAILED"
        return "yes" if v else "no"
    if isinstance(v, (int, float)):
        return number(v, ".2g" if "residual" in key or "error" in key else
                      ".3g" if nested else ".6g")
    if isinstance(v, str):
        return v
    if isinstance(v, dict):
        return ", ".join(f"{label(k)} {value(k, x, nested=True)}" for k, x in v.items())
    if isinstance(v, (list, tuple)):
        return _sequence(key, list(v), nested)
    return str(v)


def _sequence(key, items, nested) -> str:
    if not items:
        return "none"
    if all(isinstance(x, (int, float)) and not isinstance(x, bool) for x in items):
        fmt = ".2g" if "residual" in key or "error" in key else ".6g"
        if key.endswith("_hz") and len(items) == 2 and not key.endswith("s_hz"):
            return f"{number(items[0], fmt)} .. {number(items[1], fmt)}"
        if len(items) <= _LIST_MAX:
            return ", ".join(number(x, fmt) for x in items)
        return (f"{len(items)} values, {number(min(items), fmt)} .. "
                f"{number(max(items), fmt)}")
    if all(isinstance(x, dict) for x in items):
        return _records(key, items, nested)
    return ", ".join(value(key, x, True) for x in items)


def _records(key, items, nested) -> str:
    """A list of JSON records (roots, windings, pairs) as a count and what they certify."""
    n = len(items)
    if all("expected" in r and "found" in r for r in items):
        bad = sum(r["expected"] != r["found"] for r in items)
        what = "every one certified (expected = found)" if not bad else \
            f"{bad} NOT certified (expected != found)"
        text = f"{n}, {what}"
    elif all("multiplicity" in r and "winding" in r for r in items):
        bad = sum(r["multiplicity"] != r["winding"] for r in items)
        text = f"{n}, " + ("every winding = multiplicity" if not bad else
                           f"{bad} with winding != multiplicity")
    else:
        text = f"{n} entries"
    return text if nested else text + " (each: --json)"


def diagnostics_lines(diag: dict, indent: str = "  ") -> list[str]:
    """The diagnostics record as 'diagnostics:' and one 'label: value' line per key."""
    if not diag:
        return []
    return ["diagnostics:"] + [f"{indent}{label(k)}: {value(k, v)}" for k, v in diag.items()]
