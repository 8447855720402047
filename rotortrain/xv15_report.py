"""What the reproduction report says about seed Tables 13 and 17 (the drive trains with
rotors), each statement computed at run time from the published rows (rotortrain.published)
and from our models:

* ``role``: Table 13 is a fit (the rotor is identified from it; its difference is a fit
  residual), Table 17 a prediction (configuration 1 with that rotor);
* ``ref7_comparison``: Table 13's rigid-blade rows (the seed's and ours) against the
  Ref. [7] test rows, per frequency;
* ``constrained_identification``: the hook for item 12 of issue #14 (a physically
  constrained identification), None until it is filled in.
"""
from __future__ import annotations

import rotortrain
from rotortrain.published import TABLE_13, TABLE_17

# A computed frequency "aligns" with a test value within 10 % (a judgement threshold for the
# wording of the finding, printed with it; the numbers themselves are always shown).
CLOSE = 0.10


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


def constrained_identification():
    """Item 12 of issue #14 (a physically constrained identification of the Table 13 rotor):
    (text for the report, one-line finding for the index), or None while not implemented.
    A later merge fills this in; reproduce() writes it when it is not None."""
    return None


def annotate(c) -> list[str]:
    """Notes and extra rows for Tables 13 and 17 (in ``c``); the index sentences."""
    if c.published not in (TABLE_13, TABLE_17):
        return []
    sentences = [role(c)]
    if c.published is TABLE_13:
        note, finding = ref7_comparison(c)
        c.notes.append(note)
        sentences.append(finding)
    return sentences
