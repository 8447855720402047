"""The back-end registry: one contract for ``rotortrain.fem`` and ``rotortrain.tmm``.

``BACKENDS = {"fem": Backend, "tmm": Backend}`` is the only place the solver names are
listed (``SOLVERS`` = its keys, in that order; ``get(name)`` looks one up). Every caller
(the CLI, ``sweep``, ``campbell``, ``campbell_fast``, ``converge``, ``identify``,
``compare``, ``sensitivity_report``, ``studies``, the report) goes through it.

The contract (both back-ends; SI units; ``rpm`` is always the rotor speed in rev/min, for
every rotor of the model, converted to rad/s once per solve inside the back-end by
``rotortrain.common.blade.rpm_to_rad_s``):

``modes(model, rpm=0.0, count=None, fmax=None, rotor=None, blades="rigid", **options)``
    -> ``rotortrain.common.ModalResult``: eigenvalues ``s`` (1/s, Im s >= 0), shapes (rad,
    or m for a flexible blade's lag deflection, per unit modal coordinate), shaft torques
    (N m per unit modal coordinate), ``frequencies_hz`` (Hz). count: the first N modes;
    fmax: the modes up to fmax Hz; rotor: 'collective', 'mbc' or 'blades' (None: the
    default representation); blades: 'rigid' or 'flexible'. Also ``refer_to=DISK`` (shapes
    and torques referred to that disk, seed Table 4) and ``normalise='linf' | 'mass'``
    (``rotortrain.common.shapes.shape_options``; the back-ends' own ``modes`` take them too).
``frequencies(model, rpm=0.0, count=None, fmax=None)`` -> ndarray, Hz, ascending
    (rigid-body mode 0): the frequencies-only fast path of an undamped lumped tree
    (``fem.frequencies`` / ``tmm.frequencies``; models with rotors or dampers are refused).
    ``tmm.natural_frequencies`` (rad/s) is not part of the contract.
``sensitivity(model, rpm=0.0, params=None, rotor=None, count=None, fmax=None,
    blades="rigid", **options)`` -> the ModalResult of ``modes`` with the eigenvalue
    sensitivities attached: d lambda/dp (real modes, lambda = w^2, rad^2/s^2 per SI unit
    of p) or ds/dp (damped or gyroscopic modes, 1/s per SI unit of p).
``response(model, excite, measure, frequencies_hz, rpm=0.0, rotor=None, blades="rigid",
    modal_damping=None, **options)`` -> ``rotortrain.common.response.FrequencyResponse``:
    steady-state complex amplitudes (rad, N m) of the measured disk angles and shaft torques
    under harmonic torques (N m) on disks or lag couples on blades, Hz grid
    (``rotortrain.common.response``: the conventions; issue 15).
``transfer(model, excite, measure, s, rpm=0.0, rotor=None, blades="rigid", **options)``
    -> complex ndarray [len(s), len(measure)]: the same response at arbitrary complex Laplace
    values s (1/s; ``response`` is this at s = 2 pi i f), for residues and transients.
``transient(model, torque, measure, time_s, steady=None, rpm=0.0, rotor=None,
    blades="rigid", speeds=False, fmax=None, **options)`` ->
    ``rotortrain.common.time_response.TimeResponse``: histories (rad, rad/s, N m) of the
    measured disk angles (speeds) and shaft torques under piecewise-linear disk torque
    histories (N m), from rest or from the steady state under ``steady`` {disk: N m}
    (FEM: exact discretisation of the state space; TMM: its own modes with residues of its
    own ``transfer``; issue 15).
``flexible_frequencies(model, rpm_values, count, rotor=None, **options)`` -> ndarray
    [len(rpm_values), count], Hz: the frequencies-only fast path with flexible blades
    over a speed grid (rev/min), undamped models (``fem`` / ``tmm.flexible_frequencies``).
``flexible_session(model, rpm_values, count, rotor=None, **options)`` -> a session with
    ``run(rpm_values) -> (Hz [points, count], diagnostics)`` and ``at(rpm, i) -> Hz
    [count]`` (one speed, started from grid point i of the last run): the sweep hook of
    ``rotortrain.campbell_fast``.

Options (``OPTIONS``): besides the common ones above, each back-end takes

    ============  =======================================  ==========================
    option        fem                                      tmm
    ============  =======================================  ==========================
    method        'mcs' | 'rcs' (``modes`` only)           --
    elements      Hermite elements per flexible blade      --
    shaft_        elements per shaft with inertia          -- (exact field transfer)
    elements      (``fem.distributed``; default 800)
    steps         --                                       Magnus steps per flexible
                                                           blade
    threads       --                                       flexible hooks: Numba
                                                           chunks in parallel
    ============  =======================================  ==========================

``elements`` and ``steps`` apply to flexible blades only (``blades='flexible'``) and are
bounded (``rotortrain.common.limits``: MAX_ELEMENTS, MAX_STEPS; checked here, before a
model is built, and again in the back-ends' own functions). An option
the chosen back-end does not use, or one that no back-end knows, is a RotortrainError that
names the option and the back-end (the CLI: exit 2, one line, no traceback). An option
given as None counts as not given.
"""
from __future__ import annotations

import importlib


def RotortrainError(message):          # noqa: N802
    """rotortrain.common.RotortrainError(message); imported here on first use, so that
    importing the registry (the CLI's parser does) imports no numpy."""
    from rotortrain.common.errors import RotortrainError as error

    return error(message)


COMMON = {"modes": ("rpm", "count", "fmax", "rotor", "blades", "refer_to", "normalise"),
           "sensitivity": ("rpm", "params", "rotor", "count", "fmax", "blades"),
           "frequencies": ("rpm", "count", "fmax"),
           "flexible": ("rotor",),
           "response": ("rpm", "rotor", "blades", "modal_damping"),
           "transfer": ("rpm", "rotor", "blades"),
           "transient": ("rpm", "rotor", "blades", "steady", "speeds", "fmax")}
_FLEXIBLE_ONLY = ("elements", "steps")


class Backend:
    """One back-end of the contract (see the module docstring): ``name`` (the ``--solver``
    value), ``label`` (for tables), ``options`` {function: back-end options it takes},
    ``resolution`` (its flexible-blade discretisation option), ``formulations``
    {label: options} (its independent formulations, e.g. FEM's two gear treatments)."""

    def __init__(self, name, label, options, resolution, formulations, counting=None):
        self.name, self.label = name, label
        self.options = {k: tuple(v) for k, v in options.items()}
        self.resolution = resolution
        self.formulations = dict(formulations)
        self.counting = dict(counting or {})

    def mode_count(self, model, rpm, omega, rotor=None, blades="rigid", **options) -> int:
        """The back-end's own count of the modes below omega (rad/s) at rpm (rev/min), for
        the certified Campbell diagram (``rotortrain.campbell_certify``; ``counting``
        names the function there, its method and what a damped solve checks instead)."""
        from rotortrain import campbell_certify

        count = getattr(campbell_certify, self.counting["function"])
        takes = self.options.get("modes", ()) + self.options.get("flexible", ())
        return count(model, rpm, omega, rotor, blades,
                     **{k: v for k, v in options.items() if k in takes
                        and k in self.counting["options"]})

    def __repr__(self):
        return f"<rotortrain back-end {self.name!r}>"

    def __reduce__(self):                      # pickles by name (executors, workers)
        return (get, (self.name,))

    @property
    def module(self):
        """The back-end package, ``rotortrain.fem`` or ``rotortrain.tmm`` (imported on use)."""
        return importlib.import_module(f"rotortrain.{self.name}")

    def _built(self, function):
        """The back-end's ``function``, or RotortrainError when it is not built (yet)."""
        found = getattr(self.module, function, None)
        if found is None:
            others = [b.name for b in BACKENDS.values()
                      if b is not self and hasattr(b.module, function)]
            raise RotortrainError(f"{function} is not built in the {self.name} back-end"
                                  + (f"; use --solver {others[0]}" if others else ""))
        return found

    # -- options ----------------------------------------------------------------------
    def check(self, function, options, blades="rigid", cli=False) -> dict:
        """The options (None values dropped) if ``function`` of this back-end uses every one
        of them; else RotortrainError naming the option and the back-end (``cli``: as the
        command-line flag)."""
        given = {k: v for k, v in options.items() if v is not None}
        takes = self.options.get(function, ())
        for name in given:
            flag = f"--{name.replace('_', '-')}" if cli else f"option {name!r}"
            if name not in takes:
                users = [b.name for b in BACKENDS.values()
                         if any(name in v for v in b.options.values())]
                if not users:
                    raise RotortrainError(f"{flag} is not an option of any back-end "
                                          f"({', '.join(SOLVERS)})")
                if cli:
                    raise RotortrainError(f"{flag} is not used by the {self.name} back-end "
                                          f"(--solver {self.name}); it is an option of "
                                          f"{', '.join(users)}")
                raise RotortrainError(f"{flag} is not used by the {self.name} back-end's "
                                      f"{function}; it takes "
                                      f"{', '.join(takes) or 'no back-end option'} (besides "
                                      f"{', '.join(COMMON[function])})")
            if name in _FLEXIBLE_ONLY and function in ("modes", "sensitivity") \
                    and (blades or "rigid") != "flexible":
                raise RotortrainError(f"{flag} applies to flexible blades only (" +
                                      ("add --blades flexible)" if cli else
                                       "blades='flexible')"))
            if name in _FLEXIBLE_ONLY:             # bounded before anything is built
                from rotortrain.common import limits

                bound = limits.MAX_ELEMENTS if name == "elements" else limits.MAX_STEPS
                given[name] = limits.check_size(name, given[name], bound, f"--{name}")
        return given

    # -- the contract -----------------------------------------------------------------
    def modes(self, model, rpm=0.0, count=None, fmax=None, rotor=None, blades="rigid",
              refer_to=None, normalise="linf", **options):
        """Natural modes (ModalResult; rpm in rev/min, fmax in Hz): see the module docstring;
        refer_to: a disk id (shapes referred to it, seed Table 4), normalise: 'linf' | 'mass'
        (``rotortrain.common.shapes``)."""
        blades = blades or "rigid"
        opts = self.check("modes", options, blades)
        return self.module.modes(model, rpm=rpm, count=count, fmax=fmax, rotor=rotor,
                                 blades=blades, refer_to=refer_to, normalise=normalise,
                                 **opts)

    def frequencies(self, model, rpm=0.0, count=None, fmax=None):
        """Natural frequencies, Hz, of an undamped lumped tree (the fast path)."""
        return self.module.frequencies(model, rpm=rpm, count=count, fmax=fmax)

    def sensitivity(self, model, rpm=0.0, params=None, rotor=None, count=None, fmax=None,
                    blades="rigid", **options):
        """The modes with eigenvalue sensitivities attached (see the module docstring)."""
        blades = blades or "rigid"
        opts = self.check("sensitivity", options, blades)
        return self.module.sensitivity(model, rpm=rpm, params=params, rotor=rotor,
                                       count=count, fmax=fmax, blades=blades, **opts)

    def response(self, model, excite, measure, frequencies_hz, rpm=0.0, rotor=None,
                 blades="rigid", modal_damping=None, **options):
        """Steady-state harmonic response (FrequencyResponse; Hz, N m, rad; see the module
        docstring and ``rotortrain.common.response``)."""
        blades = blades or "rigid"
        opts = self.check("response", options, blades)
        return self._built("response")(model, excite, measure, frequencies_hz, rpm=rpm,
                                    rotor=rotor, blades=blades, modal_damping=modal_damping,
                                    **opts)

    def transfer(self, model, excite, measure, s, rpm=0.0, rotor=None, blades="rigid",
                 **options):
        """The response at complex Laplace values s (1/s): ndarray [len(s), measured]."""
        blades = blades or "rigid"
        opts = self.check("transfer", options, blades)
        return self._built("transfer")(model, excite, measure, s, rpm=rpm, rotor=rotor,
                                    blades=blades, **opts)

    def transient(self, model, torque, measure, time_s, steady=None, rpm=0.0, rotor=None,
                  blades="rigid", speeds=False, fmax=None, **options):
        """Transient histories (TimeResponse; s, N m, rad, rad/s; see
        ``rotortrain.common.time_response``): the torque histories from rest, or from the
        steady state under the ``steady`` torques."""
        blades = blades or "rigid"
        opts = self.check("transient", options, blades)
        return self.module.transient(model, torque, measure, time_s, steady=steady, rpm=rpm,
                                     rotor=rotor, blades=blades, speeds=speeds, fmax=fmax,
                                     **opts)

    def flexible_frequencies(self, model, rpm_values, count, rotor=None, **options):
        """Frequencies (Hz) [len(rpm_values), count] with flexible blades, fast path."""
        opts = self.check("flexible", options)
        return self.module.flexible_frequencies(model, rpm_values, count,
                                                representation=rotor, **opts)

    def flexible_session(self, model, rpm_values, count, rotor=None, **options):
        """The campbell_fast hook: a session with ``run(rpm)`` and ``at(rpm, i)``."""
        opts = self.check("flexible", options)
        return _SESSIONS[self.name](model, rpm_values, count, rotor, **opts)


class _FemSession:
    def __init__(self, model, rpm, count, rotor, elements=None):
        from rotortrain.fem.flexible_fast import FlexibleSweep, _check_args

        _check_args(model, rpm, count, elements)
        self._sweep = FlexibleSweep(model, count, elements, rotor)

    def run(self, rpm):
        return self._sweep.run(rpm)

    def at(self, rpm, i):
        return self._sweep.at(rpm, i)


class _TmmSession:
    def __init__(self, model, rpm, count, rotor, steps=None, threads=None):
        import numpy as np

        from rotortrain.tmm.flexible_fast import FlexibleSweep, _check_args

        _check_args(model, rpm, count, steps)
        self._sweep = FlexibleSweep(model, count, steps, rotor, float(np.max(rpm)), threads)
        self._lam = None

    def run(self, rpm):
        f, self._lam, diag = self._sweep.run(rpm)
        return f, diag

    def at(self, rpm, i):
        return self._sweep.at(rpm, self._lam[i])


BACKENDS = {
    "fem": Backend("fem", "FEM", {"modes": ("method", "elements", "shaft_elements"),
                                  "sensitivity": ("elements", "shaft_elements"),
                                  "frequencies": (),
                                  "flexible": ("elements",),
                                  "response": ("method", "elements", "shaft_elements"),
                                  "transfer": ("method", "elements", "shaft_elements"),
                                  "transient": ("method", "elements", "shaft_elements")},
                   resolution="elements",
                   formulations={"MCS": {"method": "mcs"}, "RCS": {"method": "rcs"}},
                   counting={"function": "fem_count",
                             "method": "FEM inertia of K - w^2 M (LDL^T, Sylvester)",
                             "options": ("method", "elements", "shaft_elements"),
                             "damped": None}),
    "tmm": Backend("tmm", "TMM", {"modes": ("steps",),
                                  "sensitivity": ("steps",),
                                  "frequencies": (),
                                  "flexible": ("steps", "threads"),
                                  "response": ("steps",),
                                  "transfer": ("steps",),
                                  "transient": ("steps",)},
                   resolution="steps", formulations={"": {}},
                   counting={"function": "tmm_count",
                             "method": "TMM Sturm / Wittrick-Williams count",
                             "options": ("steps",),
                             "damped": ("each solve's own certificate (argument-principle "
                                        "winding of the damped / gyroscopic roots; tmm.modes "
                                        "refuses a failed one)")}),
}
_SESSIONS = {"fem": _FemSession, "tmm": _TmmSession}
SOLVERS = tuple(BACKENDS)
DEFAULT = SOLVERS[0]
OPTIONS = {name: sorted({o for v in b.options.values() for o in v})
           for name, b in BACKENDS.items()}


def get(solver) -> Backend:
    """The back-end named ``solver`` (a Backend passes through); else RotortrainError."""
    if isinstance(solver, Backend):
        return solver
    if solver not in BACKENDS:
        raise RotortrainError(f"solver must be one of {', '.join(SOLVERS)} (got {solver!r})")
    return BACKENDS[solver]


def with_resolution(option) -> Backend:
    """The back-end whose flexible-blade discretisation option is ``option``."""
    return next(b for b in BACKENDS.values() if b.resolution == option)


def of_function(solve):
    """The back-end whose ``modes`` (or ``sensitivity``) is the callable ``solve``, or None
    (a custom function)."""
    for b in BACKENDS.values():
        mod = b.module
        if solve in (getattr(mod, "modes", None), getattr(mod, "sensitivity", None)):
            return b
        bound = getattr(solve, "__self__", None)
        if bound is b:
            return b
    return None
