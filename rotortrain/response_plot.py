"""Frequency-response figure (matplotlib, Agg backend, imported inside the function)."""
from __future__ import annotations

import numpy as np

_STYLES = ("-", "--", ":", "-.")


def response_figure(results, path):
    """Magnitude (log scale) and phase (deg) vs Hz of one or more FrequencyResponse results
    of the same grid: one colour per measured quantity, one line style per solver (both
    solvers overlaid with ``--compare``); angles (rad) and torques (N m) on separate
    magnitude axes when both are measured."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    first = results[0]
    units = list(dict.fromkeys(first.units))
    fig, axes = plt.subplots(len(units) + 1, 1, figsize=(8, 3.0 * (len(units) + 1)),
                             sharex=True, squeeze=False)
    axes = axes[:, 0]
    colours = plt.rcParams["axes.prop_cycle"].by_key()["color"]
    for k, res in enumerate(results):
        style = _STYLES[k % len(_STYLES)]
        for j, (m, u) in enumerate(zip(res.measured, res.units)):
            z = res.values[:, j]
            colour = colours[j % len(colours)]
            label = f"{m} ({res.solver})" if len(results) > 1 else m
            mag = np.where(np.abs(z) > 0, np.abs(z), np.nan)
            axes[units.index(u)].semilogy(res.frequency_hz, mag, style, color=colour,
                                          label=label)
            axes[-1].plot(res.frequency_hz, np.degrees(np.angle(z)), style, color=colour,
                          label=label)
    for ax, u in zip(axes, units):
        quantity = "angle" if u == "rad" else "torque"
        ax.set_ylabel(f"|{quantity}| [{u}]")
        ax.legend(fontsize="small")
        ax.grid(True, which="both", alpha=0.3)
    axes[-1].set_ylabel("phase [deg]")
    axes[-1].set_xlabel("frequency [Hz]")
    axes[-1].set_ylim(-185, 185)
    axes[-1].grid(True, alpha=0.3)
    loads = ", ".join(f"{k} = {complex(v).real:g} N m" if complex(v).imag == 0 else
                      f"{k} = {complex(v):g} N m" for k, v in first.excitation.items())
    zeta = first.diagnostics.get("modal_damping")
    extra = "" if zeta is None else f", modal damping {zeta:g}"
    axes[0].set_title(f"{first.model}: response to {loads} at {first.rpm:g} rpm{extra}")
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return path
