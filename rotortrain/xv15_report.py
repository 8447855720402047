"""What the reproduction report says about seed Tables 13 and 17 (the drive trains with
rotors), each statement computed at run time from the published rows (rotortrain.published)
and from our models:

* ``role``: Table 13 is a fit (the rotor is identified from it; its difference is a fit
  residual), Table 17 a prediction (configuration 1 with that rotor);
* ``ref7_comparison``: Table 13's rigid-blade rows (the seed's and ours) against the
  Ref. [7] test rows, per frequency;
* ``flexible_stand_in``: why the flexible-blade columns are not computed, and what the
  bundled Table 7 blade gives instead, beside the seed's own flexible TMM-vs-FEM spread.

The physically constrained (realisable) identification of the same rotor is
``rotortrain.xv15.realisable_report``.
"""
from __future__ import annotations

import rotortrain
from rotortrain.backends import BACKENDS, DEFAULT
from rotortrain.compare import elastic_values
from rotortrain.published import TABLE_13, TABLE_17

# A computed frequency "aligns" with a test value within 10 % (a judgement threshold for the
# wording of the finding, printed with it; the numbers themselves are always shown).
CLOSE = 0.10
# Stand-in models with three flexible Table 7 blades per hub (hingeless), and the mesh
# (Hermite elements per blade; report_figures.FLEXIBLE: about 1e-6 relative below 60 Hz).
STAND_IN = {"Table 13": "xv15_config2_table7", "Table 17": "xv15_config1_table7"}
ELEMENTS = 16


def _row(table, kind, rpm):
    """The label of the published row of ``kind`` (a substring) at ``rpm``."""
    labels = [k for k in table.rows if kind in k and table.speed(k) == rpm]
    if len(labels) != 1:
        raise KeyError(f"{table.table}: no single '{kind}' row at {rpm:g} rpm")
    return labels[0]


def _speeds(table):
    return sorted({table.speed(k) for k in table.rows}, reverse=True)


def _pct(x):
    return f"{100 * x:+.1f} %"


def _span(values, fmt):
    """'a' or 'a-b' for a list of numbers in ``fmt`` (equal after formatting: one)."""
    lo, hi = fmt.format(min(values)), fmt.format(max(values))
    return lo if lo == hi else f"{lo}-{hi}"


def role(c) -> str:
    """Item 9: fit or prediction, computed from the identification's own data and unknowns."""
    from rotortrain.common import get_parameter
    from rotortrain.xv15 import LAG_SPRING, ROTORS, blade_unknowns, table13_measurements

    unknowns = blade_unknowns()
    if c.published is TABLE_13:
        data = table13_measurements()
        fitted = {_row(TABLE_13, "Rigid Blade", m.rpm) for m in data}
        refs = {ref for _, ref in c.computed.values()}
        compared = "the fitted rows" if refs == fitted else "rows other than the fitted ones"
        return (f"A fit, not a prediction: the rotor's {len(unknowns)} unknowns "
                f"({', '.join(u.name for u in unknowns)}; k_xi = {LAG_SPRING:.5g} N m/rad "
                f"fixed) are identified from the table's {len(data)} rigid-blade FEM numbers "
                f"(rotortrain.xv15), and our rows are compared with {compared}: the "
                f"difference is a fit residual (how well {len(unknowns)} unknowns fit "
                f"{len(data)} numbers)")
    if c.published is TABLE_17:
        m1, m2 = rotortrain.load(TABLE_17.model), rotortrain.load(TABLE_13.model)
        keys = [k for u in unknowns for k in u.keys] + [f"{r}.k_xi" for r in ROTORS]
        same = all(get_parameter(m1, k) == get_parameter(m2, k) for k in keys)
        rotor = ("carries the rotor identified on configuration 2 (Table 13)" if same else
                 "does NOT carry the same rotor as the Table 13 model")
        return (f"A prediction: configuration 1 ({TABLE_17.model}) {rotor}; no Table 17 "
                f"number enters the model")
    return ""


def ref7_comparison(c) -> tuple[str, str]:
    """Item 10 (Table 13): the seed's rigid-blade rows and our FEM (MCS) rows against the
    Ref. [7] test rows, per frequency; adds those rows to ``c``. Returns (note, finding)."""
    t = c.published
    cols = list(t.columns)
    seed, ours = {}, {}
    for rpm in _speeds(t):
        test = _row(t, "Ref. [7]", rpm)
        rigid = _row(t, "Rigid Blade", rpm)
        mine = f"{rpm:g} rpm: FEM (MCS)"
        c.add_extra(f"{rigid} vs test", t.rows[rigid], test)
        c.add_extra(f"{mine} vs test", c.computed[mine][0], test)
        seed[rpm] = [v / r for v, r in zip(t.rows[rigid], t.rows[test])]
        ours[rpm] = [v / r for v, r in zip(c.computed[mine][0], t.rows[test])]
    per_col = {col: [seed[rpm][i] for rpm in seed] for i, col in enumerate(cols)}
    close = [col for col, q in per_col.items() if all(abs(x - 1) <= CLOSE for x in q)]
    far = [col for col in cols if col not in close]
    worst_close = max(abs(x - 1) for col in close for x in per_col[col]) if close else None
    gap = max(abs(a / b - 1) for rpm in seed for a, b in zip(ours[rpm], seed[rpm]))
    parts = []
    if close:
        parts.append(f"{' and '.join(close)} within {100 * worst_close:.1f} %")
    for col in far:
        q = per_col[col]
        if all(x < 1 for x in q):
            parts.append(f"{col} a factor {_span([1 / x for x in q], '{:.2f}')} below")
        elif all(x > 1 for x in q):
            parts.append(f"{col} a factor {_span(q, '{:.2f}')} above")
        else:
            parts.append(f"{col} {_span([x - 1 for x in q], '{:+.0%}')}")
    verdict = (f"the seed's 'closely aligns' holds for {' and '.join(close) or 'no column'} "
               f"only" if far else "the seed's 'closely aligns' holds for every column")
    finding = (f"Against the Ref. [7] test data the seed's rigid blade is "
               f"{'; '.join(parts)} (at {' and '.join(f'{r:g}' for r in seed)} rpm): "
               f"{verdict} ('aligns' read as within {CLOSE:.0%})")
    rows = "; ".join(f"{rpm:g} rpm: " + ", ".join(f"{col} {_pct(x - 1)}"
                                                   for col, x in zip(cols, seed[rpm]))
                     for rpm in seed)
    note = (f"Rigid blade (FEM, seed) against Ref. [7] (test), relative: {rows}. {finding}. "
            f"Ours (FEM (MCS), fitted to the seed's rigid-blade rows) gives the same ratios to "
            f"{gap:.1e} relative, so the comparison with the test is the seed's, unchanged.")
    return note, finding


def _stand_in_rows(c):
    """FEM flexible-blade rows of the stand-in model at each speed of the table (by elastic
    mode number, as the table's columns). Adds them to ``c``; returns {rpm: values}."""
    t = c.published
    model = rotortrain.load(STAND_IN[t.table])
    count = max(t.mode_indices()) + 1             # + the rigid-body mode
    out = {}
    for rpm in _speeds(t):
        res = BACKENDS[DEFAULT].modes(model, rpm=rpm, count=count, blades="flexible",
                                      elements=ELEMENTS)
        out[rpm] = elastic_values(res, t)
        c.add_extra(f"{rpm:g} rpm: Table 7 blade, flexible (FEM, stand-in)", out[rpm],
                    _row(t, "Flexible Blade (FEM", rpm))
    return out


def _seed_tmm_fem_spread():
    """The seed's own flexible TMM vs FEM in Table 17: {rpm: [(TMM - FEM) / FEM per column]}."""
    t = TABLE_17
    out = {}
    for rpm in _speeds(t):
        tmm, fem = t.rows[_row(t, "Flexible Blade (TMM", rpm)], t.rows[_row(t, "Flexible Blade (FEM", rpm)]
        out[rpm] = [None if f is None else a / f - 1 for a, f in zip(tmm, fem)]
    return out


def flexible_stand_in(c) -> tuple[str, str]:
    """Item 11: the flexible-blade columns are not computed (the XV-15 blade data are
    missing); what the Table 7 blade gives instead. Adds rows to ``c``; (note, finding)."""
    t = c.published
    cols = list(t.columns)
    mine = _stand_in_rows(c)
    spread = _seed_tmm_fem_spread()
    if t is TABLE_17:
        for rpm in _speeds(t):
            c.add_extra(f"{rpm:g} rpm: Flexible Blade (TMM, seed) vs FEM (seed)",
                        t.rows[_row(t, "Flexible Blade (TMM", rpm)],
                        _row(t, "Flexible Blade (FEM", rpm))
    i_big = max(range(len(cols)), key=lambda i: max(abs(s[i] or 0) for s in spread.values()))
    spread_text = (f"the seed's own flexible TMM and FEM differ by "
                   + ", ".join(f"{_pct(s[i_big])} at {rpm:g} rpm" for rpm, s in spread.items())
                   + f" on {cols[i_big]} (Table 17: "
                   + ", ".join(f"{TABLE_17.rows[_row(TABLE_17, 'Flexible Blade (TMM', r)][i_big]:g}"
                               f" vs {TABLE_17.rows[_row(TABLE_17, 'Flexible Blade (FEM', r)][i_big]:g} Hz"
                               for r in spread) + ")")
    f1 = {rpm: (v[0], t.rows[_row(t, "Rigid Blade", rpm)][0]) for rpm, v in mine.items()}
    f1_text = "; ".join(f"{a:.3f} Hz vs {b:.3f} Hz ({_pct(a / b - 1)}) at {rpm:g} rpm"
                        for rpm, (a, b) in f1.items())
    rest = "; ".join(
        f"{rpm:g} rpm: " + ", ".join(
            f"{col} {v:.3f} Hz ({_pct(v / r - 1)})" for col, v, r in
            zip(cols, vals, t.rows[_row(t, "Flexible Blade (FEM", rpm)]) if r is not None)
        for rpm, vals in mine.items())
    model = STAND_IN[t.table]
    note = (f"The flexible-blade columns are not computed: they need the XV-15 blade's "
            f"sectional data (seed Fig. 4), which are not in the seed's text. The bundled "
            f"Table 7 blade stands in ({model}: three hingeless Table 7 blades per hub, "
            f"FEM with {ELEMENTS} elements per blade, columns by elastic mode number "
            f"{', '.join(map(str, t.mode_indices()))} like the rigid-blade rows; with flexible "
            f"blades the mode order need not match the seed's). Its f1 against the seed's "
            f"rigid-blade f1: {f1_text}; against the seed's flexible FEM row: {rest}. "
            f"For scale, {spread_text}.")
    rpm = _speeds(t)[0]
    a, b = f1[rpm]
    flex = t.rows[_row(t, "Flexible Blade (FEM", rpm)]
    j = next(i for i, r in enumerate(flex) if r is not None)     # first flexible column
    finding = (f"Flexible-blade columns not computed (the XV-15 blade data, seed Fig. 4, are "
               f"missing); at {rpm:g} rpm the Table 7 blade gives f1 {a:.3f} Hz vs the seed's "
               f"rigid-blade {b:.3f} Hz ({_pct(a / b - 1)}) and {cols[j]} {mine[rpm][j]:.3f} "
               f"Hz vs the seed's flexible FEM {flex[j]:g} Hz ({_pct(mine[rpm][j] / flex[j] - 1)}),"
               f" while {spread_text}")
    return note, finding



def annotate(c) -> list[str]:
    """Notes and extra rows for Tables 13 and 17 (in ``c``); the index sentences."""
    if c.published not in (TABLE_13, TABLE_17):
        return []
    sentences = [role(c)]
    if c.published is TABLE_13:
        note, finding = ref7_comparison(c)
        c.notes.append(note)
        sentences.append(finding)
    note, finding = flexible_stand_in(c)
    c.notes.append(note)
    sentences.append(finding)
    return sentences
