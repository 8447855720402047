"""Mode shapes as text: per mode its symmetry class, the disks that move most and the shafts
that carry most torque (``rotortrain modes``), and the whole shape / torque table
(``--shapes``). The numbers are the result's arrays (``ModalResult.shapes``,
``.shaft_torques``); row i is printed as mode i + 1."""
from __future__ import annotations

import numpy as np

from rotortrain.symmetry import classify

TOP = 3          # disks and shafts named per mode
IMAG_SHOWN = 1e-12   # relative: smaller imaginary parts are not printed
AT_REST = 1e-6   # disks below this fraction of a mode's largest entry: a blade mode


def _num(z, digits=3) -> str:
    """A real number to ``digits`` significant digits (no -0), a complex one as a+bj (its
    imaginary part left out below IMAG_SHOWN of |z|: the phase round-off of a real entry)."""
    z = complex(z)
    if abs(z.imag) <= IMAG_SHOWN * abs(z):
        return f"{z.real + 0.0:.{digits}g}"
    return f"{z.real + 0.0:.{digits}g}{z.imag + 0.0:+.{digits}g}j"


def _largest(labels, row, count=TOP):
    """'label value' of the ``count`` entries of largest magnitude (ties: listing order)."""
    mags = np.abs(np.asarray(row))
    if not len(mags) or mags.max() == 0.0:
        return "-"
    order = np.argsort(-mags, kind="stable")[:count]
    return ", ".join(f"{labels[j]} {_num(row[j])}" for j in order if mags[j] > 0.0)


def blade_mode(model, result, i) -> bool:
    """Mode i moves the blades only: every disk below AT_REST of its largest entry."""
    disks = {d.id for d in model.disks}
    cols = [j for j, c in enumerate(result.coordinates) if c in disks]
    whole = np.abs(result.shapes[i]).max() if result.shapes.shape[1] else 0.0
    return bool(cols) and np.abs(result.shapes[i, cols]).max() <= AT_REST * whole


def heading(result) -> str:
    """What the shape numbers are: normalisation, reference disk, units."""
    norm = ("mass-normalised (x^T M x = 1: rad per sqrt(kg m^2))"
            if result.normalisation == "mass" else "L-inf normalised (largest |entry| = 1)")
    ref = (f"; angles referred to {result.referred_to} (angle / speed relative to "
           f"{result.referred_to}, torque x that speed)" if result.referred_to else "")
    return f"mode shapes: {norm}{ref}; torques N m per unit mode"


def summary_lines(result, model) -> list[str]:
    """Per mode: symmetry class (when the model declares [symmetry]), the TOP disks of
    largest |angle| and the TOP shafts of largest |torque| ('-' for a blade mode, every disk
    below AT_REST of the mode's largest entry, whose torques are round-off)."""
    disks = {d.id for d in model.disks}
    cols = [j for j, c in enumerate(result.coordinates) if c in disks]
    labels = [result.coordinates[j] for j in cols]
    symmetric = bool(model.symmetry)
    head = f"{'#':>4}  " + (f"{'symmetry':<11} " if symmetric else "")
    lines = [heading(result),
             head + f"{'disks moving most (angle)':<44} shafts carrying most torque"]
    for i in range(len(result.s)):
        shape = dict(zip(result.coordinates, result.shapes[i].tolist()))
        kind = (classify(model, shape) or "") if symmetric else None
        moves = _largest(labels, result.shapes[i, cols])
        torque = ("- (rigid body)" if result.rigid_body[i]
                  else _largest(result.shafts, result.shaft_torques[i]))
        if not np.any(result.shapes[i]) and np.any(result.shaft_torques[i]):
            moves = "- (every coordinate at rest: inside a shaft)"    # (tmm.isolated)
        elif blade_mode(model, result, i):
            moves, torque = "- (disks at rest: a blade mode)", "-"
        lines.append(f"{i + 1:>4}  " + (f"{kind:<11} " if symmetric else "")
                     + f"{moves:<44} {torque}")
    lines.append("# is the mode number: mode # is result[# - 1] in Python (rigid-body modes "
                 "count; Measured.mode of rotortrain.identify counts elastic modes only)")
    if any(result.damped):
        lines.append("complex shapes (damped or gyroscopic): values are re+im j, the "
                     f"largest entry real; im below {IMAG_SHOWN:g} of |value| not shown")
    return lines


def full_table(result) -> list[str]:
    """Every coordinate and shaft (rows) of every mode (columns, printed numbers)."""
    width = max(12, *(len(_num(z, 5)) + 2 for z in np.ravel(result.shapes)[:2000])) \
        if result.shapes.size else 12
    name_w = max([10] + [len(c) for c in result.coordinates + result.shafts])
    top = f"{'':<{name_w}}" + "".join(f"{lab:>{width}}" for lab in result.labels)
    lines = [heading(result), "shapes (rad; flexible-blade stations V: m):", top]
    for j, c in enumerate(result.coordinates):
        lines.append(f"{c:<{name_w}}" + "".join(f"{_num(z, 5):>{width}}"
                                                  for z in result.shapes[:, j].tolist()))
    lines += ["shaft torques (N m):", top]
    for j, h in enumerate(result.shafts):
        lines.append(f"{h:<{name_w}}" + "".join(f"{_num(z, 5):>{width}}"
                                                  for z in result.shaft_torques[:, j].tolist()))
    return lines
