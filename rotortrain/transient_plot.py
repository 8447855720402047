"""The transient verb's figure: histories vs time, one panel per unit (matplotlib Agg)."""
from __future__ import annotations

from rotortrain.plots import mode_style, save_figure

_LABELS = {"rad": "angle, rad", "rad/s": "speed, rad/s", "N m": "torque, N m"}


def transient_figure(result, path, title=None):
    """Plot every measured history of a TimeResponse against time (s), one panel per unit
    (angle rad, speed rad/s, torque N m); the final steady state dotted. Returns the path."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    units = [u for u in ("N m", "rad/s", "rad") if u in result.units]
    fig, axes = plt.subplots(len(units), 1, figsize=(8, 2.8 * len(units) + 0.6), sharex=True,
                             squeeze=False)
    try:
        for ax, unit in zip(axes[:, 0], units):
            k = 0
            for j, (m, u) in enumerate(zip(result.measured, result.units)):
                if u != unit:
                    continue
                colour, style = mode_style(k)
                ax.plot(result.time_s, result.values[:, j], color=colour, linestyle=style,
                        label=m)
                if result.final is not None and result.final[j] == result.final[j]:
                    ax.axhline(result.final[j], color=colour, linestyle=":", linewidth=0.8)
                k += 1
            ax.set_ylabel(_LABELS[unit])
            ax.grid(True, alpha=0.3)
            ax.legend(fontsize=8, loc="best")
        axes[-1, 0].set_xlabel("time, s")
        fig.suptitle(title or f"{result.model}: transient ({result.solver.upper()}); dotted: "
                              "final steady state", fontsize=10)
        fig.tight_layout()
        return save_figure(fig, path)
    finally:
        plt.close(fig)
