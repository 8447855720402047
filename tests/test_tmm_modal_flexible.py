"""TMM modal damping with flexible blades (issue 15 item 1, ``tmm/response_flexible.py``):
the real modes of ``tmm.modes(blades='flexible')`` up to MODAL_CUTOFF x the top frequency,
the rest by the exact static residual. Independent truth: the TMM's and the FEM's direct
solves (zeta = 0) and the FEM's own modal superposition (zeta > 0)."""
import importlib

import numpy as np
import pytest

import rotortrain
from rotortrain import fem, tmm
from rotortrain.common import RotortrainError, with_parameters

F = np.linspace(0.5, 30.0, 9)


def rel(a, b):
    return float(np.max(np.abs(a - b)) / np.max(np.abs(b)))


def _setup(name):
    model = rotortrain.load(name)
    measure = [d.id for d in model.disks] + [s.id for s in model.shafts]
    return model, model.rotors[0].id, measure


def test_zeta0_converges_to_the_direct_solve_as_the_cutoff_rises(monkeypatch):
    """xv15_config1_table7 (free, flexible blades), 0 rpm: zeta = 0 with the cut-off at 5,
    10 (the default) and 20 x the top frequency gives the direct solve to 2.1e-5, 2.9e-6 and
    2.1e-7 of each probe's peak (measured, at the hub H1 and its shaft): the static
    residual's error falls by 4 or more per doubling of the cut-off."""
    model, r, me = _setup("xv15_config1_table7")
    tr = importlib.import_module("rotortrain.tmm.response")
    direct = tmm.response(model, {f"{r}.lag": 1.0}, me, F, blades="flexible").values
    errors = []
    for cutoff in (5.0, 10.0, 20.0):
        monkeypatch.setattr(tr, "MODAL_CUTOFF", cutoff)
        m = tmm.response(model, {f"{r}.lag": 1.0}, me, F, blades="flexible", modal_damping=0.0)
        assert m.diagnostics["modal_damping"]["modal_cutoff_hz"] == pytest.approx(30.0 * cutoff)
        errors.append(float(np.max(np.abs(m.values - direct) / np.max(np.abs(direct), axis=0))))
    assert errors[1] < errors[0] / 4.0 and errors[2] < errors[1] / 4.0
    assert errors[1] < 5e-6


@pytest.mark.parametrize("rpm", [0.0, 565.0])
def test_zeta0_is_the_fem_direct_solve_to_the_cutoff_accuracy(rpm):
    """xv15_config2_table7 (two flexible rotors, repeated pairs): zeta = 0 against the FEM's
    direct solve: 2.4e-6 of the peak (measured; the cut-off's static residual)."""
    model, r, me = _setup("xv15_config2_table7")
    ex = {f"{r}.lag": 1.0}
    m = tmm.response(model, ex, me, F, rpm=rpm, blades="flexible", modal_damping=0.0)
    d = fem.response(model, ex, me, F, rpm=rpm, blades="flexible")
    assert rel(m.values, d.values) < 5e-6


@pytest.mark.parametrize("name,rpm,rotor", [
    ("leadlag_validation", 0.0, "collective"), ("leadlag_validation", 565.0, "collective"),
    ("leadlag_validation", 0.0, "blades"), ("xv15_config2_table7", 565.0, "blades")])
def test_fem_equals_tmm_with_modal_damping(name, rpm, rotor):
    """zeta = 0.02, a lag couple on every blade and one blade's couple with a disk torque:
    FEM = TMM to 1e-6 (measured 8.2e-8 at worst on leadlag_validation, 1.6e-8 on the free
    xv15_config2_table7, whose FEM modes needed the shifted pencil: fem/response.py)."""
    model, r, me = _setup(name)
    disk = model.disks[0].id
    for ex in ({f"{r}.lag": 1.0}, {f"{r}.blade2": 1e3, disk: 50.0}):
        kw = dict(rpm=rpm, rotor=rotor, blades="flexible", modal_damping=0.02)
        a = tmm.response(model, ex, me, F, **kw)
        b = fem.response(model, ex, me, F, **kw)
        assert rel(a.values, b.values) < 1e-6, ex


def test_element_dampers_with_flexible_blades_are_refused():
    model, r, me = _setup("leadlag_validation")
    damped = with_parameters(model, {f"{model.shafts[0].id}.damping": 1.0})
    with pytest.raises(RotortrainError, match="element dampers"):
        tmm.response(damped, {f"{r}.lag": 1.0}, me, F, blades="flexible", modal_damping=0.02)
