"""Shafts with inertia with flexible blades (issue 16): the TMM's flexible-blade tree with the
exact field transfer of a shaft with inertia (count with its Wittrick-Williams J0, shapes from
its dynamic stiffness, first-end torques) against the FEM converged in both meshes, the
massless limit, and the refusals of what the TMM does not take.

FEM truth: Hermite blade elements converge as h^4 (tests/test_fem_beam.py), lumped-mass shaft
elements as h^2 (tests/test_distributed_shafts.py); the errors add (separable leading terms),
so from f(nb, ns), f(2 nb, ns), f(nb, 2 ns):
f* = f(2 nb, ns) - (f(nb, ns) - f(2 nb, ns)) / 15 - (4 / 3) (f(nb, ns) - f(nb, 2 ns)).
"""
from __future__ import annotations

import numpy as np
import pytest

import rotortrain
from rotortrain import fem, tmm
from rotortrain.common import RotortrainError, with_parameters

JS = 0.07875      # kg m^2: the interconnect shafts of the bundled xv15_config1_interconnect
COUNT = 10


def _model(scale=1.0, name="xv15_config1_table7"):
    return with_parameters(rotortrain.load(name),
                           {"KCG1.inertia": JS * scale, "KCG2.inertia": JS * scale})


def _fem_converged(model, rpm, nb=32, ns=50):
    f = {(b, s): fem.modes(model, rpm=rpm, count=COUNT, blades="flexible", elements=b,
                           shaft_elements=s).frequencies_hz
         for b, s in ((nb, ns), (2 * nb, ns), (nb, 2 * ns))}
    base = f[(nb, ns)]
    return f[(2 * nb, ns)] - (base - f[(2 * nb, ns)]) / 15.0 - 4.0 / 3.0 * (base - f[(nb, 2 * ns)])


@pytest.mark.parametrize("rpm", [0.0, 458.0])
def test_tmm_flexible_equals_fem_converged_in_both_meshes(rpm):
    """xv15_config1_table7 (two flexible rotors, collective) with inertia on its interconnect
    shafts at 0 and 458 rpm: the first 10 modes (the shafts' own modes near 82 Hz and the
    interconnect mode at 129 Hz among them) equal the doubly extrapolated FEM to 1e-7
    (measured: 1.7e-8 worst at 0 and 458 rpm; the unextrapolated (32, 50) mesh is 5.6e-6
    off)."""
    model = _model()
    res = tmm.modes(model, rpm=rpm, blades="flexible", count=COUNT)
    assert res.diagnostics["certificate_ok"]
    f = res.frequencies_hz
    truth = _fem_converged(model, rpm)
    assert f[0] == 0.0 and truth[0] < 1e-6
    np.testing.assert_allclose(f[1:], truth[1:], rtol=1e-7)
    # the shafts with inertia move the modes (not a massless answer): the shafts' own pair
    massless = tmm.modes(_model(0.0), rpm=rpm, blades="flexible", count=COUNT)
    assert np.max(np.abs(f[1:8] / massless.frequencies_hz[1:8] - 1.0)) > 1e-3


def test_tmm_flexible_shapes_and_torques_equal_fem():
    """Shapes at the disks and the first-end torque of each shaft with inertia: TMM = FEM
    (32 blade elements, 200 shaft elements) to its mesh error: 1e-5 of the largest entry
    (measured 1.2e-6 shapes, 7.5e-7 torques)."""
    model = _model()
    a = tmm.modes(model, rpm=0.0, blades="flexible", count=6)
    b = fem.modes(model, rpm=0.0, blades="flexible", count=6, elements=32, shaft_elements=200)
    disks = list(model.disk_ids)
    ia = [a.coordinates.index(d) for d in disks]
    ib = [b.coordinates.index(d) for d in disks]
    for r in range(1, 6):            # the elastic modes (0: the rigid rotation)
        x, y = a.shapes[r, ia], b.shapes[r, ib]
        sign = np.sign(x @ y)
        np.testing.assert_allclose(x, sign * y, atol=1e-5 * np.max(np.abs(x)))
        ta, tb = a.shaft_torques[r], b.shaft_torques[r]
        scale = a.shapes[r, ia] @ a.shapes[r, ia] / (b.shapes[r, ib] @ a.shapes[r, ia])
        np.testing.assert_allclose(ta, scale * tb, atol=1e-5 * np.max(np.abs(ta)))


@pytest.mark.parametrize("rpm", [0.0, 458.0])
def test_massless_limit_reproduces_the_flexible_results(rpm):
    """inertia -> 0 (J x 1e-9): frequencies and torques of the massless flexible-blade TMM to
    1e-10 (measured 4e-11, the first-order shift of J x 1e-9)."""
    a = tmm.modes(_model(1e-9), rpm=rpm, blades="flexible", count=COUNT)
    b = tmm.modes(rotortrain.load("xv15_config1_table7"), rpm=rpm, blades="flexible",
                  count=COUNT)
    np.testing.assert_allclose(a.frequencies_hz[1:], b.frequencies_hz[1:], rtol=1e-10)
    scale = np.max(np.abs(b.shaft_torques))
    np.testing.assert_allclose(a.shaft_torques, b.shaft_torques, atol=1e-10 * scale)


def test_default_listing_adds_five_modes_per_shaft():
    """count None, fmax None: the drive train's modes plus 5 lag modes per blade coordinate
    plus 5 per shaft with inertia (as the FEM's default count)."""
    res = tmm.modes(_model(), blades="flexible")
    base = tmm.modes(rotortrain.load("xv15_config1_table7"), blades="flexible")
    assert len(res.s) == len(base.s) + 2 * 5


def test_damped_flexible_is_refused_naming_the_shaft(tmp_path, capsys):
    """Damped flexible-blade modes with shafts with inertia are refused naming the shaft and
    field, exit 2 from the CLI (never answered as if the shaft were massless)."""
    import json

    from rotortrain.cli import main
    from rotortrain.common import model_to_dict

    damped = with_parameters(_model(), {"KCG1.damping": 1.0})
    with pytest.raises(RotortrainError, match="shaft 'KCG1': field 'inertia'.*flexible blades "
                                              "and dampers"):
        tmm.modes(damped, blades="flexible", count=4)
    path = tmp_path / "m.json"
    path.write_text(json.dumps(model_to_dict(damped)))
    assert main(["modes", str(path), "--solver", "tmm", "--blades", "flexible",
                 "--count", "3"]) == 2
    assert "shaft 'KCG1': field 'inertia'" in capsys.readouterr().err


def _grounded_mast(inertia=5.0):
    """leadlag_validation with the engine at rest and inertia on the mast: a shaft with
    inertia from the hub to a disk at rest (the DGROUND case of the TMM tree)."""
    import dataclasses

    m = rotortrain.load("leadlag_validation")
    return dataclasses.replace(
        m, disks=tuple(dataclasses.replace(d, grounded=True) if d.id == "engine" else d
                       for d in m.disks),
        shafts=tuple(dataclasses.replace(s, inertia=inertia) for s in m.shafts))


def test_shaft_to_a_disk_at_rest_equals_fem():
    """The hub on a mast with inertia to a grounded engine, flexible blades at 300 rpm: the
    first 5 modes = the doubly extrapolated FEM (32/64 blade, 100/200 shaft elements) to 1e-7
    (measured 1.7e-8; the (32, 100) mesh alone 1.6e-4 off; the 6th mode, 7.5e-8, is limited
    by the blade extrapolation's next term)."""
    model = _grounded_mast()
    res = tmm.modes(model, rpm=300.0, blades="flexible", count=5)
    assert res.diagnostics["certificate_ok"]
    f = {(b, s): fem.modes(model, rpm=300.0, count=5, blades="flexible", elements=b,
                           shaft_elements=s).frequencies_hz
         for b, s in ((32, 100), (64, 100), (32, 200))}
    base = f[(32, 100)]
    truth = f[(64, 100)] - (base - f[(64, 100)]) / 15.0 - 4.0 / 3.0 * (base - f[(32, 200)])
    np.testing.assert_allclose(res.frequencies_hz, truth, rtol=1e-7)


def test_fast_sweep_equals_tmm_modes():
    """tmm.flexible_frequencies (the Campbell --fast path) with shafts with inertia, both
    between free disks and to a disk at rest: every point on the fast path, certified, equal
    to tmm.modes to 1e-10 (measured 3e-14)."""
    for model, count in ((_model(), COUNT), (_grounded_mast(), 8)):
        grid = np.linspace(0.0, 600.0, 7)
        f, info = tmm.flexible_frequencies(model, grid, count, info=True)
        assert all(p == "fast" for p in info["path"]) and info["certified"].all()
        for i in (0, 3, 6):
            ref = tmm.modes(model, rpm=float(grid[i]), count=count,
                            blades="flexible").frequencies_hz
            np.testing.assert_allclose(f[i][1:], ref[1:], rtol=1e-10)
            assert abs(f[i][0] - ref[0]) <= 1e-9 * max(ref[0], 1.0)


def test_torque_of_a_shaft_to_a_disk_at_rest_equals_fem():
    """First-end torque k theta_hub / sig of the grounded mast (its first end the engine at
    rest) and the hub angle: TMM = FEM (32 blade, 200 shaft elements) to its mesh error on
    the first 4 modes at 300 rpm, 5e-4 torque, 1e-4 hub angle (measured 1.4e-4, 5.2e-5)."""
    model = _grounded_mast()
    a = tmm.modes(model, rpm=300.0, blades="flexible", count=4)
    b = fem.modes(model, rpm=300.0, count=4, blades="flexible", elements=32, shaft_elements=200)
    ha, hb = a.coordinates.index("hub"), b.coordinates.index("hub")
    np.testing.assert_allclose(a.shapes[:, ha], b.shapes[:, hb], rtol=1e-4)
    np.testing.assert_allclose(a.shaft_torques, b.shaft_torques, rtol=5e-4)


@pytest.mark.parametrize("which", ["interconnect", "grounded_mast"])
def test_flexible_sensitivity_equals_central_differences(which):
    """tmm.sensitivity(..., blades='flexible') with shafts with inertia (the Rayleigh quotient
    with the shaft's exact wave shape, ``flexible_sensitivity._wave_forms``): SHAFT.inertia,
    SHAFT.stiffness and neighbouring disks' inertia = central differences of the TMM's own
    roots (fourth-order central differences, step 1e-3 relative) to 1e-6 of each key's
    largest derivative over the first 6 modes (measured 8.6e-8)."""
    from rotortrain.common.parameters import parameter_value

    if which == "interconnect":
        model, rpm, keys = _model(), 458.0, ["KCG1.inertia", "KCG1.stiffness", "PG1.inertia"]
    else:
        model, rpm, keys = _grounded_mast(), 300.0, ["mast.inertia", "mast.stiffness",
                                                     "hub.inertia"]
    res = tmm.sensitivity(model, rpm=rpm, blades="flexible", count=6, params=keys)
    names = list(res.sensitivity_parameters)
    for key in keys:
        v = parameter_value(model, key, rpm)
        h = 1e-3 * v
        w = [tmm.modes(with_parameters(model, {key: v + d * h}), rpm=rpm, blades="flexible",
                       count=6).s.imag for d in (2, 1, -1, -2)]
        cd = (8.0 * (w[1] - w[2]) - (w[0] - w[3])) / (12.0 * h)
        got = res.ds[:, names.index(key)].imag
        assert np.max(np.abs(got - cd)) <= 1e-6 * np.max(np.abs(cd)), key
