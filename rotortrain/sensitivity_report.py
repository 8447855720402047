"""Sensitivity output: the terminal table, the FEM / TMM / finite-difference comparison and
the bar charts of seed Figs. 12-13, 32-33, 46-47 (matplotlib only inside ``bar_chart``)."""
from __future__ import annotations

import math

import numpy as np

from rotortrain.common import RotortrainError, get_parameter, with_parameters
from rotortrain.backends import BACKENDS, DEFAULT

REFERENCE = BACKENDS[DEFAULT]       # the back-end whose eigenvalues are differenced (FEM)
from rotortrain.common.results import DAMPING_FIELDS as _DAMPING_FIELDS  # noqa: E402
from rotortrain.common.blade import rad_s_to_rpm, rpm_to_rad_s


def default_flexible_count(model, rotor=None) -> int:
    """Modes reported with flexible blades when neither count nor fmax is given: the
    drive-train degrees of freedom plus 5 lag modes per blade coordinate (the TMM's
    default, tmm.flexible)."""
    from rotortrain.common import kinematic_groups
    from rotortrain.common.blade import choose_representation

    representation = choose_representation(model, rotor)
    dof = sum(1 for g in kinematic_groups(model) if not g.grounded)
    per = sum(1 if representation == "collective" else r.blades for r in model.rotors)
    return dof + 5 * per


def solver_options(model, blades="rigid", rotor=None, count=None, fmax=None, elements=None,
                   steps=None) -> dict:
    """Keyword arguments of each back-end's sensitivity ({solver name: kwargs}) and of
    comparison_table ('compare') for the CLI's --blades / --elements / --steps / --count /
    --fmax (checked here, by name)."""
    if count is not None and (count < 1):
        raise RotortrainError(f"--count must be >= 1 (got {count})")
    for flag, value in (("--elements", elements), ("--steps", steps)):
        if value is not None and value < 1:
            raise RotortrainError(f"{flag} must be >= 1 (got {value})")
        if value is not None and blades != "flexible":
            raise RotortrainError(f"{flag} applies to flexible blades only (add --blades "
                                  "flexible)")
    if blades == "flexible" and count is None and fmax is None:
        count = default_flexible_count(model, rotor)
    sel = {"count": count, "fmax": fmax}
    resolution = {"elements": elements, "steps": steps}
    out = {b.name: dict(sel, **_resolution(b, blades, resolution)) for b in BACKENDS.values()}
    out["compare"] = dict(sel, **({"blades": "flexible", **resolution}
                                  if blades == "flexible" else {}))
    return out


def _resolution(backend, blades, resolution):
    """{blades, the back-end's own discretisation option} for flexible blades, else {}."""
    if (blades or "rigid") != "flexible":
        return {}
    return {"blades": "flexible", backend.resolution: resolution[backend.resolution]}


def sensitivity_table(result, normalised=False, omit_damping=False, freq_unit="Hz") -> str:
    """Parameters as rows, elastic modes as columns (the frequency row in ``freq_unit``:
    Hz, rpm or rad/s). omit_damping: leave out the damping parameters (disk / shaft
    ``damping``, rotor ``c_xi``) and their ds/dp table, with one line saying so (the CLI's
    default on a model without dampers)."""
    from rotortrain.common.units import from_hz

    modes = [m for m in result.modes if not m.rigid_body]
    if not modes:
        return f"{result.model}: no elastic modes"
    keys = list(modes[0].sensitivity)
    omitted = [k for k in keys if k.split(".")[-1] in _DAMPING_FIELDS] if omit_damping else []
    keys = [k for k in keys if k not in omitted]
    what = ("normalised (p/lambda) dlambda/dp [-]" if normalised else
            "dlambda/dp [rad^2/s^2 per SI unit of p] (lambda = w^2; damped modes: ds/dp)")
    width = 24 if any(m.damped for m in modes) else 14
    kw = max([18] + [len(k) + 1 for k in keys])
    head = f"{'parameter':{kw}s}" + "".join(f"{'mode ' + str(m.index):>{width}s}" for m in modes)
    freq = f"{f'f [{freq_unit}]':{kw}s}" + "".join(f"{from_hz(m.frequency_hz, freq_unit):{width}.4f}"
                                                  for m in modes)
    lines = [f"{result.model}: eigenvalue sensitivity, solver {result.solver}, rpm {result.rpm:g}",
             what, head, freq]
    for key in keys:
        cells = []
        for m in modes:
            v = (m.sensitivity_normalised if normalised else m.sensitivity)[key]
            v = complex(v) + 0.0          # + 0.0: no '-0.00e+00'
            cells.append(f"{v.real + 0.0:14.4e}" if not m.damped else
                         f"  {v.real + 0.0:+.2e}{v.imag + 0.0:+.2e}j".rjust(24))
        lines.append(f"{key:{kw}s}" + "".join(cells))
    damping_keys = [k for k in keys if any(m.sensitivity_damping and k in m.sensitivity_damping
                                           for m in modes)]
    if damping_keys:
        lines.append("damping parameters on these real modes: ds/dp [1/s per SI unit of p] "
                     "(they add damping, Re < 0; d lambda/dp above is their real part, 0)")
        for key in damping_keys:
            cells = [f"  {complex(m.sensitivity_damping[key]).real + 0.0:+.2e}"
                     f"{complex(m.sensitivity_damping[key]).imag + 0.0:+.2e}j".rjust(24)
                     if m.sensitivity_damping else "-".rjust(24) for m in modes]
            lines.append(f"{key:{kw}s}" + "".join(cells))
    notes = {m.sensitivity_note for m in modes if m.sensitivity_note}
    lines += [f"note: {n}" for n in sorted(notes)]
    if omitted:
        fields = sorted({k.split(".")[-1] for k in omitted})
        lines.append(f"{len(omitted)} damping parameter(s) not shown: the model has no dampers "
                     f"(d lambda/dp = 0; --params {','.join(fields)} lists them, with ds/dp)")
    return "\n".join(lines)


def finite_differences(model, key, rpm=0.0, rotor=None, step=1e-5, blades="rigid",
                       elements=None, count=None, fmax=None):
    """Central differences of the eigenvalues s (1/s per unit p) of the reference back-end
    (``REFERENCE``, FEM), or None when p = 0 sits on the boundary of its admissible range (a
    damper at zero). blades / elements / count / fmax as for its modes (flexible blades:
    ``elements`` per blade)."""
    solve = REFERENCE.modes
    opts = {"rotor": rotor, "count": count, "fmax": fmax}
    if (blades or "rigid") != "rigid":
        opts.update(_resolution(REFERENCE, blades, {"elements": elements}))
    if key.endswith(".speed"):
        if len(model.rotors) > 1:
            return None                  # one rotor's speed alone is not a model parameter
        p = rpm_to_rad_s(rpm)
        h = step * max(p, 1.0)
        if p - h < 0:
            return None
        hi = solve(model, rpm=rad_s_to_rpm(p + h), **opts)
        lo = solve(model, rpm=rad_s_to_rpm(p - h), **opts)
    else:
        p = get_parameter(model, key)
        if p == 0:
            return None
        h = step * abs(p)
        hi = solve(with_parameters(model, {key: p + h}), rpm=rpm, **opts)
        lo = solve(with_parameters(model, {key: p - h}), rpm=rpm, **opts)
    if len(hi) != len(lo):
        return None
    return (hi.eigenvalues - lo.eigenvalues) / (2 * h)


def comparison_table(model, rpm=0.0, keys=None, rotor=None, blades="rigid", elements=None,
                     steps=None, count=None, fmax=None) -> str:
    """The reported sensitivity per mode and parameter -- d lambda/dp for real modes
    (lambda = w^2, rad^2/s^2 per unit p), ds/dp for modes with complex shapes -- from FEM
    (eq. 14c; flexible blades: the symmetric pencil), TMM (implicit differentiation;
    flexible blades: Rayleigh quotient of the TMM mode) and central finite differences of
    the FEM eigenvalues (converted to the same quantity), side by side, with the largest
    normalised disagreement. Flexible blades: the FD step is 1e-3 p (the FEM eigenvalues of
    a fine beam mesh carry ~1e-9 relative rounding, which a 1e-5 step would amplify)."""
    from rotortrain.common.parameters import resolve_params

    blades = blades or "rigid"
    flexible = blades == "flexible"
    keys = resolve_params(model, keys, blades)
    sel = {"count": count, "fmax": fmax}
    resolution = {"elements": elements, "steps": steps}
    ref = REFERENCE
    fem_res = ref.sensitivity(model, rpm=rpm, params=keys, rotor=rotor,
                              **_resolution(ref, blades, resolution), **sel)
    other = next(b for b in BACKENDS.values() if b is not ref)
    tmm_modes = None
    try:
        tmm_res = other.sensitivity(model, rpm=rpm, params=keys, rotor=rotor,
                                    **_resolution(other, blades, resolution), **sel)
        if len(tmm_res.modes) != len(fem_res.modes):
            raise RotortrainError(f"{other.label} and {ref.label} found different numbers "
                                  "of modes")
        tmm_modes = tmm_res.modes
    except RotortrainError as exc:
        tmm_note = f"{other.label} not shown: {exc}"
    else:
        tmm_note = ""
    step = 1e-3 if flexible else 1e-5
    width = max([18] + [len(k) + 1 for k in keys])
    lines = [f"{model.name}: sensitivity at {rpm:g} rpm, {blades} blades, d lambda/dp "
             "[rad^2/s^2 per SI unit of p] (real modes) or ds/dp [1/s per SI unit] "
             f"(damped/gyroscopic): {ref.label} | {other.label} | central differences of "
             f"{ref.label} (step {step:g} p)",
             f"{'parameter':{width}s}{'mode':>5s}{ref.label:>26s}{other.label:>26s}"
             f"{'FD':>26s}"]
    worst = {"FD": [0.0, 0.0], other.label: [0.0, 0.0]}   # [significant rel., normalised abs]
    for key in keys:
        fd = finite_differences(model, key, rpm, rotor, step=step, blades=blades,
                                elements=elements, **sel)
        p = abs(_value(model, key, rpm))
        for i, mode in enumerate(fem_res.modes):
            if mode.rigid_body or mode.eigenvalue == 0:
                continue           # 0 Hz (rigid or a free hinge at rest): no relative scale
            s = mode.eigenvalue
            a = mode.sensitivity[key]
            t = tmm_modes[i].sensitivity[key] if tmm_modes is not None else None
            f = None
            if fd is not None:
                f = fd[i] if mode.damped else float((-2.0 * s * fd[i]).real)
            # to the normalised (p/lambda) d lambda/dp or (p/s) ds/dp
            weight = p / (abs(s) if mode.damped else abs(s) ** 2)
            for name, value in (("FD", f), (other.label, t)):
                if value is None or mode.sensitivity_note:
                    continue
                w = worst[name]
                w[1] = max(w[1], weight * abs(a - value))
                if weight * abs(value) >= 1e-3:
                    w[0] = max(w[0], abs(a - value) / abs(value))
            lines.append(f"{key:{width}s}{mode.index:5d}{_c(a):>26s}{_c(t):>26s}{_c(f):>26s}")
    for name in ("FD", other.label) if tmm_modes is not None else ("FD",):
        lines.append(f"{ref.label} vs {name}: largest relative difference {worst[name][0]:.2e} "
                     f"over the entries with |normalised| >= 1e-3; largest normalised "
                     f"difference {worst[name][1]:.2e} over all (repeated roots left out)")
    if tmm_note:
        lines.append(tmm_note)
    return "\n".join(lines)


def _value(model, key, rpm):
    return rpm_to_rad_s(rpm) if key.endswith(".speed") else get_parameter(model, key)


def _c(z):
    if z is None:
        return "-"
    z = complex(z)
    return f"{z.real:+.5e}{z.imag:+.5e}j"


# panel kinds of the bar charts: field -> (kind, unit of p); J_xixi, J_xipsi, J_psipsi share one
KINDS = {"inertia": ("inertia", "kg m²"), "stiffness": ("stiffness", "N m/rad"),
         "damping": ("damping", "N m s/rad"), "ratio": ("gear ratio", "-"),
         "k_xi": ("lag spring k_ξ", "N m/rad"), "c_xi": ("lag damper c_ξ", "N m s/rad"),
         "J_xixi": ("blade inertias J", "kg m²"), "J_xipsi": ("blade inertias J", "kg m²"),
         "J_psipsi": ("blade inertias J", "kg m²"), "S_xi": ("blade first moment S_ξ", "kg m"),
         "speed": ("rotor speed Ω", "rad/s"), "mass": ("blade mass per length", "kg/m"),
         "lag_stiffness": ("blade lag stiffness EI", "N m²"),
         "mesh_stiffness": ("gear mesh stiffness", "N m/rad"),
         "mesh_damping": ("gear mesh damping", "N m s/rad")}
NEGLIGIBLE = 1e-9      # a kind whose every |(p/λ) dλ/dp| is below this draws no panel


def _panel_kinds(keys, modes):
    """{(kind, unit): [keys]} in the order of first appearance; kinds whose normalised
    sensitivities are all below NEGLIGIBLE (e.g. dampers at 0 on an undamped model) left out."""
    out = {}
    for key in keys:
        field = key.rsplit(".", 1)[-1]
        kind = KINDS.get(field, (field, "SI"))
        if any(abs(complex(m.sensitivity_normalised[key])) > NEGLIGIBLE for m in modes):
            out.setdefault(kind, []).append(key)
    return out


def _element_of(key):
    """The element label of a bar group: 'E1', 'r1.segment2'; blade inertias keep the field
    ('r1 J_xixi'), as they share one panel."""
    element, field = key.rsplit(".", 1)
    return f"{element} {field}" if field.startswith("J_") else element


def _chain_order(keys, chains):
    """keys ordered by chain (each key once, in the first chain holding its element) ->
    (ordered keys, [(chain name, first index, last index)])."""
    if not chains:
        return list(keys), []
    order, spans = [], []
    rest = list(keys)
    for name, members in chains.items():
        inside = [k for k in rest if k.split(".")[0] in (members or ())]
        if inside:
            spans.append((name, len(order), len(order) + len(inside) - 1))
            order += inside
            rest = [k for k in rest if k not in inside]
    if rest:
        spans.append(("other", len(order), len(order) + len(rest) - 1))
        order += rest
    return order, spans


def bar_chart(result, path, normalised=True, chains=None):
    """Sensitivity bars (seed Figs. 12-13, 32-33, 46-47): one panel per parameter kind
    (inertia, stiffness, gear ratio, lag spring, blade inertias, rotor speed, ...), each
    element once, grouped by chain (chains: {name: element ids}, e.g.
    rotortrain.studies.element_chains; an element in several chains goes with the first),
    one colour per elastic mode, the legend outside on the right. normalised (default): the
    dimensionless (p/λ) dλ/dp, comparable across kinds; False: dλ/dp in rad²/s² per the
    kind's own SI unit (symmetric log axis)."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    from rotortrain.plots import save_figure

    modes = [m for m in result.modes if not m.rigid_body]
    keys = list(modes[0].sensitivity) if modes else []
    kinds = _panel_kinds(keys, modes)
    if not kinds:
        raise RotortrainError("every sensitivity is zero: nothing to plot")
    panels = [(kind, *_chain_order(sel, chains)) for kind, sel in kinds.items()]
    most = max(len(sel) for _, sel, _ in panels)
    fig, axes = plt.subplots(len(panels), 1, squeeze=False,
                             figsize=(min(max(9.0, 3.0 + 0.06 * most * max(len(modes), 4)),
                                          22.0), 2.9 * len(panels) + 0.6))
    width = 0.8 / max(len(modes), 1)
    for ax, ((kind, unit), sel, spans) in zip(axes[:, 0], panels):
        x = np.arange(len(sel))
        for j, m in enumerate(modes):
            vals = [complex((m.sensitivity_normalised if normalised else m.sensitivity)[k]).real
                    for k in sel]
            ax.bar(x + (j - (len(modes) - 1) / 2) * width, vals, width, color=f"C{j % 10}",
                   label=f"mode {m.index} ({m.frequency_hz:.2f} Hz)")
        ax.set_xticks(x, [_element_of(k) for k in sel], rotation=45 if len(sel) > 6 else 0,
                      ha="right" if len(sel) > 6 else "center", fontsize=8)
        ax.set_xlim(-0.6, len(sel) - 0.4)
        ax.set_ylabel("(p/λ) dλ/dp [-]" if normalised else f"dλ/dp [rad²/s² per {unit}]",
                      fontsize=8)
        ax.set_title(f"{kind} (p in {unit})", fontsize=9, loc="left")
        ax.axhline(0, color="k", lw=0.5)
        for name, a, b in spans[1:]:
            ax.axvline(a - 0.5, color="0.5", lw=0.8, ls="--")
        if len(spans) > 1:          # chain names on a top axis, clear of bars and title
            top = ax.secondary_xaxis("top")
            top.set_xticks([(a + b) / 2 for _, a, b in spans], [n for n, _, _ in spans],
                           fontsize=8, color="0.25")
            top.tick_params(length=0)
        if not normalised:
            big = max([abs(complex(m.sensitivity[k]).real) for m in modes for k in sel] + [0])
            if big > 0:     # linear within 1e-4 of the largest; no tick inside (overlaps)
                lin = 10.0 ** math.floor(math.log10(big * 1e-4))
                ax.set_yscale("symlog", linthresh=lin)
                lo, hi = ax.get_ylim()
                ax.set_yticks([t for t in ax.get_yticks() if (t == 0 or abs(t) >= lin)
                               and lo <= t <= hi])
        ax.grid(axis="y", alpha=0.3)
    handles, labels = axes[0, 0].get_legend_handles_labels()
    fig.suptitle(f"{result.model}: eigenvalue sensitivity, {result.solver}, {result.rpm:g} rpm"
                 + (", normalised (p/λ) dλ/dp" if normalised else ", dλ/dp (λ = ω²)"),
                 fontsize=10)
    axes[0, 0].legend(handles, labels, loc="upper left", bbox_to_anchor=(1.01, 1.0),
                      borderaxespad=0.0, fontsize=7, title="elastic modes", title_fontsize=7)
    fig.tight_layout(rect=(0, 0, 1, 1 - 0.35 / fig.get_figheight()))
    path = save_figure(fig, path)
    plt.close(fig)
    return path
