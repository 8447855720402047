"""Upper bounds of the size options (issue 13, item 9): every option that sets how much
work or memory a call takes has one, checked before anything is allocated.

A value beyond its bound is a RotortrainError naming the option (API name and CLI flag), the
bound and why (the CLI: exit 2, one line). The bounds (README "Limits and bad input"):

- ``MAX_ELEMENTS`` Hermite elements per flexible blade (FEM ``elements``, ``--elements``);
  ``MAX_FLEXIBLE_COORDINATES`` coordinates of the whole flexible FEM model (the dense pencil
  grows as their square, its eigen-solve as the cube);
- ``MAX_STEPS`` Magnus steps per flexible blade (TMM ``steps``, ``--steps``: cost linear);
  ``MAX_REFINED_STEPS`` the steps after the TMM's own refinement to the highest frequency
  asked for (``count`` / ``fmax``: J0 = 0 at every step), and ``MAX_FLEXIBLE_MODES`` the
  flexible-blade modes one TMM solve searches (its cost grows as their square);
- ``MAX_HARMONICS`` n/rev lines of a Campbell diagram (``harmonics``, ``--harmonics``);
- ``MAX_POINTS`` grid points of a sweep / Campbell diagram (``rotortrain.sweep``; a study
  of ``rotortrain.studies``: cases x points) and
  ``MAX_SWEEP_BYTES`` the memory its tracked shapes take (estimated from the first point);
- ``MAX_CONVERGE_COUNT`` modes of a convergence study (``converge --count``);
- ``MAX_REPEATS`` repeats per timed bench case (``bench --repeats``);
- worker processes and BLAS threads: at most :func:`usable_cpus` (``workers`` is clamped to
  it and to the number of tasks, see ``rotortrain.sweep.plan_workers``).
"""
from __future__ import annotations

import os

from .errors import RotortrainError

MAX_ELEMENTS = 1000
MAX_FLEXIBLE_COORDINATES = 3300
MAX_STEPS = 10_000
MAX_REFINED_STEPS = 100_000
MAX_FLEXIBLE_MODES = 500
MAX_HARMONICS = 1000
MAX_POINTS = 100_000
MAX_SWEEP_BYTES = 2 * 1024 ** 3
MAX_CONVERGE_COUNT = 20
MAX_REPEATS = 1000

WHY = {
    "elements": "the FEM's dense blade matrices grow as elements^2 and the eigen-solve as "
                "elements^3, while beyond a few hundred elements rounding, not the h^4 "
                "discretisation error, limits the accuracy",
    "steps": "the Magnus order-6 sweep meets 1e-12 with a few hundred steps per blade "
             "(the converge reference uses 768) and its cost is linear in the steps",
    "modes": "the TMM's flexible-blade search refines the blade steps to each root's frequency, "
             "so its cost grows as the square of the modes asked for; ask for fewer (--count) "
             "or a lower --fmax",
    "harmonics": "each n/rev line is a pass over every tracked mode and grid interval",
    "points": "each point is a full eigen-solve and its shapes are kept for the tracking",
    "count": "each FEM mesh of the study, the coarsest 6 elements per blade, must resolve "
             "the modes, and the TMM reference refines its steps with the highest mode",
    "repeats": "each repeat reruns every timed case",
}


def check_size(name, value, bound, flag=None, why=None, low=1) -> int:
    """``value`` as an int if it is a whole number in low..bound; else RotortrainError
    naming ``name`` (and the CLI ``flag``), the bound and why (``WHY[name]`` unless given)."""
    label = name if flag is None else f"{name} ({flag})"
    if isinstance(value, bool) or not _whole(value):
        raise RotortrainError(f"{label} must be a whole number >= {low} (got {value!r})")
    value = int(value)
    if value < low:
        raise RotortrainError(f"{label} must be a whole number >= {low} (got {value!r})")
    if value > bound:
        reason = why if why is not None else WHY.get(name)
        raise RotortrainError(f"{label} = {value} is above the limit of {bound}"
                              + (f": {reason}" if reason else ""))
    return value


def _whole(value) -> bool:
    try:
        import numpy as np

        integer = (int, np.integer)
    except ImportError:                   # pragma: no cover - numpy is a dependency
        integer = (int,)
    return isinstance(value, integer)


def usable_cpus() -> int:
    """The CPUs this process may run on (its affinity mask where the OS has one, else
    os.cpu_count()); at least 1."""
    try:
        return max(1, len(os.sched_getaffinity(0)))
    except (AttributeError, OSError):
        return max(1, os.cpu_count() or 1)
