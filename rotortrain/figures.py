"""Figures of the seed's studies (matplotlib, Agg; imported only when a figure is drawn)."""
from __future__ import annotations

import numpy as np


def _plt():
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    return plt


def _save(fig, path):
    from rotortrain.plots import save_figure

    plt = _plt()
    try:
        fig.tight_layout()
        path = save_figure(fig, path)
    finally:
        plt.close(fig)
    return path


def _overlay(ax, sw, j, first):
    """The other solver's tracked frequency as dots."""
    ax.plot(sw.values, sw.frequencies_hz[:, j], ".", color="k", ms=2.5,
            label=f"{sw.solver.upper()} (dots)" if first else None)


def fan_plot(fans: dict, title, path, overlay: dict | None = None):
    """Seed Figs. 15-16: coupling frequency vs rotor speed, one curve per mast stiffness,
    one panel per coupled mode; overlay: the other solver's fans, drawn as dots."""
    plt = _plt()
    fig, axes = plt.subplots(1, 2, figsize=(11, 4.5))
    for n, (k, sw) in enumerate(fans.items()):
        elastic = [j for j in range(sw.eigenvalues.shape[1]) if not sw.rigid[j]]
        for ax, j in zip(axes, elastic[:2]):
            ax.plot(sw.values, sw.frequencies_hz[:, j], label=f"mast GJ/l = {k:.0e} N m/rad")
            if overlay is not None:
                _overlay(ax, overlay[k], j, n == 0)
    for n, ax in enumerate(axes, start=1):
        ax.set_xlabel("rotor speed [rpm]")
        ax.set_ylabel("frequency [Hz]")
        ax.set_title(f"{title}: coupled mode {n}")
        ax.grid(alpha=0.3)
    axes[0].legend(fontsize=7)
    return _save(fig, path)


def damped_plot(results: dict, title, path, count=8, overlay: dict | None = None):
    """Seed Figs. 34 and 48: damped frequency w_d vs rpm, one panel per lag damper;
    overlay: the other solver's results, drawn as dots."""
    plt = _plt()
    fig, axes = plt.subplots(1, len(results), figsize=(5 * len(results), 4.5), squeeze=False)
    for ax, (c, sw) in zip(axes[0], results.items()):
        for j in range(min(count, sw.eigenvalues.shape[1])):
            if sw.rigid[j]:
                continue
            ax.plot(sw.values, sw.frequencies_hz[:, j], label=f"mode {j + 1}")
            if overlay is not None:
                _overlay(ax, overlay[c], j, j == 1)
        ax.set_title(f"{title}: C = {c:g} N m s/rad")
        ax.set_xlabel("rotor speed [rpm]")
        ax.set_ylabel("damped frequency ω_d [Hz]")
        ax.grid(alpha=0.3)
    axes[0, 0].legend(fontsize=7)
    return _save(fig, path)


def mode_shape_plot(model, table, path, chains, modes=4):
    """Relative twist psi_b - psi_a of every shaft (rad per unit mode), chain 1 and chain 2
    (seed 5.1.4 / 5.2.1), for the first modes of a ModeTable; flexible blades add the lag
    deflection along the radius."""
    from rotortrain.studies import relative_twist

    plt = _plt()
    shown = table.modes[:modes]
    flexible = [k for k in shown[0].shape if ".V" in k] if shown else []
    ncol = 3 if flexible else 2
    fig, axes = plt.subplots(len(shown), ncol, figsize=(4.2 * ncol, 2.6 * len(shown)),
                             squeeze=False)
    for row, (mode, kind) in enumerate(zip(shown, table.kinds)):
        twist = relative_twist(model, mode)
        for col, (name, shafts) in enumerate(chains.items()):
            ax = axes[row, col]
            ax.bar(shafts, [twist[s].real for s in shafts], color="tab:blue")
            ax.axhline(0, color="k", lw=0.5)
            ax.set_title(f"{mode.frequency_hz:.3f} Hz ({kind or '-'}): {name}", fontsize=9)
            ax.set_ylabel("relative twist [rad]")
            ax.tick_params(axis="x", labelsize=7, rotation=45)
        if flexible:
            blade_deflection_panel(axes[row, 2], model, mode.shape)
    return _save(fig, path)


def blade_deflection_panel(ax, model, shape: dict):
    """Lag deflection V (m, real part) along the radius of every flexible blade coordinate
    of ``shape`` (keys ROTOR.Vj or ROTOR.bladeI.Vj), 0 at the root radius."""
    flexible = [k for k in shape if ".V" in k]
    for r in sorted({k.split(".")[0] for k in flexible}):
        rotor = next(x for x in model.rotors if x.id == r)
        radii = [rotor.root_radius] + [seg.span[1] for seg in rotor.segments]
        keys = [k for k in flexible if k.startswith(r + ".")]
        for b in sorted({k.rsplit(".", 1)[0] for k in keys}):
            v = [0.0] + [complex(shape[f"{b}.V{j}"]).real for j in range(1, len(radii))]
            ax.plot(radii, v, marker=".", label=b)
    ax.set_xlabel("radius [m]")
    ax.set_ylabel("lag deflection V [m]")
    ax.legend(fontsize=6)
    ax.grid(alpha=0.3)


def torque_plot(tables: dict, path, kind=None):
    """Seed section 6: RMS modal torque per shaft (N m per unit mode) for several models."""
    plt = _plt()
    fig, axes = plt.subplots(1, len(tables), figsize=(6 * len(tables), 4.2), squeeze=False)
    for ax, (label, table) in zip(axes[0], tables.items()):
        ax.bar(table.shafts, table.rms(kind), color="tab:orange")
        ax.set_title(f"{label}: RMS torque over {kind or 'all'} modes", fontsize=9)
        ax.set_ylabel("RMS modal torque [N m per unit mode]")
        ax.tick_params(axis="x", labelsize=8, rotation=45)
        ax.grid(axis="y", alpha=0.3)
    return _save(fig, path)


def one_damper_plot(rows, title, path):
    """Seed 6.1: interconnect torque, uniform dampers vs one damper inoperative, per mode."""
    plt = _plt()
    fig, ax = plt.subplots(figsize=(9, 4.5))
    x = np.arange(len(rows))
    uniform = [max(r["uniform"]) for r in rows]
    faulty = [max(r["faulty"]) for r in rows]
    ax.bar(x - 0.2, uniform, 0.4, label="uniform dampers")
    ax.bar(x + 0.2, faulty, 0.4, label="one blade damper inoperative")
    ax.set_xticks(x, [f"{r['frequency_hz']:.2f} Hz\n{r['kind']}" for r in rows], fontsize=7)
    ax.set_ylabel("interconnect shaft torque |T| [N m per unit mode]")
    ax.set_title(title)
    ax.legend(fontsize=8)
    ax.grid(axis="y", alpha=0.3)
    return _save(fig, path)
