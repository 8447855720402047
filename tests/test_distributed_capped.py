"""Damped shafts with inertia whose Kelvin-Voigt accumulation point s = -k/c falls inside the
listing (issue 16's remaining TMM gap (a)): the real roots of such a shaft accumulate at
s = -k/c, so the TMM certifies and lists only the roots with |s| < R below 0.95 k/c and says
so; a count or fmax beyond them is refused naming the shaft, the field and the limit.

Independent truth: the FEM's meshed shaft (``fem/distributed.py``), whose complex roots
converge to the TMM's at h^2 (Richardson from two meshes: h^4), and which has exactly as
many roots inside |s| < R as the TMM lists (none missed, none false).
"""
from __future__ import annotations

import numpy as np
import pytest

from rotortrain import fem, tmm
from rotortrain.cli import main
from rotortrain.common import RotortrainError, with_parameters
from rotortrain.models import load_bundled
from test_distributed_shafts import shaft_model, shaft_text

CLAMPED = dict(jb=0.7, grounded=True, damping=12.0)      # k/c = 833 1/s


def _inside(s, radius):
    """Entries of a listing with |s| < radius in the closed upper half-plane."""
    return s[(np.abs(s) < radius) & (s.imag >= 0)]


def test_capped_listing_certified_and_equal_to_fem():
    """Clamped shaft with a tip disk, c = 12 N m s/rad: the default listing (1 + 5 modes)
    would reach past k/c = 833 1/s; the TMM lists the 4 roots with |s| < R = 739 1/s, and the
    FEM (40 / 80 elements, Richardson) equals them to 2e-6 (measured 1.2e-6) with the same
    number of roots inside R."""
    model = shaft_model(**CLAMPED)
    a = tmm.modes(model)
    d = a.diagnostics
    w = d["winding_total"]
    assert d["certificate_ok"] and w["winding"] == w["expected"] == w["winding_doubled"]
    assert w["accumulation_point"] == pytest.approx(1e4 / 12.0) and w["shaft"] == "s"
    radius = w["radius"]
    assert radius < 0.95 * w["accumulation_point"] and np.all(np.abs(a.s) < radius)
    assert "the roots with |s| < 739.166 1/s only" in d["listed"] and "k/c = 833.333" in \
        d["listed"]
    assert len(a.s) == 4
    got = {}
    for n in (40, 80):
        b = fem.modes(model, shaft_elements=n, fmax=radius / (2 * np.pi))
        assert len(_inside(b.s, radius)) == len(a.s)
        got[n] = b.s[[int(np.argmin(np.abs(b.s - r))) for r in a.s]]
    rich = (4.0 * got[80] - got[40]) / 3.0
    assert np.max(np.abs(rich - a.s) / np.abs(a.s)) < 2e-6


@pytest.mark.parametrize("count", [None, 10])
def test_interconnect_damper_certified_and_equal_to_fem(count):
    """xv15_config1_interconnect with c = 5 N m s/rad on KCG1 (k/c = 6340 1/s): refused
    before (the total winding circle held the accumulation point); now 13 entries with
    |s| < 6007 1/s, among them KCG1's own damped modes (zeta 0.16, 0.32, 0.47: the clamped
    predictors), every one certified; the FEM (10 / 20 elements) has the same 13 roots
    inside R and its Richardson extrapolation meets the TMM to 3e-4 (measured 2.7e-4; the
    errors fall 16x per doubling, see the report). count 10: not capped (R = 4009 1/s, the
    next undamped root's midpoint) but every root inside R sought the same way: was refused
    (KCG1's modes at zeta 0.16, 0.32 missed by the modal predictor)."""
    model = with_parameters(load_bundled("xv15_config1_interconnect"), {"KCG1.damping": 5.0})
    a = tmm.modes(model, count=count)
    d = a.diagnostics
    assert d["certificate_ok"] and d["winding_total"]["shaft"] == "KCG1"
    assert d["winding_total"]["capped"] == (count is None) and ("listed" in d) == (
        count is None)
    radius = d["winding_total"]["radius"]
    assert len(a.s) == (13 if count is None else 10)
    zeta = -a.s.real / np.maximum(np.abs(a.s), 1e-300)
    assert np.sum(zeta > 0.1) == (3 if count is None else 2)
    got = {}
    for n in (10, 20):
        b = fem.modes(model, shaft_elements=n, fmax=radius / (2 * np.pi))
        # the rigid entry + one per conjugate pair (no real root inside R; s = 0 double)
        assert len(_inside(b.s, radius)) == (d["winding_total"]["expected"] - 2) // 2 + 1
        got[n] = b.s[[int(np.argmin(np.abs(b.s - r))) for r in a.s]]
    rich = (4.0 * got[20] - got[10]) / 3.0
    assert np.max(np.abs(rich - a.s) / np.maximum(np.abs(a.s), 1.0)) < 3e-4


def test_count_and_fmax_beyond_the_cap_refused(tmp_path, capsys):
    """A count or fmax asking for roots beyond R is refused naming shaft, field and the
    limit (exit 2); within it the capped listing answers."""
    model = shaft_model(**CLAMPED)
    with pytest.raises(RotortrainError, match=r"shaft 's': field 'damping': count 6 asks for "
                                              r"more than the 4 entries.*\|s\| < 739\.166"):
        tmm.modes(model, count=6)
    with pytest.raises(RotortrainError, match=r"shaft 's': field 'damping': fmax 200 Hz "
                                              r"reaches beyond.*f < 117\.642 Hz"):
        tmm.modes(model, fmax=200.0)
    assert len(tmm.modes(model, count=4).s) == 4
    np.testing.assert_allclose(tmm.modes(model, fmax=90.0).s, tmm.modes(model).s[:3],
                               rtol=1e-12)
    path = tmp_path / "m.toml"
    path.write_text(shaft_text(**CLAMPED))
    assert main(["modes", str(path), "--solver", "tmm", "--count", "6"]) == 2
    assert "shaft 's': field 'damping'" in capsys.readouterr().err
    assert main(["roots", str(path)]) == 0
    out = capsys.readouterr().out
    assert "listed: the roots with |s| < 739.166 1/s only" in out
    assert main(["modes", str(path), "--solver", "tmm"]) == 0
    assert "listed: the roots with |s| < 739.166" in capsys.readouterr().out


@pytest.mark.parametrize("rotor", ["mbc", "collective"])
def test_rotors_at_speed_with_interconnect_damper(rotor):
    """xv15_config1 with inertia on its interconnect shafts, c = 5 N m s/rad on KCG1 and lag
    dampers (c_xi 2000) at 565 rpm (was refused by its certificate): capped below KCG1's
    k/c, certified (the cyclic pairs too), the FEM (10 / 20 elements) has the same roots
    inside R and its Richardson extrapolation meets the TMM to 3e-4 (measured 2.7e-4)."""
    base = load_bundled("xv15_config1")
    params = {"KCG1.inertia": 0.07875, "KCG2.inertia": 0.07875, "KCG1.damping": 5.0}
    params.update({f"{r.id}.c_xi": 2000.0 for r in base.rotors})
    model = with_parameters(base, params)
    a = tmm.modes(model, rpm=565.0, rotor=rotor)
    d = a.diagnostics
    assert d["certificate_ok"] and d["winding_total"]["capped"] and "listed" in d
    assert len(a.s) == {"mbc": 19, "collective": 15}[rotor]
    radius = d["winding_total"]["radius"]
    got = {}
    for n in (10, 20):
        b = fem.modes(model, rpm=565.0, rotor=rotor, shaft_elements=n,
                      fmax=radius / (2 * np.pi))
        assert len(_inside(b.s, radius)) == len(a.s)
        got[n] = b.s[[int(np.argmin(np.abs(b.s - r))) for r in a.s]]
    rich = (4.0 * got[20] - got[10]) / 3.0
    assert np.max(np.abs(rich - a.s) / np.maximum(np.abs(a.s), 1.0)) < 3e-4


def test_free_model_with_hub_dampers_and_shafts_with_inertia():
    """xv15_config1_interconnect with hub dampers to ground (660 N m s/rad on H1 and H2, the
    one-engine-inoperative study's values): the free model's rigid rotation is a zero root
    plus a real root near -c / J. The rigid-rotation predictor had been built on a station
    vector that stopped at the first shaft with inertia (c = 0, a predictor at s = 0 and a
    traceback); now the listing is certified and the FEM (20 / 40 elements, Richardson) has
    the same roots to 1e-9 (measured 5.2e-13; 40 elements alone 3.6e-7)."""
    model = with_parameters(load_bundled("xv15_config1_interconnect"),
                            {"H1.damping": 660.0, "H2.damping": 660.0})
    a = tmm.modes(model, fmax=30.0)
    assert a.diagnostics["certificate_ok"]
    assert a.s[0] == 0 and a.s[1].imag == 0 and a.s[1].real < 0
    got = {}
    for n in (20, 40):
        b = fem.modes(model, shaft_elements=n, fmax=30.0)
        got[n] = b.s[[int(np.argmin(np.abs(b.s - r))) for r in a.s]]
    rich = (4.0 * got[40] - got[20]) / 3.0
    assert np.max(np.abs(rich - a.s) / np.maximum(np.abs(a.s), 1.0)) < 1e-9
