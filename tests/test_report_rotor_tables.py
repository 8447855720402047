"""The reproduce report's statements on seed Tables 13 and 17 (rotortrain.xv15_report):
each checked against the published values or the models it is computed from."""
import numpy as np
import pytest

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



def test_table13_against_the_ref7_test_data():
    """Item 10: per-frequency ratios of Table 13's rigid-blade rows to its Ref. [7] test rows,
    recomputed here from the printed values: f2, f3 within 7.1 % (11.023 / 11.83 - 1 at
    458 rpm: -6.8 %; 11.029 / 11.87 - 1 at 565: -7.09 %), f1 3.67 / 1.035 = 3.546 and
    3.66 / 1.035 = 3.536 times below, f4 59.971 / 32.21 = 1.862 and 59.963 / 32.21 = 1.862
    above."""
    c = fem_comparison(TABLE_13)
    note, finding = xv15_report.ref7_comparison(c)
    assert ("f2 and f3 within 7.1 %; f1 a factor 3.54-3.55 below; f4 a factor 1.86 above"
            in finding)
    assert "'closely aligns' holds for f2 and f3 only" in finding
    assert "565 rpm: f1 -71.8 %, f2 -7.1 %, f3 -1.6 %, f4 +86.2 %" in note
    # our rows are fitted to the seed's: the same ratios to the fit residual (6.8e-5)
    assert "gives the same ratios to 6.8e-05 relative" in note
    rel = c.relative_differences("565 rpm: Rigid Blade (FEM, seed) vs test")
    assert rel == pytest.approx([v / r - 1 for v, r in zip((1.035, 11.029, 13.252, 59.971),
                                                           (3.67, 11.87, 13.47, 32.21))],
                                rel=1e-12)     # the same quotient, rounded differently


def test_flexible_columns_not_computed_and_the_table7_stand_in():
    """Item 11 (Table 17; Table 13 is built the same way): the note says why the flexible
    columns are missing; the stand-in rows are the Table 7 blade model's flexible FEM modes
    1-4; the seed's TMM-vs-FEM spread on f2 is 5.1393 / 6.871 - 1 = -25.2 % (565 rpm) and
    5.1685 / 6.871 - 1 = -24.8 % (458 rpm), from the printed values."""
    c = fem_comparison(TABLE_17)
    note, finding = xv15_report.flexible_stand_in(c)
    assert "not computed" in note and "seed Fig. 4" in note
    assert "-25.2 % at 565 rpm, -24.8 % at 458 rpm on f2" in finding
    rel = c.relative_differences("565 rpm: Flexible Blade (TMM, seed) vs FEM (seed)")
    assert rel[1] == pytest.approx(5.1393 / 6.871 - 1, rel=1e-12)
    row = c.extra["565 rpm: Table 7 blade, flexible (FEM, stand-in)"][0]
    # the same modes by the other FEM path (fem.flexible_frequencies: subspace iteration,
    # Kato-Temple bound 4.5e-13 relative in lambda; measured gap 1.3e-13)
    other = rotortrain.fem.flexible_frequencies(rotortrain.load("xv15_config1_table7"),
                                                [565.0], count=5, elements=16)[0, 1:]
    np.testing.assert_allclose(row, other, rtol=1e-11)
    # the stand-in's rotor is not the identified one: its f1 (0.5911 Hz; README) vs 1.069 Hz
    assert round(row[0], 3) == 0.591
    assert f"{row[0]:.3f} Hz vs 1.069 Hz ({100 * (row[0] / 1.069 - 1):+.1f} %)" in note
