"""Convergence study of a model with shafts with inertia (``[[shaft]] inertia``): the FEM's
lumped-mass shaft elements (h^2 rate expected) against the TMM's exact field transfer (no
mesh), with the cost of each (process CPU time of one solve, measured in this run).

Errors are the largest relative error over the first ``count`` modes of nonzero frequency,
against the TMM (which equals the closed forms of uniform shafts to 1e-10:
tests/test_distributed_shafts.py).
"""
from __future__ import annotations

import time
from dataclasses import dataclass, field

import numpy as np

from rotortrain.backends import with_resolution
from rotortrain.common import RotortrainError

MESH = with_resolution("elements")       # the meshed back-end (FEM)
EXACT = with_resolution("steps")         # the transfer-matrix back-end (TMM)

SHAFT_ELEMENTS = (25, 50, 100, 200, 400, 800)


@dataclass
class ShaftConvergence:
    model: str
    count: int
    reference_hz: np.ndarray                 # TMM, exact field transfer
    tmm_cpu_s: float
    elements: np.ndarray
    fem_hz: np.ndarray                       # (len(elements), count)
    fem_error: np.ndarray
    fem_cpu_s: np.ndarray
    rate: float | None = None
    extra: dict = field(default_factory=dict)

    def to_dict(self) -> dict:
        lst = lambda a: np.asarray(a).tolist()  # noqa: E731
        return {"model": self.model, "count": self.count, "study": "shafts with inertia",
                "reference_hz": lst(self.reference_hz), "tmm_cpu_s": self.tmm_cpu_s,
                MESH.name: {"shaft_elements": lst(self.elements), "frequency_hz": lst(self.fem_hz),
                        "error": lst(self.fem_error), "cpu_s": lst(self.fem_cpu_s),
                        "rate": self.rate}}

    def table(self) -> str:
        rate = "n/a" if self.rate is None else f"{self.rate:.2f}"
        out = [f"{self.model}: shafts with inertia, first {self.count} modes of nonzero "
               "frequency (reference: TMM, exact field transfer, "
               f"{self.tmm_cpu_s * 1e3:.1f} ms CPU)", "",
               "  FEM shaft elements   max rel. error   CPU [ms]   CPU / TMM"]
        out += [f"  {e:18d}   {x:14.3e}   {c * 1e3:8.1f}   {c / self.tmm_cpu_s:9.1f}"
                for e, x, c in zip(self.elements, self.fem_error, self.fem_cpu_s)]
        out += [f"  observed rate: h^{rate} (expected h^2, lumped mass)", "",
                "  mode   TMM [Hz]"]
        out += [f"  {i:4d}   {f:.9f}" for i, f in enumerate(self.reference_hz, start=1)]
        return "\n".join(out)


def _nonzero(result, count):
    f = result.frequencies_hz
    f = f[f > 1e-9]
    if len(f) < count:
        raise RotortrainError(f"fewer than {count} modes of nonzero frequency")
    return f[:count]


def _timed(solve):
    t0 = time.process_time()
    out = solve()
    return out, time.process_time() - t0


def shaft_convergence(model, count=5, elements=SHAFT_ELEMENTS) -> ShaftConvergence:
    """The :class:`ShaftConvergence` of an undamped model with shafts with inertia."""
    fem, tmm = MESH, EXACT

    if not any(s.inertia > 0 for s in model.shafts):
        raise RotortrainError("this study needs a model with [[shaft]] inertia > 0")
    if model.damped:
        raise RotortrainError("converge with shafts with inertia needs an undamped model "
                              "(the TMM reference is undamped)")
    n_rigid = 2 * count                       # room for rigid-body and zero modes
    tmm.modes(model, count=count + n_rigid)   # compiled and cached: time the second solve
    ref, t_tmm = _timed(lambda: _nonzero(tmm.modes(model, count=count + n_rigid), count))
    fem_hz, cpu = [], []
    for n in elements:
        f, c = _timed(lambda n=n: _nonzero(fem.modes(model, count=count + n_rigid,
                                                     shaft_elements=n), count))
        fem_hz.append(f)
        cpu.append(c)
    fem_hz = np.array(fem_hz)
    err = np.max(np.abs(fem_hz / ref - 1.0), axis=1)
    ok = err > 1e-13
    rate = (float(-np.polyfit(np.log(np.asarray(elements, float)[ok]), np.log(err[ok]), 1)[0])
            if ok.sum() >= 2 else None)
    return ShaftConvergence(model=model.name, count=count, reference_hz=ref,
                            tmm_cpu_s=max(t_tmm, 1e-6), elements=np.array(elements),
                            fem_hz=fem_hz, fem_error=err, fem_cpu_s=np.array(cpu), rate=rate)
