"""Figures (matplotlib, Agg backend, imported only inside the functions)."""
from __future__ import annotations

import math
from pathlib import Path

import numpy as np

from rotortrain.common import RotortrainError


def plot_frequency_function(model, report, path):
    """The TMM frequency function on a signed log scale, with roots, poles and the count.

    y = sign(F) log10(|F| / F_floor), clipped at 0, F the product of the top pivots
    (N m/rad) of the undamped skeleton, F_floor its 2nd-percentile magnitude on the grid
    (so the curve crosses zero at roots and runs off at poles). Roots: circles on y = 0;
    exact 0 Hz modes (rigid body, blades without lag stiffness): a square at f = 0, as they
    are not roots of the search; poles: dashed lines; the count staircase N (eigenvalues
    below f) and the clamped count C on the right axis.
    """
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    import rotortrain

    diag = report["diagnostics"]
    roots = [m["omega_rad_s"] / (2 * math.pi) for m in report["modes"]
             if not m["rigid_body"] and m["eigenvalue"][1] != 0.0]
    if not model.damped:
        roots = [r["frequency_hz"] for r in diag["roots"]]
    poles = report.get("poles_hz", [])
    f_top = report["fmax_hz"] or 1.15 * max(roots + poles + [1.0])
    f = np.linspace(f_top * 1e-4, f_top, 4000)
    f = np.unique(np.concatenate([f, *[r * (1 + np.linspace(-3e-3, 3e-3, 41))
                                       for r in roots + poles if r < f_top]]))
    sign, log_mag, n_all, n_clamped = rotortrain.tmm.frequency_function(
        model, 2 * math.pi * f, rpm=report.get("rpm", 0.0), rotor=report.get("rotor"))
    y = sign * np.clip(log_mag - float(np.percentile(log_mag, 2.0)), 0.0, None)
    fig, ax = plt.subplots(figsize=(9, 4.8))
    ax.plot(f, y, lw=1.0, color="tab:blue", label="frequency function (signed log)")
    ax.axhline(0.0, color="k", lw=0.5)
    for p in poles:
        ax.axvline(p, color="tab:red", ls="--", lw=0.8)
    ax.plot(roots, np.zeros(len(roots)), "o", mfc="none", color="tab:green", label="roots")
    zeros = report.get("zero_frequency_modes", [])
    if zeros:
        ax.plot([0.0], [0.0], "s", mfc="none", ms=9, color="tab:orange",
                label=f"{len(zeros)} exact 0 Hz mode(s), not searched")
    ax.plot([], [], ls="--", color="tab:red", label="poles (clamped system)")
    ax.set_xlabel("frequency [Hz]")
    ax.set_ylabel(r"sign(F) log$_{10}$(|F| / F$_{floor}$)")
    title = f"{model.name}: TMM frequency function"
    ax.set_title(title + (" (undamped skeleton)" if model.damped else ""))
    ax2 = ax.twinx()
    ax2.step(f, n_all, where="post", color="tab:purple", lw=1.2, label="count N")
    ax2.step(f, n_clamped, where="post", color="tab:gray", lw=0.8, ls=":", label="clamped count C")
    ax2.set_ylabel("eigenvalues below f")
    h1, l1 = ax.get_legend_handles_labels()
    h2, l2 = ax2.get_legend_handles_labels()
    ax.legend(h1 + h2, l1 + l2, loc="lower right", fontsize=8)
    fig.tight_layout()
    try:
        path = save_figure(fig, path)
    finally:
        plt.close(fig)
    return path


PLOT_FORMATS = ("png", "pdf", "svg", "eps", "ps")


def plot_target(path) -> Path:
    """The file a figure for ``path`` is written to (see _plot_target); a path the system
    cannot even look at (a name too long) is the user's error too."""
    try:
        return _plot_target(path)
    except (OSError, ValueError) as exc:
        name = str(path)
        raise RotortrainError(f"cannot write the plot {name[:60]}{'...' if len(name) > 60 else ''}"
                              f": {getattr(exc, 'strerror', None) or exc}") from None


def _plot_target(path) -> Path:
    """The file a figure for ``path`` is written to: ``path`` itself when it ends in one of
    PLOT_FORMATS (any case), ``path`` + '.png' when it has no suffix. A directory, an
    unsupported suffix or an empty name is the user's error (exit 2), checked before any
    analysis runs, so that the path the CLI reports is the one written."""
    name = str(path)
    if not name.strip():
        raise RotortrainError("--plot needs a file name, e.g. out.png")
    supported = ", ".join("." + f for f in PLOT_FORMATS)
    target = Path(name)
    if name.endswith(("/", "\\")) or target.is_dir():
        raise RotortrainError(f"cannot write the plot {name}: it is a directory; give a file "
                              f"name ending in {supported}")
    suffix = target.suffix.lower()[1:]
    if not suffix:
        target = target.with_name(target.name + ".png")
        if target.is_dir():
            raise RotortrainError(f"cannot write the plot {target}: it is a directory")
    elif suffix not in PLOT_FORMATS:
        raise RotortrainError(f"cannot write the plot {name}: unsupported file type "
                              f"'.{suffix}' (supported: {supported}; no suffix: .png)")
    for parent in target.parents:
        if parent.exists() and not parent.is_dir():
            raise RotortrainError(f"cannot write the plot {target}: {parent} is not a directory")
    return target


def save_figure(fig, path) -> Path:
    """Write a figure (format from the suffix, see plot_target), creating the directory; a
    path that cannot be written is the user's error (exit 2), not a traceback. Returns the
    path written."""
    target = plot_target(path)
    try:
        target.parent.mkdir(parents=True, exist_ok=True)
        fig.savefig(target, dpi=120, format=target.suffix.lower()[1:])
    except OSError as exc:
        raise RotortrainError(f"cannot write the plot {target}: {exc.strerror or exc}") from None
    return target
