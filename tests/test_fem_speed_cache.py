"""The rigid-blade FEM assembly cached on the model (fem/reduced.py) changes no number.

A solve on a model whose assembly was built at other speeds (and other representations)
equals, bit for bit, the same solve on a fresh copy of the model (dataclasses.replace: no
private cache) and the plain assembly of ``fem.assemble.physical_matrices`` projected by the
expansion; the cache is kept only for rigid blades of models with rotors and at most
CACHE_MAX coordinates. Cost: ~1 s warm.
"""
import dataclasses

import numpy as np
import pytest

import rotortrain
from rotortrain import fem
from rotortrain.common.blade import rpm_to_rad_s
from rotortrain.fem import reduced
from rotortrain.fem.assemble import physical_matrices
from rotortrain.fem.canonical import canonical


@pytest.mark.parametrize("method", ["mcs", "rcs"])
def test_cached_solves_equal_fresh_ones_bitwise(method):
    model = rotortrain.load("xv15_config2")
    for rpm in (0.0, 137.0, 458.0):                     # warm the cache at other speeds
        for rotor in ("collective", "mbc", "blades"):
            fem.modes(model, rpm=rpm, method=method, rotor=rotor)
    for rpm in (0.0, 300.0, 565.0):
        for rotor in (None, "collective", "mbc", "blades"):
            a = fem.modes(model, rpm=rpm, method=method, rotor=rotor)
            b = fem.modes(dataclasses.replace(model), rpm=rpm, method=method, rotor=rotor)
            assert np.array_equal(a.s, b.s) and np.array_equal(a.shapes, b.shapes)
            assert np.array_equal(a.shaft_torques, b.shaft_torques)
            assert a.coordinates == b.coordinates and a.diagnostics == b.diagnostics


@pytest.mark.parametrize("rotor", ["collective", "mbc", "blades"])
def test_reduced_matrices_are_the_projected_physical_ones(rotor):
    model = canonical(rotortrain.load("xv15_config1"))
    for rpm in (0.0, 565.0):
        for method in ("mcs", "rcs"):
            M, C, K, E, names = fem.reduced_matrices(model, method, rpm, rotor)
            Mp, Cp, Kp = physical_matrices(model, rpm_to_rad_s(rpm), rotor)
            for got, full in ((M, Mp), (C, Cp), (K, Kp)):
                assert np.array_equal(got, E.T @ full @ E)


def test_cache_kept_only_for_small_rigid_blade_rotor_models():
    rotor_model = rotortrain.load("xv15_config2")
    fem.modes(rotor_model, rpm=100.0)
    assert reduced._ATTR in rotor_model.__dict__
    flexible = rotortrain.load("xv15_config2_table7")
    fem.modes(flexible, rpm=100.0, blades="flexible", elements=4)
    assert all(a.blades == "rigid" for a in flexible.__dict__.get(reduced._ATTR, {}).values())
    lumped = rotortrain.load("wang_xia_2022")
    fem.reduced_matrices(lumped)
    assert reduced._ATTR not in lumped.__dict__


def test_cache_not_kept_above_cache_max(monkeypatch):
    monkeypatch.setattr(reduced, "CACHE_MAX", 5)          # xv15_config2: 11 coordinates
    model = rotortrain.load("xv15_config2")
    r = fem.modes(model, rpm=300.0)
    assert reduced._ATTR not in model.__dict__
    assert np.array_equal(r.s, fem.modes(dataclasses.replace(model), rpm=300.0).s)


def test_reduced_matrices_returns_copies_of_the_cache():
    model = rotortrain.load("xv15_config2")
    before = fem.modes(model, rpm=300.0)
    M, C, K, E, names = fem.reduced_matrices(model, rpm=300.0)
    for a in (M, C, K, E):
        a[...] = np.nan                                   # a caller scribbles on them
    names.clear()
    after = fem.modes(model, rpm=300.0)
    assert np.array_equal(before.s, after.s) and np.array_equal(before.shapes, after.shapes)
