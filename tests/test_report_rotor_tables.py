"""The reproduce report's statements on seed Tables 13 and 17 (rotortrain.xv15_report):
each checked against the published values or the models it is computed from."""
import rotortrain
from rotortrain.compare import TableComparison, elastic_values
from rotortrain.published import TABLE_13, TABLE_17
from rotortrain import xv15_report


def fem_comparison(table):
    """The table's FEM (MCS) rows only (the report adds FEM RCS and TMM too)."""
    c = TableComparison(published=table)
    model = rotortrain.load(table.model)
    for rpm in (565.0, 458.0):
        ref = xv15_report._row(table, "Rigid Blade", rpm)
        c.add(f"{rpm:g} rpm: FEM (MCS)", elastic_values(rotortrain.fem.modes(model, rpm=rpm),
                                                        table), ref)
    return c


def test_table13_is_a_fit_and_table17_a_prediction():
    """Item 9 of issue #14: the counts come from rotortrain.xv15 (4 unknowns, the 2 x 4
    rigid-blade numbers of Table 13), and Table 17's model carries the same rotor."""
    fit = xv15_report.role(fem_comparison(TABLE_13))
    assert fit.startswith("A fit, not a prediction")
    assert "4 unknowns fit 8 numbers" in fit and "compared with the fitted rows" in fit
    prediction = xv15_report.role(fem_comparison(TABLE_17))
    assert prediction.startswith("A prediction")
    assert "carries the rotor identified on configuration 2" in prediction

