"""Checks of the solve requests both back-ends share: the rotor speed, count / fmax, and the
size of a listing (``common.results`` re-exports them)."""
from __future__ import annotations

import math

from .errors import RotortrainError

MAX_RPM = 1e6     # rev/min: beyond it e.g. the speed sensitivity of 1e308 rpm is inf


def check_rpm(rpm):
    """rpm (rev/min, every rotor of the model) must be a finite speed, 0 <= rpm <= MAX_RPM."""
    if isinstance(rpm, bool) or not isinstance(rpm, (int, float)) or not math.isfinite(rpm) \
            or not 0 <= rpm <= MAX_RPM:
        raise RotortrainError(f"rpm must be a finite speed, 0 <= rpm <= {MAX_RPM:g} rev/min "
                              f"(got {rpm!r})")


def check_selection(count, fmax):
    """Validate the count / fmax arguments shared by both back-ends (fmax may be inf)."""
    if count is not None and fmax is not None:
        raise RotortrainError("give count or fmax, not both")
    if count is not None and (isinstance(count, bool) or not isinstance(count, (int, float))
                              or not math.isfinite(count) or int(count) != count or count < 1):
        raise RotortrainError(f"count must be a whole number >= 1 (got {count!r})")
    if fmax is not None and (isinstance(fmax, bool) or not isinstance(fmax, (int, float))
                             or math.isnan(fmax) or not fmax > 0):
        raise RotortrainError(f"fmax must be a positive frequency in Hz (got {fmax!r}): "
                              "the range 0..fmax has no room")


# The largest listing of shapes a solve may build: modes x coordinates entries (200 MB of
# float64): every mode of a model of up to 5 000 coordinates, or 500 modes of a 50 000-disk
# chain. Shapes are O(n^2) memory for every mode of n coordinates (20 GB at 50 000 disks).
MAX_SHAPE_ENTRIES = 25_000_000


def check_listing(modes, coordinates, solver, every_root=False):
    """Refuse (RotortrainError, before allocating) a listing of ``modes`` shapes over
    ``coordinates`` entries above MAX_SHAPE_ENTRIES, suggesting count / fmax; every_root: the
    path computes every root whatever the selection (damped, dense FEM), so count and fmax
    do not help and the message says so."""
    modes, coordinates = int(modes), int(coordinates)
    entries = modes * coordinates
    if entries <= MAX_SHAPE_ENTRIES:
        return
    num = _num
    size = f"{num(modes)} modes x {num(coordinates)} " \
           f"coordinates = {num(entries)} shape entries ({entries * 8 / 1e9:.1f} GB)"
    limit = f"the limit is {num(MAX_SHAPE_ENTRIES)} entries"
    if every_root:
        raise RotortrainError(
            f"{solver}: this model is too large for a path that computes every mode: {size}; "
            f"{limit}; count and fmax select only among the computed modes here (--count / "
            "--fmax with few modes run in O(n) memory on undamped lumped trees without rotors)")
    raise RotortrainError(
        f"{solver}: listing {size} is refused; {limit}: give --count N or a lower --fmax F "
        "(count= / fmax= in the API) to list fewer modes")


def check_work(entries, solver, what, hint):
    """Refuse (RotortrainError, before allocating) an intermediate array of more than
    MAX_SHAPE_ENTRIES entries: ``what`` it is, ``hint`` what to do instead."""
    if int(entries) > MAX_SHAPE_ENTRIES:
        raise RotortrainError(
            f"{solver}: {what} needs {_num(entries)} entries ({int(entries) * 8 / 1e9:.1f} GB), "
            f"above the limit of {_num(MAX_SHAPE_ENTRIES)}: {hint}")


def _num(x):
    """An integer with spaces between thousands (25 000 000)."""
    return f"{int(x):,}".replace(",", " ")
