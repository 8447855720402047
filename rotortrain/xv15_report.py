"""What the reproduction report says about seed Tables 13 and 17 (the drive trains with
rotors), each statement computed at run time from the published rows (rotortrain.published)
and from our models:

* ``role``: Table 13 is a fit (the rotor is identified from it; its difference is a fit
  residual), Table 17 a prediction (configuration 1 with that rotor);
* ``constrained_identification``: the hook for item 12 of issue #14 (a physically
  constrained identification), None until it is filled in.
"""
from __future__ import annotations

import rotortrain
from rotortrain.published import TABLE_13, TABLE_17


def _row(table, kind, rpm):
    """The label of the published row of ``kind`` (a substring) at ``rpm``."""
    labels = [k for k in table.rows if kind in k and table.speed(k) == rpm]
    if len(labels) != 1:
        raise KeyError(f"{table.table}: no single '{kind}' row at {rpm:g} rpm")
    return labels[0]


def _speeds(table):
    return sorted({table.speed(k) for k in table.rows}, reverse=True)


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


def constrained_identification():
    """Item 12 of issue #14 (a physically constrained identification of the Table 13 rotor):
    (text for the report, one-line finding for the index), or None while not implemented.
    A later merge fills this in; reproduce() writes it when it is not None."""
    return None


def annotate(c) -> list[str]:
    """Notes and extra rows for Tables 13 and 17 (in ``c``); the index sentences."""
    if c.published not in (TABLE_13, TABLE_17):
        return []
    return [role(c)]
