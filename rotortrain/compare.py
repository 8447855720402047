"""The comparison layer: run the back-ends on one model, side by side with the seed."""
from __future__ import annotations

import csv
import io
from dataclasses import dataclass, field

import numpy as np

import rotortrain
from rotortrain.backends import BACKENDS, DEFAULT
from rotortrain.common import RotortrainError, replace_element, with_parameters
from rotortrain.published import PublishedTable


def solvers():
    """(label, function(model, rpm) -> ModalResult) for every back-end path: each
    back-end's formulations (``rotortrain.backends``: FEM (MCS), FEM (RCS), TMM)."""
    def solve(backend, options):
        return lambda m, rpm: backend.modes(m, rpm=rpm, **options)

    return [(f"{b.label} ({name})" if name else b.label, solve(b, options))
            for b in BACKENDS.values() for name, options in b.formulations.items()]


def elastic_values(result, table: PublishedTable) -> list[float]:
    """The table's columns from a result: its elastic mode indices, in the table's unit
    (Hz: damped frequency; rad/s: |s|)."""
    elastic = ~np.asarray(result.rigid_body, bool)
    vals = (result.frequencies_hz if table.unit == "Hz" else result.omega_rad_s)[elastic]
    vals = vals.tolist()
    return [vals[i - 1] if i <= len(vals) else None for i in table.mode_indices()]


@dataclass
class TableComparison:
    """Published rows and computed rows; each computed row is compared with one published row."""

    published: PublishedTable
    computed: dict[str, tuple[list[float], str]] = field(default_factory=dict)
    notes: list[str] = field(default_factory=list)
    # rows shown with their relative difference but not summarised (not a back-end on the
    # table's model: a published row against another, or a stand-in model)
    extra: dict[str, tuple[list[float], str]] = field(default_factory=dict)
    findings: list[str] = field(default_factory=list)   # sentences for the report's index

    def add(self, label, values, reference):
        self.computed[label] = (list(values), reference)

    def add_extra(self, label, values, reference):
        self.extra[label] = (list(values), reference)

    def relative_differences(self, label):
        """(v - r) / r per column of a computed or extra row against its reference row."""
        vals, ref_label = {**self.computed, **self.extra}[label]
        return [(v - r) / r if (v is not None and r) else None
                for v, r in zip(vals, self.published.rows[ref_label])]

    def header(self):
        return ["row"] + list(self.published.columns)

    def table_rows(self):
        """(label, values, is_relative_difference) rows in display order."""
        rows = [(label, list(vals), False) for label, vals in self.published.rows.items()]
        for label, (vals, ref_label) in {**self.computed, **self.extra}.items():
            rows.append((label, vals, False))
            rows.append((f"  rel. diff vs {ref_label}", self.relative_differences(label), True))
        return rows

    def _pairs(self, label):
        vals, ref_label = self.computed[label]
        ref = self.published.rows[ref_label]
        if len(vals) != len(ref) or any(v is None for v, r in zip(vals, ref) if r is not None):
            raise RotortrainError(f"{label}: the computed row has fewer modes than "
                                  f"{self.published.table} lists")
        return [(v, r) for v, r in zip(vals, ref) if r is not None]

    def max_abs_diff(self, label):
        return max(abs(v - r) for v, r in self._pairs(label))

    def max_rel_diff(self, label):
        return max(abs(v - r) / abs(r) for v, r in self._pairs(label))

    def summary(self) -> list[str]:
        """One line per computed row: largest absolute and relative difference."""
        return [f"{label}: largest difference vs {self.computed[label][1]} "
                f"{self.max_abs_diff(label):.4g} {self.published.unit} "
                f"({self.max_rel_diff(label):.2e} relative)" for label in self.computed]

    def to_text(self) -> str:
        p = self.published
        out = [f"{p.table}: {p.caption}; model {p.model}; unit {p.unit}"]
        width = max(34, 2 + max(len(r[0]) for r in self.table_rows()))
        out.append(self.header()[0].ljust(width)
                   + "".join(h.rjust(12) for h in self.header()[1:]))
        for label, vals, rel in self.table_rows():
            out.append(label.ljust(width) + "".join(_fmt(v, rel).rjust(12) for v in vals))
        out.append(f"agreement the printed digits allow: {p.tolerance}")
        out.extend(self.summary())
        out.extend(f"note: {n}" for n in [p.note] + self.notes if n)
        return "\n".join(out)

    def to_markdown(self) -> str:
        p = self.published
        out = [f"### {p.table}: {p.caption}", "", f"Model `{p.model}`, unit {p.unit}.", "",
               "| " + " | ".join(self.header()) + " |",
               "|" + "---|" * len(self.header())]
        for label, vals, rel in self.table_rows():
            out.append("| " + " | ".join([label.strip()] + [_fmt(v, rel) for v in vals]) + " |")
        out += ["", f"Agreement the printed digits allow: {p.tolerance}.", ""]
        out += [f"- {line}" for line in self.summary()]
        out += [f"- {n}" for n in [p.note] + self.notes if n]
        return "\n".join(out) + "\n"

    def to_csv(self) -> str:
        buf = io.StringIO()
        w = csv.writer(buf)
        w.writerow(["kind"] + self.header())
        for label, vals, rel in self.table_rows():
            w.writerow(["rel_diff" if rel else "value", label.strip()]
                       + ["" if v is None else repr(float(v)) for v in vals])
        return buf.getvalue()


def _fmt(v, rel):
    if v is None:
        return "-"
    return f"{v:+.2e}" if rel else f"{v:.4f}"


def _reference_rows(table):
    """The first published row at each speed: what computed rows are compared with."""
    refs = {}
    for label in table.rows:
        refs.setdefault(table.speed(label), label)
    return refs


def compare(table: PublishedTable, variants=None) -> TableComparison:
    """Every back-end on the table's bundled model, at each speed of the table.

    variants: extra (label, model) pairs solved by the default back-end (FEM, MCS), e.g. a
    printed parameter value.
    """
    model = rotortrain.load(table.model)
    cmp = TableComparison(published=table)
    refs = _reference_rows(table)
    for label, solve in solvers():
        for rpm, ref in refs.items():
            row = label if table.rpm is None else f"{rpm:g} rpm: {label}"
            try:
                cmp.add(row, elastic_values(solve(model, rpm), table), ref)
            except RotortrainError as exc:
                cmp.notes.append(f"{label} not shown: {exc}")
                break
    for label, variant in variants or ():
        for rpm, ref in refs.items():
            row = label if table.rpm is None else f"{rpm:g} rpm: {label}"
            model_at = variant(rpm) if callable(variant) else variant
            cmp.add(row, elastic_values(BACKENDS[DEFAULT].modes(model_at, rpm=rpm), table), ref)
    return cmp


def table_variants(table: PublishedTable):
    """Documented alternatives that show why a table does or does not reproduce."""
    if table.model == "wang_xia_2022":
        model = rotortrain.load(table.model)
        return [("FEM (MCS), printed n2 = 51/11", replace_element(model, "g2", teeth=(51, 11)))]
    if table.model == "leadlag_validation":
        model = rotortrain.load(table.model)
        return [("FEM, k_xi = 1.50978e6 (fits 0 rpm)",
                 with_parameters(model, {"r1.k_xi": 1.50978e6})),
                ("FEM, k_xi = J_xixi w_c(Omega)^2, no e_r Omega^2 S_xi",
                 lambda rpm: rotating_cantilever_spring(model, rpm))]
    return []


def rotating_cantilever_spring(model, rpm):
    """Table 8 variant: each rotor's root spring k_xi = J_xixi w_c(Omega)^2, with w_c the first
    lag frequency of its blade clamped at the root and rotating (fem.beam), and the e_r
    Omega^2 S_xi term of eq. 50 dropped (it is already inside w_c(Omega))."""
    from rotortrain.common.blade import rigid_blade, rpm_to_rad_s
    from rotortrain.fem.beam import blade_lag_frequencies

    for r in model.rotors:
        blade = rigid_blade(r)
        w_c = blade_lag_frequencies(r, rpm_to_rad_s(rpm), root="hingeless", count=1)[0]
        model = replace_element(model, r.id, segments=(), rigid_blade=blade, root_radius=0.0,
                                lag_spring=blade.J_xixi * w_c ** 2)
    return model
