"""The mode-shape figure of ``rotortrain modes --plot``: one row of panels per mode, the
angle along each branch of the tree (``common.topology.branches``), the shaft torques and,
for flexible blades, the lag deflection along the radius. matplotlib is imported only here,
on use."""
from __future__ import annotations

import numpy as np

from rotortrain.common.topology import branches
from rotortrain.shape_report import blade_mode
from rotortrain.symmetry import classify

MAX_PLOT_MODES = 12      # rows drawn; later modes are left out (the title says so)
_COLOURS = ("tab:blue", "tab:orange", "tab:green", "tab:red", "tab:purple", "tab:brown",
            "tab:pink", "tab:olive", "tab:cyan", "tab:gray")


def branch_stations(model):
    """[(disks, x positions)] per branch, side by side: the first branch at 0, 1, ...;
    each later one after a gap, starting with (a repeat of) the disk it leaves from."""
    out, start = [], 0.0
    for path in branches(model):
        out.append((path, [start + k for k in range(len(path))]))
        start += len(path) + 0.5
    return out


def _gear_edges(model):
    return {frozenset(g.between) for g in model.gears}


def _angle_panel(ax, model, result, i, stations, gears):
    col = {c: j for j, c in enumerate(result.coordinates)}
    row = np.real(result.shapes[i])
    x_of, ticks, names = {}, [], []
    for k, (path, xs) in enumerate(stations):
        colour = _COLOURS[k % len(_COLOURS)]
        ys = [row[col[d]] for d in path]
        for n in range(len(path) - 1):
            style = ":" if frozenset(path[n:n + 2]) in gears else "-"
            ax.plot(xs[n:n + 2], ys[n:n + 2], style, color=colour, lw=1.4)
        ax.plot(xs[k > 0:], ys[k > 0:], "o", color=colour, ms=4,
                label=f"branch {k + 1}: {path[0]}..{path[-1]}")
        if k > 0:                 # the junction, drawn on its own branch already
            ax.plot(xs[:1], ys[:1], "o", mfc="white", color=colour, ms=4)
            ax.axvline(xs[0] - 0.75, color="0.6", lw=0.6)
        for d, x in zip(path, xs):
            x_of.setdefault(d, x)
        ticks += xs
        names += path
    hubs = {r.id: r.hub for r in model.rotors}
    blade = [c for c in result.coordinates
             if c.split(".")[0] in hubs and ".V" not in c and c not in x_of]
    if blade:
        xb = [x_of[hubs[c.split(".")[0]]] + 0.25 + 0.2 * k for k, c in enumerate(blade)]
        ax.set_xlim(min(ticks) - 0.3, max(ticks + xb) + 0.4)
        yb = [row[col[c]] for c in blade]
        ax.plot(xb, yb, "x", color="k", ms=5, label="rigid-blade lag coordinates")
        for c, x, y in zip(blade, xb, yb):
            ax.annotate(c.split(".", 1)[1], (x, y), textcoords="offset points",
                        xytext=(3, -3), fontsize=6)
    ax.axhline(0.0, color="k", lw=0.5)
    ref = result.referred_to
    part = "Re " if np.iscomplexobj(result.shapes) else ""
    ax.set_ylabel(f"{part}angle / speed rel. {ref} [rad]" if ref else f"{part}angle [rad]",
                  fontsize=8)
    ax.set_xticks(ticks, names, fontsize=7, rotation=45)
    ax.grid(alpha=0.3)


def _torque_panel(ax, model, result, i, order):
    ref = result.referred_to
    torque = np.real(result.shaft_torques[i])
    if blade_mode(model, result, i):                 # torques of round-off size
        torque = np.zeros_like(torque)
        ax.text(0.5, 0.7, "disks at rest (a blade mode): no shaft torque",
                transform=ax.transAxes, ha="center", fontsize=8)
    x = np.arange(len(order))
    ax.bar(x, [torque[j] for j in order], color="tab:orange")
    ax.set_xticks(x, [result.shafts[j] for j in order], fontsize=7, rotation=45)
    if result.rigid_body[i]:
        ax.text(0.5, 0.7, "rigid body: no shaft torque", transform=ax.transAxes,
                ha="center", fontsize=8)
    ax.axhline(0.0, color="k", lw=0.5)
    part = "Re " if np.iscomplexobj(result.shaft_torques) else ""
    ax.set_ylabel(f"{part}torque x speed rel. {ref} [N m]" if ref else f"{part}shaft torque [N m]",
                  fontsize=8)
    ax.grid(axis="y", alpha=0.3)


def _shaft_order(model, result, stations):
    """Shaft columns in the order of the branches (then any others)."""
    index = {h: j for j, h in enumerate(result.shafts)}
    pair = {frozenset(s.between): s.id for s in model.shafts}
    order = []
    for path, _ in stations:
        for n in range(len(path) - 1):
            h = pair.get(frozenset(path[n:n + 2]))
            if h in index and index[h] not in order:
                order.append(index[h])
    return order + [j for j in range(len(result.shafts)) if j not in order]


def mode_shape_figure(model, result, path):
    """Draw the first MAX_PLOT_MODES modes of ``result`` (a ModalResult of ``model``) to
    ``path`` (see plots.plot_target); returns the path written. Complex shapes (damped,
    gyroscopic): the real part, the largest entry being real (eq. 13). Branches side by
    side (a later one starts with a hollow repeat of the disk it leaves from); gear meshes
    dotted: unreferred, the angle jumps there by the ratio; referred, it does not."""
    from rotortrain.figures import _plt, _save, blade_deflection_panel

    plt = _plt()
    shown = list(range(min(len(result.s), MAX_PLOT_MODES)))
    flexible = any(".V" in c for c in result.coordinates)
    ncol = 3 if flexible else 2
    stations = branch_stations(model)
    gears = _gear_edges(model)
    order = _shaft_order(model, result, stations)
    fig, axes = plt.subplots(max(1, len(shown)), ncol, squeeze=False,
                             figsize=(5.0 * ncol, 2.5 * max(1, len(shown)) + 0.6))
    f = result.frequencies_hz
    for r, i in enumerate(shown):
        shape = dict(zip(result.coordinates, result.shapes[i].tolist()))
        kind = classify(model, shape) if model.symmetry else None
        note = ", rigid body" if result.rigid_body[i] else (f", {kind}" if kind else "")
        _angle_panel(axes[r, 0], model, result, i, stations, gears)
        axes[r, 0].set_title(f"mode {i + 1}: {f[i]:.4g} Hz{note}", fontsize=9)
        _torque_panel(axes[r, 1], model, result, i, order)
        axes[r, 1].set_title(f"mode {i + 1}: shaft torques", fontsize=9)
        if flexible:
            blade_deflection_panel(axes[r, 2], model, shape)
            axes[r, 2].set_title(f"mode {i + 1}: blade lag deflection", fontsize=9)
    if shown:
        axes[0, 0].legend(fontsize=6, loc="best")
    norm = "mass-normalised" if result.normalisation == "mass" else "L-inf normalised"
    ref = f", referred to {result.referred_to}" if result.referred_to else ""
    more = (f"; modes 1-{len(shown)} of {len(result.s)} (choose with --count / --fmax)"
            if len(result.s) > len(shown) else "")
    fig.suptitle(f"{result.model}: mode shapes ({result.solver}, {result.rpm:g} rpm, "
                 f"{norm}{ref}){more}", fontsize=10)
    return _save(fig, path)
