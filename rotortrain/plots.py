"""Figures (matplotlib, Agg backend, imported only inside the functions)."""
from __future__ import annotations

import math
from pathlib import Path

import numpy as np

from rotortrain.common import RotortrainError
from rotortrain.common.blade import harmonic_hz


ROOTS_YLABEL = "signed log |F| (pole-free frequency function)"


def pole_free_function(model, f_hz, rpm=0.0, rotor=None):
    """(sign, log10 |G|, N, C) at each frequency f_hz (Hz): G = F prod_p (1 - f^2 / f_p^2),
    F the TMM frequency function (the product of the top pivots, N m/rad: det of the dynamic
    stiffness over that of the clamped system) and f_p its poles with their multiplicity
    (the clamped system's eigenvalues, ``tmm.poles``), so G is det(K - w^2 M) / det(K_c): its
    sign changes are the roots only (NaN within ~1e-12 relative of a pole, where F and the
    factor are both ill-defined); N, C: the counts of eigenvalues and of clamped ones below
    f."""
    import rotortrain

    f_hz = np.asarray(f_hz, dtype=float)
    sign, log_mag, n_all, n_clamped = rotortrain.tmm.frequency_function(model, 2 * math.pi * f_hz,
                                                                       rpm=rpm, rotor=rotor)
    # from half the lowest frequency asked for: a pole below it keeps one sign of its factor
    # over the whole grid, so it needs no factor
    low = 0.5 * float(np.min(f_hz[f_hz > 0])) if np.any(f_hz > 0) else 1.0
    omega, size = rotortrain.tmm.poles(model, 2 * math.pi * low,
                                       2 * math.pi * float(np.max(f_hz)) * 1.001,
                                       rpm=rpm, rotor=rotor)
    for w, n in zip(omega, size):
        factor = 1.0 - (f_hz / (w / (2 * math.pi))) ** 2
        at_pole = np.abs(factor) < 1e-12         # F and its factor both ill-defined there
        sign = np.where(at_pole, np.nan, sign * np.sign(factor) ** int(n))
        log_mag = log_mag + int(n) * np.log10(np.maximum(np.abs(factor), 1e-300))
    return sign, log_mag, n_all, n_clamped


def plot_frequency_function(model, report, path):
    """The TMM frequency function on a signed log scale, with roots, poles and the count.

    y = sign(G) log10(|G| / G_floor), clipped at 0, G the pole-free frequency function of
    the undamped skeleton (``pole_free_function``: the TMM's F with its poles divided out),
    G_floor its 2nd-percentile magnitude on the grid (so the curve crosses zero at the roots
    and nowhere else). Roots: circles on y = 0;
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
    sign, log_mag, n_all, n_clamped = pole_free_function(model, f, rpm=report.get("rpm", 0.0),
                                                          rotor=report.get("rotor"))
    y = sign * np.clip(log_mag - float(np.nanpercentile(log_mag[np.isfinite(sign)], 2.0)),
                       0.0, None)
    fig, ax = plt.subplots(figsize=(9, 5.4))
    ax.plot(f, y, lw=1.0, color="tab:blue", label="pole-free frequency function G (signed log)")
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
    ax.set_ylabel(ROOTS_YLABEL)
    title = f"{model.name}: TMM frequency function"
    ax.set_title(title + (" (undamped skeleton)" if model.damped else ""))
    ax2 = ax.twinx()
    ax2.step(f, n_all, where="post", color="tab:purple", lw=1.2, label="count N")
    ax2.step(f, n_clamped, where="post", color="tab:gray", lw=0.8, ls=":", label="clamped count C")
    ax2.set_ylabel("eigenvalues below f")
    h1, l1 = ax.get_legend_handles_labels()
    h2, l2 = ax2.get_legend_handles_labels()
    # below the axes, clear of the curve and of the count staircase
    ax.legend(h1 + h2, l1 + l2, loc="upper center", bbox_to_anchor=(0.5, -0.13),
              ncol=3, fontsize=8, frameon=False)
    return finish(fig, path)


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


def csv_target(path) -> str:
    """The CSV file ``path`` after the checks a CLI run makes before any analysis (the
    ``--csv`` of modes, response, orders, transient): a name, not a directory, in a folder
    that exists and can be written. RotortrainError (exit 2) otherwise; nothing is created."""
    import os

    name = str(path)
    short = f"{name[:60]}{'...' if len(name) > 60 else ''}"
    if not name.strip():
        raise RotortrainError("--csv needs a file name, e.g. out.csv")
    try:
        target = Path(name)
        if name.endswith(("/", "\\")) or target.is_dir():
            raise RotortrainError(f"--csv {short}: it is a directory; give a file name, e.g. "
                                  "out.csv")
        folder = target.parent
        if not folder.is_dir():
            raise RotortrainError(f"--csv {short}: the folder {str(folder)[:60]} does not exist "
                                  "or is not a directory")
        if not os.access(folder, os.W_OK) or (target.exists() and not os.access(target, os.W_OK)):
            raise RotortrainError(f"--csv {short}: cannot write it (permission denied)")
    except (OSError, ValueError) as exc:
        raise RotortrainError(f"--csv {short}: cannot write it: "
                              f"{getattr(exc, 'strerror', None) or exc}") from None
    return name


def finish(fig, path) -> Path:
    """tight_layout, save (``save_figure``) and close a figure; the path written."""
    import matplotlib.pyplot as plt

    fig.tight_layout()
    try:
        return save_figure(fig, path)
    finally:
        plt.close(fig)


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


LINE_STYLES = ("-", "--", "-.", ":")       # cycled with the colours: neighbours always differ


def mode_style(k):
    """(colour, line style) of the k-th drawn mode: tab10 colours and four dash patterns
    cycled together, so two neighbouring modes (a close pair) differ in both."""
    return f"C{k % 10}", LINE_STYLES[k % len(LINE_STYLES)]


CLOSE_PAIR = 0.01      # curves within 1 % of each other over the whole sweep: a close pair


def close_pairs(frequencies_hz, columns):
    """{upper column: lower column} of neighbouring tracked curves whose relative distance
    stays below CLOSE_PAIR over the whole sweep (they would hide each other)."""
    out = {}
    for lo, hi in zip(columns, columns[1:]):
        a, b = frequencies_hz[:, lo], frequencies_hz[:, hi]
        gap = np.abs(b - a) / np.maximum(np.maximum(np.abs(a), np.abs(b)), 1e-300)
        if lo not in out and np.all(gap < CLOSE_PAIR):
            out[hi] = lo
    return out


def check_fmax(fmax, flag="--fmax"):
    """A plot's frequency limit (Hz): a finite number > 0."""
    if fmax is None:
        return None
    try:
        value = float(fmax)
    except (TypeError, ValueError):
        value = math.nan
    if not (math.isfinite(value) and value > 0):
        raise RotortrainError(f"{flag} {fmax!r}: the frequency limit must be a finite number "
                              "of Hz > 0")
    return value


def cluster_points(xy, radius):
    """Greedy clusters of points (in axes fractions) closer than ``radius`` to a cluster's
    first point: [(mean x, mean y, [indices])], in the order of the first points."""
    out = []
    for i, (x, y) in enumerate(xy):
        for c in out:
            if math.hypot(x - c[3][0], y - c[3][1]) < radius:
                c[2].append(i)
                break
        else:
            out.append([x, y, [i], (x, y)])
    return [(float(np.mean([xy[j][0] for j in c[2]])), float(np.mean([xy[j][1] for j in c[2]])),
             c[2]) for c in out]


def _critical_markers(ax, crossings, x0, x1, top, colour_of):
    """One circle per cluster of critical speeds closer than 1.5 % of the axes (a count
    beside a circle that stands for several); those above the frequency limit are left out."""
    shown = [c for c in crossings if c.frequency_hz <= top]
    xy = [((c.rpm - x0) / ((x1 - x0) or 1.0), c.frequency_hz / top) for c in shown]
    merged = 0
    for fx, fy, members in cluster_points(xy, 0.015):
        x = x0 + fx * (x1 - x0)
        colours = {colour_of(shown[j]) for j in members}
        ax.plot(x, fy * top, "o", mfc="none", ms=7, mew=1.3, clip_on=False,
                mec=colours.pop() if len(colours) == 1 else "k")    # whole at the edges too
        if len(members) > 1:
            merged += 1
            ax.annotate(f"{len(members)}", (x, fy * top), xytext=(-5, -11) if fx > 0.93 else
                        (4, 3), textcoords="offset points", fontsize=7, color="k",
                        ha="right" if fx > 0.93 else "left")
    return len(shown), merged


def _line_labels(ax, labels, x0, x1, top):
    """Label each excitation line where it leaves the axes (the top edge or the right edge);
    lines that coincide share one label ('2/rev = d1 2x'), and labels on one edge closer than
    3 % of it are moved apart."""
    groups = []
    for per_rev, text, colour in sorted(labels, key=lambda t: t[0]):
        if groups and math.isclose(groups[-1][0], per_rev, rel_tol=1e-9):
            groups[-1][1].append(text)
        else:
            groups.append((per_rev, [text], colour))
    top_edge, right_edge = [], []
    for per_rev, texts, colour in groups:
        x_hit = 60.0 * top / per_rev
        if x_hit <= x1:
            top_edge.append([(x_hit - x0) / ((x1 - x0) or 1.0), " = ".join(texts), colour])
        else:
            right_edge.append([harmonic_hz(x1, per_rev) / top, " = ".join(texts), colour])
    for edge in (top_edge, right_edge):
        edge.sort(key=lambda t: t[0])
        for a, b in zip(edge, edge[1:]):
            b[0] = max(b[0], a[0] + (0.018 if edge is top_edge else 0.03))
    for fx, text, colour in top_edge:
        ax.annotate(text, (fx, 1.0), xycoords="axes fraction", xytext=(0, 2),
                    textcoords="offset points", fontsize=7, color=colour, rotation=90,
                    ha="center", va="bottom")
    for fy, text, colour in right_edge:
        ax.annotate(text, (1.0, min(fy, 0.99)), xycoords="axes fraction", xytext=(-2, 0),
                    textcoords="offset points", fontsize=7, color=colour, ha="right",
                    va="bottom")
    return max([len(t[1]) for t in top_edge] + [0])


def _certified_marks(ax, result, top):
    """The certified diagram's marks: the certificate's top frequency (a dash-dot line, its
    statement in the legend) and every close approach (a square, labelled crossing or
    veering)."""
    cert = result.certificate
    if cert["top_hz"] is None:            # nothing to count below (every mode at 0 Hz)
        return
    pts = [p for p in cert["points"] if p.get("certified", True)]
    good = sum(p["agree"] for p in pts)
    text = (f"certificate: below {cert['top_hz']:.4g} Hz counted = listed at {good}/{len(pts)}"
            f" speeds ({'TMM Sturm count' if 'TMM' in cert['method'] else 'FEM inertia'})")
    if len(pts) < len(cert["points"]):
        text += f"; {len(cert['points']) - len(pts)} speeds not certified"
    if cert["top_hz"] <= top:
        ax.axhline(cert["top_hz"], color="tab:green", ls="-.", lw=1.0, label=text)
    else:
        ax.plot([], [], " ", label=text)
    first = True
    for e in result.approaches or []:
        if e["frequency_hz"] > top:
            continue
        colour = "tab:blue" if e["label"] == "crossing" else "tab:purple"
        ax.plot(e["rpm"], e["frequency_hz"], "s", mfc="none", mec=colour, ms=9,
                label="close approaches (crossing / veering)" if first else None)
        first = False
        ax.annotate(e["label"] + ("" if e["consistent"] else "?"),
                    (e["rpm"], e["frequency_hz"]), xytext=(6, -10),
                    textcoords="offset points", fontsize=7, color=colour)


def campbell_plot(result, path, overlay=None, fmax=None):
    """The Campbell diagram: tracked modes (colour and dash cycled, so close pairs differ),
    the 1..n/rev lines (grey dashes, labelled at the top), the --orders lines of each member
    (one colour per member, dotted, labelled), the operating speed (a red vertical line), the
    critical speeds (circles; crossings closer than 1.5 % of the axes share one circle with
    their count beside it), the legend outside the axes on the right; a certified result
    (``campbell(certify=True)``) adds its top frequency and the labelled approaches. fmax:
    the frequency axis, Hz (default: 1.05 x the highest tracked frequency). ``overlay`` (e.g. the other
    solver's result) adds its tracked frequencies as dots and its critical speeds as crosses."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    sw = result.sweep
    fmax = check_fmax(fmax)
    top = fmax or (float(np.max(sw.frequencies_hz)) * 1.05 if sw.frequencies_hz.size else 1.0)
    x0, x1 = float(sw.values[0]), float(sw.values[-1])
    fig, ax = plt.subplots(figsize=(12, 6.5))
    elastic = [k for k in range(sw.eigenvalues.shape[1]) if not sw.rigid[k]
               and np.min(sw.frequencies_hz[:, k]) <= top]      # modes above fmax: not drawn
    partner = close_pairs(sw.frequencies_hz, elastic)
    for i, k in enumerate(elastic):
        colour, style = mode_style(i)
        width, alpha, name = 1.6, 1.0, result.names[k]
        if k in partner.values():             # the lower mode of a close pair: wide, pale
            width, alpha = 4.0, 0.45
        if k in partner:                      # the upper one: thin and dashed, drawn over it
            width, style = 1.2, (0, (4, 2))
            name += f" (close to mode {partner[k] + 1})"
        ax.plot(sw.values, sw.frequencies_hz[:, k], lw=width, color=colour, ls=style,
                alpha=alpha, label=name, zorder=3 if k in partner else 2)

    labels = []          # (per_rev, text, colour) of every excitation line

    for n in range(1, result.harmonics + 1):
        ax.plot(sw.values, harmonic_hz(sw.values, n), color="0.45", ls=(0, (5, 4)), lw=0.6,
                label="n/rev lines, n = 1.." + str(result.harmonics) if n == 1 else None)
        labels.append((float(n), f"{n}/rev", "0.3"))
    members = list(dict.fromkeys(o.member for o in result.orders))
    member_colour = {m: plt.get_cmap("Dark2")(i % 8) for i, m in enumerate(members)}
    for m in members:
        lines = [o for o in result.orders if o.member == m]
        for i, o in enumerate(lines):
            ax.plot(sw.values, harmonic_hz(sw.values, o.per_rev), color=member_colour[m], ls=":",
                    lw=1.3, label=(f"{m} orders {', '.join(f'{x.order:g}' for x in lines)} "
                                   f"(speed {o.speed_ratio:.4g} x)") if i == 0 else None)
            labels.append((o.per_rev, f"{m} {o.order:g}x", member_colour[m]))
    longest = _line_labels(ax, labels, x0, x1, top)
    if result.operating_rpm is not None:
        ax.axvline(result.operating_rpm, color="k", lw=2.0, alpha=0.7,
                   label=f"operating speed {result.operating_rpm:g} rpm")

    def colour_of(c):
        return member_colour[c.line.member] if c.line is not None else "tab:red"

    shown, merged = _critical_markers(ax, result.crossings, x0, x1, top, colour_of)
    ax.plot([], [], "o", mfc="none", mec="tab:red", label=f"critical speeds ({shown}"
            + (f"; a number: that many merged" if merged else "") + ")")
    if getattr(result, "certificate", None) is not None:
        _certified_marks(ax, result, top)
    if overlay is not None:
        osw = overlay.sweep
        first = True
        for k in range(osw.eigenvalues.shape[1]):
            if not osw.rigid[k]:
                ax.plot(osw.values[::3], osw.frequencies_hz[::3, k], ".", color="0.4", ms=3,
                        label=f"{osw.solver.upper()} (dots)" if first else None)
                first = False
        for c in overlay.crossings:
            if c.frequency_hz <= top:
                ax.plot(c.rpm, c.frequency_hz, "x", color="k", ms=5)
    ax.set_xlabel(result.reference)
    ax.set_ylabel("frequency [Hz]")
    ax.set_xlim(x0, x1)
    ax.set_ylim(0, top)
    title = f"{sw.model}: Campbell diagram ({sw.solver.upper()}"
    title += f", {overlay.sweep.solver.upper()} dots and crosses)" if overlay else ")"
    ax.set_title(title, fontsize=10, pad=6 + 4.2 * longest)   # above the line labels
    ax.grid(alpha=0.3)
    ax.legend(fontsize=7, loc="upper left", bbox_to_anchor=(1.01, 1.0), borderaxespad=0.0)
    return finish(fig, path)
