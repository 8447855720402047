"""Seed Tables 6, 12 and 16 at the agreement their printed digits allow."""
import numpy as np
import pytest

import rotortrain
from rotortrain.common import replace_element
from rotortrain.published import TABLE_6, TABLE_12, TABLE_16


def elastic(result, unit):
    return np.array([m.frequency_hz if unit == "Hz" else m.omega_rad_s
                     for m in result.modes if not m.rigid_body])


@pytest.mark.parametrize("method", ["mcs", "rcs"])
def test_table6_wang_xia(method):
    """Table 6 'Present' to 1e-5 relative (inputs are rounded; see the model provenance)."""
    model = rotortrain.load("wang_xia_2022")
    omega = elastic(rotortrain.fem.modes(model, method=method), "rad/s")
    published = np.array(TABLE_6.rows["Present (seed)"])
    assert len(omega) == 6  # 7 dof: one rigid + six elastic, five tabulated
    np.testing.assert_allclose(omega[:5], published, rtol=1e-5)


def test_table6_printed_ratio_does_not_reproduce():
    """With the printed n2 = 51/11 the reconstructed tree misses Table 6 by 2.5 % on Omega_3."""
    model = replace_element(rotortrain.load("wang_xia_2022"), "g2", teeth=(51, 11))
    assert model.gears[1].ratio == 51 / 11
    omega = elastic(rotortrain.fem.modes(model), "rad/s")[:5]
    rel = np.abs(omega / np.array(TABLE_6.rows["Present (seed)"]) - 1)
    assert rel.max() > 0.02
    assert rel[2] == pytest.approx(0.0253, abs=5e-4)


@pytest.mark.parametrize("table", [TABLE_12, TABLE_16], ids=["table12", "table16"])
@pytest.mark.parametrize("method", ["mcs", "rcs"])
def test_tables_12_16_printed_digits(table, method):
    """Two printed decimals: every frequency within 0.005 Hz."""
    result = rotortrain.fem.modes(rotortrain.load(table.model), method=method)
    f = elastic(result, "Hz")[: len(table.columns)]
    published = np.array(table.rows["FEM (seed)"])
    assert np.all(np.abs(f - published) <= 0.005 + 1e-12), f - published


def test_reproduce_report_lists_every_table(tmp_path):
    from rotortrain.reproduce import reproduce

    text = reproduce(out=tmp_path, figures=False)
    for t in ("Table 6", "Table 8", "Table 12", "Table 13", "Table 16", "Table 17",
              "printed n2 = 51/11"):
        assert t in text
    for f in ("index.md", "table6.md", "table6.csv", "table9.md", "table9.csv", "table12.csv", "table13.md",
              "table16.md", "table17.csv", "identification.txt", "realisable.txt"):
        assert (tmp_path / f).is_file()
    index = (tmp_path / "index.md").read_text()
    positions = [index.index(f"[Table {n}]") for n in (6, 8, 9, 12, 13, 16, 17)]
    assert positions == sorted(positions)              # the seed's order
    page = (tmp_path / "index.html").read_text()       # the same items, self-contained
    assert [page.index(f"<h2>Table {n}</h2>") for n in (6, 8, 9, 12, 13, 16, 17)] == sorted(
        page.index(f"<h2>Table {n}</h2>") for n in (6, 8, 9, 12, 13, 16, 17))
    for line in (tmp_path / "table6.md").read_text().splitlines():
        if line.startswith("| ") and "---" not in line:     # every cell of Table 6 inlined
            cells = [c.strip().replace("&", "&amp;") for c in line.strip("|").split("|")]
            tag = "th" if cells[0] == "row" else "td"
            assert "".join(f"<{tag}>{c}</{tag}>" for c in cells) in page, cells
