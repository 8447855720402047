"""Model updating: identify parameters from measured natural frequencies (least squares).

The unknowns are model parameters (``ELEMENT.field`` keys, see rotortrain.common.parameters);
one unknown may drive several keys (e.g. the same blade on both rotors). The fit minimises
the relative frequency errors f_model / f_measured - 1 over log-parameters (logit for a
fraction), so the result does not depend on units, with scipy.optimize.least_squares.
With ``mapping``, the unknowns are abstract (a physical parametrisation) and a callback turns
their values into the model parameters (e.g. a blade's mass distribution into eq. 31-34).
"""
from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np
import scipy.optimize

from rotortrain import backends
from rotortrain.common import RotortrainError, get_parameter, with_parameters


@dataclass(frozen=True)
class Measured:
    """A measured (or published) natural frequency.

    mode: 1-based index among the elastic (non-rigid-body) modes at that speed; rpm in rev/min.
    """

    rpm: float
    mode: int
    frequency_hz: float


@dataclass(frozen=True)
class Unknown:
    """One identified value, written to every key in ``keys``; initial: the starting value.

    scale: 'log' for a positive value, 'logit' for a value in (0, 1) (e.g. ROTOR.coupling).
    With identify(..., mapping=...) the keys are not used (leave them empty).
    """

    name: str
    keys: tuple[str, ...]
    initial: float
    scale: str = "log"

    def to_free(self, value):
        if self.scale == "logit":
            return math.log(value / (1.0 - value))
        return math.log(value)

    def from_free(self, x):
        if self.scale == "logit":
            return 1.0 / (1.0 + math.exp(-x))
        return math.exp(x)


@dataclass
class Identification:
    """The result: identified values, the fitted model and how well it is determined."""

    values: dict[str, float]
    model: object
    measured: list[Measured]
    fitted_hz: np.ndarray
    relative_error: np.ndarray
    singular_values: np.ndarray     # of the Jacobian d(rel. error)/d(free parameter)
    standard_error: dict[str, float]  # 1-sigma of each free parameter (log: relative error)
    success: bool
    message: str
    evaluations: int
    unknowns: list = field(default_factory=list)
    jacobian: str = "sensitivity"
    notes: list[str] = field(default_factory=list)
    parameters: dict = field(default_factory=dict)   # the model parameters the fit set

    @property
    def condition_number(self) -> float:
        sv = self.singular_values
        return float(sv[0] / sv[-1]) if sv[-1] > 0 else math.inf

    def table(self) -> str:
        lines = [f"{'rpm':>7} {'mode':>5} {'measured [Hz]':>14} {'fitted [Hz]':>12} {'rel. err':>10}"]
        for m, f, e in zip(self.measured, self.fitted_hz, self.relative_error):
            lines.append(f"{m.rpm:7g} {m.mode:5d} {m.frequency_hz:14.4f} {f:12.4f} {e:+10.2e}")
        lines += [f"{name} = {value:.7g}  (1-sigma {self.standard_error[name]:.2g} on its "
                  f"{'log' if u.scale == 'log' else 'logit'} scale)"
                  for (name, value), u in zip(self.values.items(), self.unknowns)]
        lines.append(f"Jacobian ({self.jacobian}) condition number {self.condition_number:.3g} "
                     f"(singular values {', '.join(f'{s:.3g}' for s in self.singular_values)})")
        return "\n".join(lines)


def elastic_frequencies(model, rpm, solve=None, **kwargs) -> np.ndarray:
    """Damped frequencies (Hz) of the elastic modes at ``rpm`` (rev/min), ascending.
    solve: a modes function returning a ModalResult (default: the default back-end's)."""
    res = (solve or backends.get(backends.DEFAULT).modes)(model, rpm=rpm, **kwargs)
    return np.asarray(res.frequencies_hz)[~np.asarray(res.rigid_body, bool)]


def predict(model, measured, solve=None, **kwargs) -> np.ndarray:
    """Model frequencies (Hz) for each measured entry (same rpm and elastic mode index)."""
    out, cache = [], {}
    for m in measured:
        if m.rpm not in cache:
            cache[m.rpm] = elastic_frequencies(model, m.rpm, solve, **kwargs)
        freqs = cache[m.rpm]
        if m.mode < 1 or m.mode > len(freqs):
            raise RotortrainError(f"measured mode {m.mode} at {m.rpm} rpm: the model has "
                                  f"{len(freqs)} elastic modes")
        out.append(freqs[m.mode - 1])
    return np.array(out)


def frequency_jacobian(model, measured, unknowns, sensitivity=None, **kwargs) -> np.ndarray:
    """d(f_model / f_measured)/d(free parameter) from the eigen-sensitivities (no differencing).

    sensitivity: a back-end's sensitivity (default: the default back-end's, FEM; e.g.
    ``rotortrain.tmm.sensitivity``). A tied
    unknown sums its keys; ROTOR.coupling (J_xipsi = c sqrt(J_xixi J_psipsi)) is carried by
    the chain rule through J_xipsi, including the J_xipsi it implies when J_xixi or
    J_psipsi move at fixed coupling.
    """
    base = {}                        # free-parameter index -> {base key: dp/dx}
    couplings = {k.split(".")[0]: get_parameter(model, k)
                 for u in unknowns for k in u.keys if k.endswith(".coupling")}
    for j, u in enumerate(unknowns):
        value = get_parameter(model, u.keys[0])
        dp_dx = value * (1.0 - value) if u.scale == "logit" else value
        d = base.setdefault(j, {})
        for key in u.keys:
            rotor, field = key.split(".")
            if field == "coupling":
                d[f"{rotor}.J_xipsi"] = d.get(f"{rotor}.J_xipsi", 0.0) + dp_dx * math.sqrt(
                    get_parameter(model, f"{rotor}.J_xixi") *
                    get_parameter(model, f"{rotor}.J_psipsi"))
                continue
            d[key] = d.get(key, 0.0) + dp_dx
            if rotor in couplings and field in ("J_xixi", "J_psipsi"):
                # at fixed coupling c, J_xipsi = c sqrt(J_xixi J_psipsi) moves too
                d[f"{rotor}.J_xipsi"] = d.get(f"{rotor}.J_xipsi", 0.0) + dp_dx * (
                    get_parameter(model, f"{rotor}.J_xipsi") / (2.0 * value))
    return chained_jacobian(model, measured, [base[j] for j in range(len(unknowns))],
                            sensitivity, **kwargs)


def mapping_chain(mapping, unknowns, free, step=1e-5) -> list[dict]:
    """d(model parameter)/d(free parameter) of a ``mapping`` (see identify), by central
    differences of the mapping itself (algebraic: no eigen-solve; truncation O(step^2), about
    1e-10 relative for step 1e-5 on the log / logit scales)."""
    out = []
    for j in range(len(unknowns)):
        up, down = np.array(free, dtype=float), np.array(free, dtype=float)
        up[j] += step
        down[j] -= step
        p_up, p_down = (mapping({u.name: u.from_free(v) for u, v in zip(unknowns, x)})
                        for x in (up, down))
        out.append({k: (p_up[k] - p_down[k]) / (2 * step) for k in p_up})
    return out


def chained_jacobian(model, measured, chain, sensitivity=None, **kwargs) -> np.ndarray:
    """d(f_model / f_measured)/dx_j = sum_k d(f/f_measured)/dp_k chain[j][k], from the
    eigen-sensitivities of the base parameters p_k (no differencing of the eigen-solution)."""
    sensitivity = sensitivity or backends.get(backends.DEFAULT).sensitivity
    keys = sorted({k for d in chain for k in d})
    jac = np.zeros((len(measured), len(chain)))
    by_rpm = {}
    for i, m in enumerate(measured):
        by_rpm.setdefault(m.rpm, []).append(i)
    for rpm, rows in by_rpm.items():
        res = sensitivity(model, rpm=rpm, params=keys, **kwargs)
        elastic = [mode for mode in res.modes if not mode.rigid_body]
        for i in rows:
            mode = elastic[measured[i].mode - 1]
            for j, d in enumerate(chain):
                total = 0.0
                for key, weight in d.items():
                    v = mode.sensitivity[key]
                    if mode.damped:                       # ds/dp: f = Im s / 2 pi
                        df = complex(v).imag / (2 * math.pi)
                    else:                                 # d lambda/dp, lambda = (2 pi f)^2
                        df = float(v) / (8 * math.pi ** 2 * mode.frequency_hz)
                    total += weight * df
                jac[i, j] = total / measured[i].frequency_hz
    return jac


def _check_inputs(model, measured, unknowns, mapping=None):
    """Clear errors for bad measurements and unknowns (element / field named)."""
    for i, m in enumerate(measured):
        where = f"measured[{i}]"
        if isinstance(m.mode, bool) or not isinstance(m.mode, int) or m.mode < 1:
            raise RotortrainError(f"{where}: field 'mode' must be a whole number >= 1 "
                                  f"(got {m.mode!r})")
        f = m.frequency_hz
        if isinstance(f, bool) or not isinstance(f, (int, float)) or not math.isfinite(f) \
                or f <= 0:
            raise RotortrainError(f"{where}: field 'frequency_hz' must be a finite frequency "
                                  f"> 0 Hz (got {f!r})")
        if isinstance(m.rpm, bool) or not isinstance(m.rpm, (int, float)) \
                or not math.isfinite(m.rpm) or m.rpm < 0:
            raise RotortrainError(f"{where}: field 'rpm' must be a finite speed >= 0 "
                                  f"(got {m.rpm!r})")
    seen = {}
    for u in unknowns:
        if not u.keys and mapping is None:
            raise RotortrainError(f"unknown '{u.name}': field 'keys' is empty")
        if u.scale not in ("log", "logit"):
            raise RotortrainError(f"unknown '{u.name}': field 'scale' must be log or logit")
        low_ok = u.initial > 0 if isinstance(u.initial, (int, float)) else False
        if not low_ok or (u.scale == "logit" and u.initial >= 1) or not math.isfinite(u.initial):
            raise RotortrainError(f"unknown '{u.name}': field 'initial' must be "
                                  f"{'in (0, 1)' if u.scale == 'logit' else '> 0'} "
                                  f"(got {u.initial!r})")
        for key in u.keys:
            get_parameter(model, key)       # raises for an unknown key
            if key in seen:
                raise RotortrainError(f"key {key!r} is driven by two unknowns, "
                                      f"'{seen[key]}' and '{u.name}'")
            seen[key] = u.name
    if mapping is not None:
        if any(u.keys for u in unknowns):
            raise RotortrainError("with a mapping, the unknowns' keys are not used: leave "
                                  "them empty")
        params = mapping({u.name: u.initial for u in unknowns})
        for key in params:
            get_parameter(model, key)       # raises for an unknown key
            if key.endswith(".coupling"):
                raise RotortrainError(f"mapping: {key!r} is derived; return J_xipsi instead")


def identify(model, measured, unknowns, solve=None, penalty=10.0, jacobian="sensitivity",
             mapping=None, solver=None, **kwargs) -> Identification:
    """Fit ``unknowns`` so that the model's frequencies match ``measured``.

    solver: a back-end name (``rotortrain.backends.SOLVERS``, default fem) whose modes and
    sensitivity are used; or solve: a modes function (rotortrain.fem.modes,
    rotortrain.tmm.modes or a custom one; not both); kwargs go to it (e.g. rotor=...; a
    back-end option the back-end does not use is an error).
    jacobian: 'sensitivity' (the eigen-sensitivities of the same back-end, eq. 14c for FEM)
    or '2-point' (finite differences; used with a custom ``solve``).
    A trial point where the model is not physical (an indefinite inertia matrix, say) scores
    ``penalty`` on every residual, which the trust region then steps away from.
    mapping: optional callable {unknown name: value} -> {parameter key: value}, for derived
    parameters (a physical parametrisation); the unknowns' keys are then empty and the
    sensitivity Jacobian is chained through the mapping (``mapping_chain``).
    """
    measured = list(measured)
    unknowns = list(unknowns)
    if not measured or not unknowns:
        raise RotortrainError("identify needs at least one measured frequency and one unknown")
    if len(unknowns) > len(measured):
        raise RotortrainError(f"{len(unknowns)} unknowns from {len(measured)} frequencies: "
                              "under-determined")
    _check_inputs(model, measured, unknowns, mapping)
    if solve is not None and solver is not None:
        raise RotortrainError("give solver or solve, not both")
    backend = backends.get(solver or backends.DEFAULT) if solve is None \
        else backends.of_function(solve)
    if backend is not None:
        rest = {k: v for k, v in kwargs.items() if k not in backends.COMMON["modes"]}
        backend.check("modes", rest, kwargs.get("blades"))
        if jacobian == "sensitivity":       # the same kwargs go to its sensitivity
            backend.check("sensitivity", rest, kwargs.get("blades"))
        solve = backend.modes
    target = np.array([m.frequency_hz for m in measured])

    def parameters(free):
        if mapping is not None:
            return mapping({u.name: u.from_free(v) for u, v in zip(unknowns, free)})
        return {key: u.from_free(v) for u, v in zip(unknowns, free) for key in u.keys}

    def updated(free):
        return with_parameters(model, parameters(free))

    def residual(free):
        try:
            return predict(updated(free), measured, solve, **kwargs) / target - 1.0
        except RotortrainError:
            return np.full(len(measured), penalty)

    x0 = np.array([u.to_free(u.initial) for u in unknowns])
    try:
        predict(updated(x0), measured, solve, **kwargs)
    except RotortrainError as exc:
        raise RotortrainError(f"the starting values are not a valid model: {exc}") from None
    if jacobian == "sensitivity" and backend is None:
        jacobian = "2-point"
    sens = None if backend is None else backend.sensitivity

    def jac(free):
        try:
            if mapping is not None:
                return chained_jacobian(updated(free), measured,
                                        mapping_chain(mapping, unknowns, free), sens, **kwargs)
            return frequency_jacobian(updated(free), measured, unknowns, sens, **kwargs)
        except RotortrainError:
            return np.zeros((len(measured), len(unknowns)))

    sol = scipy.optimize.least_squares(residual, x0, jac=jac if jacobian == "sensitivity"
                                       else "2-point", method="trf", xtol=1e-14, ftol=1e-14,
                                       gtol=1e-14, max_nfev=2000)
    best = updated(sol.x)
    fitted = predict(best, measured, solve, **kwargs)
    sv = np.linalg.svd(sol.jac, compute_uv=False)
    dof = len(measured) - len(unknowns)
    sigma2 = float(sol.fun @ sol.fun) / dof if dof > 0 else math.nan
    try:
        cov = sigma2 * np.linalg.inv(sol.jac.T @ sol.jac)
        se = np.sqrt(np.abs(np.diag(cov)))
    except np.linalg.LinAlgError:
        se = np.full(len(unknowns), math.inf)
    return Identification(values={u.name: u.from_free(v) for u, v in zip(unknowns, sol.x)},
                          model=best, measured=measured, fitted_hz=fitted,
                          relative_error=fitted / target - 1.0, singular_values=sv,
                          standard_error={u.name: float(e) for u, e in zip(unknowns, se)},
                          unknowns=unknowns, jacobian=jacobian, parameters=parameters(sol.x),
                          success=bool(sol.success), message=str(sol.message),
                          evaluations=int(sol.nfev))
