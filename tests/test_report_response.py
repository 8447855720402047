"""The report's figures of issue 15 (``rotortrain.report_response``, ``report_figures._campbell``
certified): each finding is computed from the data; here on coarser grids (a few seconds)
the findings' claims are checked against the back-ends' own numbers."""
import re

import numpy as np
import pytest

from rotortrain import report_response


def _number(pattern, text):
    m = re.search(pattern, text)
    assert m, (pattern, text)
    return float(m.group(1))


def test_forced_response_fem_equals_tmm_and_peaks_at_a_mode(tmp_path, monkeypatch):
    monkeypatch.setattr(report_response, "FREQUENCIES", np.linspace(0.5, 150.0, 300))
    text = report_response.forced_response(tmp_path / "r.png")
    assert (tmp_path / "r.png").stat().st_size > 10_000
    assert _number(r"agree to ([0-9.e+-]+) relative", text) <= 1e-9
    peak = _number(r"at ([0-9.]+) Hz \(the FEM natural frequency", text)
    mode = _number(r"natural frequency ([0-9.]+) Hz", text)
    step = 149.5 / 299
    assert abs(peak - mode) <= step and 6.8 < mode < 6.9     # xv15_config1's symmetric mode
    assert "FEM lines" in text and "TMM dashed" in text


def test_order_tracking_peaks_sit_at_the_critical_speeds(tmp_path, monkeypatch):
    monkeypatch.setattr(report_response, "ORDER_RPM", np.linspace(100.0, 600.0, 126))
    text = report_response.order_figure(tmp_path / "o.png")
    assert (tmp_path / "o.png").stat().st_size > 10_000
    assert _number(r"agreeing to ([0-9.e+-]+) relative", text) <= 1e-9
    assert _number(r"within ([0-9.e+-]+) rpm\)", text) <= 1e-6      # FEM vs TMM crossings
    assert _number(r"every peak within ([0-9.]+) grid steps", text) <= 1.0
    assert "TMM: the same" in text
    assert len(re.findall(r"rpm \(mode \d+\)", text)) == 3          # 3/rev: modes 3, 4, 5


def test_certified_campbell_finding_states_both_counts():
    from rotortrain.campbell import campbell
    from rotortrain.models import load_bundled
    from rotortrain.report_figures import _certified

    model, grid = load_bundled("xv15_config1"), np.linspace(0.0, 600.0, 25)
    res = campbell(model, grid, solver="fem", count=8, certify=True)
    other = campbell(model, grid, solver="tmm", count=8, certify=True)
    text = _certified(res, other)
    assert "FEM counted = listed below" in text and "at 25 of 25 speeds" in text
    assert text.count("at 25 of 25 speeds") == 2
    assert "modes 6/7 crossing at 475 rpm" in text
