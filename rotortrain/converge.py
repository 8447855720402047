"""Convergence study of a model with flexible blades (a model with shafts with inertia and no
rotor: ``rotortrain.converge_shafts``): FEM error versus Hermite elements
(h^4 rate expected), TMM error versus Magnus integration steps (order 6: h^6 on rotating
blades, exact per segment at rest), and the two converging to one value.

Reference: TMM on ``REF_FACTOR`` x the finest steps (independent of any FEM mesh); the FEM
Richardson limit of the two finest meshes, f2 + (f2 - f1) / 15, is reported next to it as the
check that both back-ends converge to the same frequencies. Errors are the largest relative
error over the first ``count`` modes of nonzero frequency.
"""
from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from rotortrain.backends import with_resolution
from rotortrain.common import RotortrainError
from rotortrain.common.limits import MAX_CONVERGE_COUNT, check_size

MESH = with_resolution("elements")       # the back-end meshed in Hermite elements (FEM)
MAGNUS = with_resolution("steps")        # the back-end integrated in Magnus steps (TMM)
ELEMENTS = (6, 12, 24, 48, 96)
STEPS = (12, 24, 48, 96)
REF_FACTOR = 8


@dataclass
class ConvergenceStudy:
    model: str
    rpm: float
    rotor: str | None
    count: int
    reference_hz: np.ndarray                 # TMM, REF_FACTOR x the finest steps
    fem_elements: np.ndarray
    fem_hz: np.ndarray                       # (len(elements), count)
    fem_error: np.ndarray
    tmm_steps: np.ndarray                    # integration steps actually used per blade
    tmm_hz: np.ndarray
    tmm_error: np.ndarray
    fem_richardson_hz: np.ndarray
    agreement: float                         # max rel. |FEM Richardson - TMM reference|
    rates: dict = field(default_factory=dict)

    def to_dict(self) -> dict:
        lst = lambda a: np.asarray(a).tolist()  # noqa: E731
        return {"model": self.model, "rpm": self.rpm, "rotor": self.rotor, "count": self.count,
                "reference_hz": lst(self.reference_hz),
                MESH.name: {"elements": lst(self.fem_elements),
                            "frequency_hz": lst(self.fem_hz), "error": lst(self.fem_error),
                            "rate": self.rates.get(MESH.name)},
                MAGNUS.name: {"steps": lst(self.tmm_steps), "frequency_hz": lst(self.tmm_hz),
                              "error": lst(self.tmm_error),
                              "rate": self.rates.get(MAGNUS.name)},
                "fem_richardson_hz": lst(self.fem_richardson_hz),
                "fem_richardson_vs_tmm": self.agreement}

    def table(self) -> str:
        rate = lambda r: "n/a (exact)" if r is None else f"{r:.2f}"  # noqa: E731
        out = [f"{self.model}: convergence at {self.rpm:g} rpm, first {self.count} modes "
               f"of nonzero frequency (reference: TMM at {REF_FACTOR} x the finest steps)",
               "", "  FEM elements   max rel. error"]
        out += [f"  {e:12d}   {x:.3e}" for e, x in zip(self.fem_elements, self.fem_error)]
        out += [f"  observed rate: h^{rate(self.rates.get(MESH.name))} (expected h^4)", "",
                "  TMM steps      max rel. error"]
        out += [f"  {s:12d}   {x:.3e}" for s, x in zip(self.tmm_steps, self.tmm_error)]
        out += [f"  observed rate: h^{rate(self.rates.get(MAGNUS.name))} (Magnus order 6)", "",
                "  mode   TMM reference [Hz]   FEM Richardson [Hz]"]
        out += [f"  {i:4d}   {a:18.9f}   {b:19.9f}" for i, (a, b) in
                enumerate(zip(self.reference_hz, self.fem_richardson_hz), start=1)]
        out.append(f"  FEM Richardson vs TMM: {self.agreement:.2e} relative")
        return "\n".join(out)


def _rate(n, err, floor):
    n, err = np.asarray(n, float), np.asarray(err, float)
    ok = err > floor
    if ok.sum() < 2:
        return None
    return float(-np.polyfit(np.log(n[ok]), np.log(err[ok]), 1)[0])


def _nonzero(model, rpm, count, back, rotor, **opt):
    """First ``count`` nonzero frequencies (Hz) of back-end ``back`` and the steps used
    (TMM)."""
    n_zero = count
    for extra in (2, 8, 32):
        res = back.modes(model, rpm=rpm, count=count + extra, rotor=rotor, blades="flexible",
                         **opt)
        f = res.frequencies_hz
        f = f[f > 1e-9]
        if len(f) >= count:
            steps = res.diagnostics.get("steps_per_blade")
            return f[:count], (max(steps) if steps else None)
    raise RotortrainError(f"fewer than {n_zero} modes of nonzero frequency")


def convergence(model, rpm=0.0, count=5, elements=ELEMENTS, steps=STEPS, rotor=None):
    """The :class:`ConvergenceStudy` of ``model`` (flexible blades) at ``rpm``."""
    if not model.rotors or not all(r.segments for r in model.rotors):
        raise RotortrainError("converge needs a model whose rotors have [[rotor.segment]] data")
    count = check_size("count", count, MAX_CONVERGE_COUNT, "--count")
    elements, steps = sorted(int(e) for e in elements), sorted(int(s) for s in steps)
    if len(elements) < 2:
        raise RotortrainError("converge needs at least two FEM meshes")
    ref, _ = _nonzero(model, rpm, count, MAGNUS, rotor, steps=REF_FACTOR * steps[-1])
    fem = np.array([_nonzero(model, rpm, count, MESH, rotor, elements=e)[0] for e in elements])
    tmm_runs = [_nonzero(model, rpm, count, MAGNUS, rotor, steps=s) for s in steps]
    keep = [i for i, (_, u) in enumerate(tmm_runs) if u not in [v for _, v in tmm_runs[:i]]]
    tmm = np.array([tmm_runs[i][0] for i in keep])     # J0 refinement may merge step counts
    used = np.array([tmm_runs[i][1] for i in keep])
    fem_err = np.max(np.abs(fem / ref - 1.0), axis=1)
    tmm_err = np.max(np.abs(tmm / ref - 1.0), axis=1)
    rich = fem[-1] + (fem[-1] - fem[-2]) / 15.0
    h_ratio = elements[-1] / elements[-2]
    if h_ratio != 2:
        rich = fem[-1] + (fem[-1] - fem[-2]) / (h_ratio ** 4 - 1.0)
    rates = {MESH.name: _rate(elements, fem_err, 1e-9), MAGNUS.name: _rate(used, tmm_err, 1e-12)}
    return ConvergenceStudy(model=model.name, rpm=float(rpm), rotor=rotor, count=count,
                            reference_hz=ref, fem_elements=np.array(elements), fem_hz=fem,
                            fem_error=fem_err, tmm_steps=used, tmm_hz=tmm, tmm_error=tmm_err,
                            fem_richardson_hz=rich,
                            agreement=float(np.max(np.abs(rich / ref - 1.0))), rates=rates)


def convergence_plot(study: ConvergenceStudy, path):
    """Log-log error versus elements (FEM) and steps (TMM), with h^4 and h^6 guides."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    from rotortrain.plots import save_figure

    fig, ax = plt.subplots(figsize=(6.4, 4.6))
    floor = 1e-16
    ax.loglog(study.fem_elements, np.maximum(study.fem_error, floor), "o-",
              label="FEM (Hermite cubic elements)")
    ax.loglog(study.tmm_steps, np.maximum(study.tmm_error, floor), "s-",
              label="TMM (Magnus order-6 steps)")
    for n, err, p, style in ((study.fem_elements, study.fem_error, 4, ":"),
                             (study.tmm_steps, study.tmm_error, 6, "--")):
        if err[0] > floor:
            ax.loglog(n, err[0] * (np.asarray(n, float) / n[0]) ** -p, "k" + style, lw=0.8,
                      label=f"h^{p}")
    ax.axhline(max(study.agreement, floor), color="grey", lw=0.8,
               label=f"FEM Richardson vs TMM ({study.agreement:.1e})")
    ax.set_xlabel("elements / integration steps per blade")
    ax.set_ylabel(f"max relative error, first {study.count} modes")
    ax.set_title(f"{study.model} at {study.rpm:g} rpm")
    ax.grid(True, which="both", lw=0.3)
    ax.legend(fontsize=8)
    path = save_figure(fig, path)
    plt.close(fig)
    return path


def run(model_name, rpm=0.0, plot=None, as_json=False, count=5, rotor=None):
    """CLI: the study as a table (or JSON), optionally the figure."""
    import json

    import rotortrain

    model = rotortrain.load(model_name)
    if any(s.inertia > 0 for s in model.shafts) and not model.rotors:
        from rotortrain.converge_shafts import shaft_convergence

        if plot:
            raise RotortrainError("converge --plot draws flexible-blade studies only")
        study = shaft_convergence(model, count=check_size("count", count, MAX_CONVERGE_COUNT,
                                                          "--count"))
        text = json.dumps(study.to_dict(), indent=1, allow_nan=False) if as_json else \
            study.table()
        return text, study
    study = convergence(model, rpm=rpm, count=count, rotor=rotor)
    if plot:
        convergence_plot(study, plot)
    text = json.dumps(study.to_dict(), indent=1, allow_nan=False) if as_json else study.table()
    return text, study
