"""Mode shapes for reading: referred to a reference disk (seed Table 4), mass-normalised,
labelled, exported (CSV, pandas). Pure post-processing of a ModalResult's arrays: no solver.

Referring (seed Table 4, "equivalent parameters ... referred to a common shaft"): a disk
turning n times as fast as the reference disk (n from the gear ratios, ``speed_ratios``) has
its angle divided by n, so a gear train turning rigidly reads as one shaft (every referred
angle equal); its inertia then counts as J n^2 and a shaft's stiffness as k n^2, and a shaft
torque is multiplied by n (the power T w is kept). Blade coordinates go with their hub.
"""
from __future__ import annotations

import copy
import csv
import io

import numpy as np

from .blade import rigid_blade
from .errors import RotortrainError
from .topology import speed_ratios

NORMALISATIONS = ("linf", "mass")


def coordinate_speeds(model, coordinates, reference) -> np.ndarray:
    """Speed of each coordinate's member relative to disk ``reference`` [n]: a disk's own
    (``speed_ratios``), a blade coordinate's its rotor's hub's."""
    ratio = speed_ratios(model, reference)
    hubs = {r.id: r.hub for r in model.rotors}
    out = []
    for c in coordinates:
        if c in ratio:
            out.append(ratio[c])
        elif c.split(".")[0] in hubs:
            out.append(ratio[hubs[c.split(".")[0]]])
        else:
            raise RotortrainError(f"coordinate {c!r} belongs to no disk or rotor of model "
                                  f"'{model.name}' (was the result computed for this model?)")
    return np.array(out, float)


def shaft_speeds(model, shafts, reference) -> np.ndarray:
    """Speed of each shaft relative to ``reference`` [h] (a shaft's two disks turn alike)."""
    ratio = speed_ratios(model, reference)
    ends = {s.id: s.between[0] for s in model.shafts}
    return np.array([ratio[ends[h]] for h in shafts], float)


def mass_matrix(model, coordinates) -> np.ndarray:
    """The kinetic-energy matrix (kg m^2) over ``coordinates`` of a result: disk inertias on
    the diagonal; each rigid-blade rotor adds N J_psipsi on its hub and, per representation
    (eq. 41 / 46 / 47), J_xixi on each blade coordinate (N J_xixi collective and xi0 and
    xi_{N/2}, N/2 J_xixi the cyclic pairs) coupled to the hub by -J_xipsi (-N J_xipsi
    collective / xi0; the cyclic coordinates do not couple). Flexible-blade stations V are
    refused: their mass is the beam's, between the reported stations."""
    index = {c: i for i, c in enumerate(coordinates)}
    M = np.zeros((len(coordinates), len(coordinates)))
    for d in model.disks:
        if d.id in index:
            M[index[d.id], index[d.id]] = d.inertia
    for r in model.rotors:
        own = [c for c in coordinates if c.startswith(r.id + ".")]
        if not own:
            continue
        if any(".V" in c for c in own):
            raise RotortrainError(f"rotor '{r.id}': mass-normalised shapes need the blades' "
                                  "mass matrix, which the flexible-blade stations V do not "
                                  "carry; use the L-infinity normalisation (linf)")
        b, n, h = rigid_blade(r), r.blades, index[r.hub]
        M[h, h] += n * b.J_psipsi
        for c in own:
            name = c.split(".", 1)[1]
            i = index[c]
            if name.startswith("blade"):             # eq. 41: one blade
                weight, coupling = 1.0, 1.0
            elif name == "xi0":                       # eq. 47 / 46: the collective
                weight, coupling = float(n), float(n)
            elif n % 2 == 0 and name == f"xi{n // 2}":    # the differential coordinate
                weight, coupling = float(n), 0.0
            else:                                     # a cyclic pair xi_kc, xi_ks
                weight, coupling = n / 2.0, 0.0
            M[i, i] = weight * b.J_xixi
            M[h, i] = M[i, h] = -coupling * b.J_xipsi
    return M


def row_scales(shapes, how, model=None, coordinates=()) -> np.ndarray:
    """Factors [m] that normalise each row of ``shapes`` [m, n]: 'linf' (largest |entry| = 1
    and real positive, eq. 13: a sign or phase) or 'mass' (x^H M x = 1 kg m^2, M from
    ``mass_matrix``: positive, keeping the sign of the L-inf shape)."""
    x = np.asarray(shapes)
    if how == "linf":
        # the factor linf_normalise_rows applies (largest |entry| = 1, the first of the
        # tied largest entries real positive, eq. 13)
        from .results import linf_normalise_rows

        if not x.size:
            return np.ones(len(x))
        k = np.argmax(np.abs(x), axis=1)
        rows = np.arange(len(x))
        return linf_normalise_rows(x)[rows, k] / x[rows, k]
    if how == "mass":
        M = mass_matrix(model, coordinates)
        energy = np.einsum("mi,ij,mj->m", np.conj(x), M, x).real
        if np.any(energy <= 0.0):
            raise RotortrainError("a mode has no kinetic energy (x^T M x <= 0): it cannot be "
                                  "mass-normalised")
        return 1.0 / np.sqrt(energy)
    raise RotortrainError(f"normalise must be one of {', '.join(NORMALISATIONS)} "
                          f"(got {how!r})")


class ShapeMethods:
    """Mode-shape reading and export, mixed into ModalResult (arrays ``s``, ``shapes``,
    ``coordinates``, ``shaft_torques``, ``shafts``; mode i is printed as mode i + 1)."""

    referred_to = None           # the reference disk of referred shapes, else None
    normalisation = "linf"       # 'linf' (eq. 13) or 'mass'

    @property
    def labels(self) -> tuple:
        """The printed name of each row: ``labels[i]`` is 'mode {i + 1}' (the CLI's '#'),
        so ``result[1]`` / ``shapes[1]`` is 'mode 2' (rigid-body modes count;
        rotortrain.identify's ``Measured.mode`` counts elastic modes only)."""
        return tuple(f"mode {i + 1}" for i in range(len(self.s)))

    def _rescaled(self, shape_factor, torque_factor, row):
        out = copy.copy(self)
        out.shapes = self.shapes * shape_factor[None, :] * row[:, None]
        out.shaft_torques = self.shaft_torques * torque_factor[None, :] * row[:, None]
        out.shapes, out.shaft_torques = out.shapes + 0.0, out.shaft_torques + 0.0
        out._views = None
        return out

    def referred(self, model, disk, normalise="linf"):
        """A copy with every angle referred to ``disk`` (seed Table 4): angle / n and shaft
        torque x n, n the member's speed relative to ``disk``; rows then normalised by
        ``normalise`` ('linf': largest referred |angle| = 1; 'mass': x^T J_ref x = 1 with the
        referred inertias J n^2, the same modal mass as unreferred). Frequencies unchanged."""
        if normalise not in NORMALISATIONS:
            row_scales(self.shapes, normalise)          # the error naming the choices
        speeds = coordinate_speeds(model, self.coordinates, disk)
        step = self._rescaled(1.0 / speeds, shaft_speeds(model, self.shafts, disk),
                              np.ones(len(self.s)))
        step.referred_to = disk
        step = step.normalised(model, "linf")             # the sign convention of eq. 13
        return step if normalise == "linf" else step.normalised(model, normalise)

    def normalised(self, model, how="mass"):
        """A copy with each mode rescaled: 'mass' (x^H M x = 1, M the kinetic-energy matrix
        of ``mass_matrix``, referred when the shapes are: rad per sqrt(kg m^2)) or 'linf'."""
        M_coords = self.coordinates
        if how == "mass" and self.referred_to is not None:
            # the referred inertia J n^2 times the referred angle (x / n) squared: x^T M x
            speeds = coordinate_speeds(model, M_coords, self.referred_to)
            x = self.shapes * speeds[None, :]
        else:
            x = self.shapes
        row = row_scales(x, how, model, M_coords)
        out = self._rescaled(np.ones(len(M_coords)), np.ones(len(self.shafts)), row)
        if how == "linf":             # exactly as the solvers normalise (ties, |1| exact)
            from .results import linf_normalise_rows

            out.shapes = linf_normalise_rows(self.shapes)
        out.normalisation = how
        return out

    # -- export ---------------------------------------------------------------------------
    def _columns(self):
        """(header [k], rows [m][k]) of the table of ``to_csv`` / ``to_dataframe``."""
        head = ["mode", "frequency_hz", "omega_rad_s", "damping_ratio", "rigid_body"]
        head += [f"shape:{c}" for c in self.coordinates]
        head += [f"torque:{h}" for h in self.shafts]
        f, w, z = self.frequencies_hz, self.omega_rad_s, self.damping_ratios
        rows = []
        for i in range(len(self.s)):
            rows.append([i + 1, float(f[i]), float(w[i]), float(z[i]), bool(self.rigid_body[i])]
                        + self.shapes[i].tolist() + self.shaft_torques[i].tolist())
        return head, rows

    def to_csv(self, path=None) -> str:
        """The modes as CSV text (written to ``path`` too when given): one row per mode,
        'mode' its printed number (row i of the arrays is mode i + 1), frequency_hz,
        omega_rad_s, damping_ratio, rigid_body, then 'shape:COORDINATE' and 'torque:SHAFT'
        columns (complex entries as Python complex literals, e.g. (0.5-0.1j)); floats
        written with repr, so reading them back gives the arrays exactly. The directory of
        ``path`` is created if missing."""
        head, rows = self._columns()
        buf = io.StringIO()
        writer = csv.writer(buf, lineterminator="\n")
        writer.writerow(head)
        for row in rows:
            writer.writerow([repr(v) if isinstance(v, (float, complex)) else v for v in row])
        text = buf.getvalue()
        if path is not None:
            try:
                from pathlib import Path

                Path(path).parent.mkdir(parents=True, exist_ok=True)
                with open(path, "w", encoding="utf-8") as fh:
                    fh.write(text)
            except OSError as exc:
                raise RotortrainError(f"cannot write {path}: {exc.strerror or exc}") from None
        return text

    def to_dataframe(self):
        """The table of ``to_csv`` as a pandas DataFrame indexed by 'mode' (the printed,
        1-based number: ``df.loc[2]`` is ``result[1]``). pandas is not a dependency: without
        it, RotortrainError says how to install it."""
        try:
            import pandas
        except ImportError:
            raise RotortrainError("to_dataframe needs pandas, which rotortrain does not "
                                  "install: pip install pandas (or use to_csv())") from None
        head, rows = self._columns()
        return pandas.DataFrame(rows, columns=head).set_index("mode")



def shape_options(modes):
    """Add ``refer_to=None`` (a disk id: shapes referred to it, ``ShapeMethods.referred``)
    and ``normalise='linf'`` ('linf' or 'mass') to a back-end's ``modes`` function; the
    defaults return its result untouched."""
    import functools
    import inspect

    @functools.wraps(modes)
    def wrapper(model, *args, refer_to=None, normalise="linf", **kwargs):
        if normalise not in NORMALISATIONS:
            raise RotortrainError(f"normalise must be one of {', '.join(NORMALISATIONS)} "
                                  f"(got {normalise!r})")
        if normalise == "mass" and any(s.inertia > 0 for s in model.shafts):
            raise RotortrainError("normalise='mass' (--normalise mass) takes the disks' "
                                  "inertia only; a model with shafts with inertia has mass "
                                  "along them: use 'linf'")
        if refer_to is not None:
            speed_ratios(model, refer_to)             # a bad disk fails before the solve
        result = modes(model, *args, **kwargs)
        if refer_to is not None:
            return result.referred(model, refer_to, normalise)
        return result if normalise == "linf" else result.normalised(model, normalise)

    params = list(inspect.signature(modes).parameters.values())
    params += [inspect.Parameter("refer_to", inspect.Parameter.KEYWORD_ONLY, default=None),
               inspect.Parameter("normalise", inspect.Parameter.KEYWORD_ONLY, default="linf")]
    wrapper.__signature__ = inspect.signature(modes).replace(parameters=params)
    return wrapper
