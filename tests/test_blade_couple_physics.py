"""The blade tip couple's sign convention against physics (issue 15, common/response.py):
a couple on a rigid blade hinged AT the rotor axis (root_radius 0), with no lag spring, at
rest, turns the blade about the hinge and leaves the hub alone. From eq. 35 with e_r = 0
(J_xixi = J_xipsi = J_psipsi = J_b) and the couple's work M d(psi - xi): the blade's
absolute angle phi = psi - xi obeys J_b phi'' = M, and the hub J_H psi'' + K psi = 0, so the
hub angle and the mast torque are exactly zero at every frequency. (Had the couple worked on
psi + xi, the hub would see 2 N M.)"""
import numpy as np
import pytest

from rotortrain import backends
from rotortrain.common import loads

HINGED_AT_AXIS = """
schema = 1
name = "hinge_at_axis"
[[disk]]
id = "ground"
inertia = 1.0
grounded = true
[[disk]]
id = "hub"
inertia = 4.0
[[shaft]]
id = "mast"
between = ["ground", "hub"]
stiffness = 2.0e4
[[rotor]]
id = "r1"
hub = "hub"
blades = 3
root = "hinged"
root_radius = 0.0
lag_spring = 0.0
lag_damper = 0.0
[[rotor.segment]]
span = [0.0, 2.0]
mass = 6.0
lag_stiffness = 1.0e6
"""


@pytest.mark.parametrize("solver", ["fem", "tmm"])
@pytest.mark.parametrize("target", ["r1.lag", "r1.blade2"])
def test_a_couple_on_a_blade_hinged_at_the_axis_leaves_the_hub_alone(solver, target):
    model = loads(HINGED_AT_AXIS)
    backend = backends.get(solver)
    f = np.array([1.0, 3.3, 7.0, 20.0])
    blade = backend.response(model, {target: 50.0}, ["hub", "mast"], f).values
    hub = backend.response(model, {"hub": 50.0}, ["hub", "mast"], f).values
    scale = np.max(np.abs(hub), axis=0)
    assert np.all(scale > 0.0)
    assert np.max(np.abs(blade) / scale) < 1e-12


@pytest.mark.parametrize("solver", ["fem", "tmm"])
def test_a_couple_on_every_blade_against_eq_50(solver):
    """Hinge offset e = 0.5 m, lag spring k: eq. 50 written out here (collective xi_0 and the
    hub psi; J integrals of eq. 31-33 for a uniform blade of mass m per metre, r from the
    hinge), loads (-N M, N M) from the work M d(psi - xi) on each of the N blades."""
    e, tip, m, k, n_b, j_hub, k_mast = 0.5, 2.0, 6.0, 1.0e4, 3, 4.0, 2.0e4
    model = loads(HINGED_AT_AXIS.replace("root_radius = 0.0", f"root_radius = {e}")
                  .replace("lag_spring = 0.0", f"lag_spring = {k}")
                  .replace("span = [0.0, 2.0]", f"span = [{e}, {tip}]"))
    length = tip - e
    j_xx = m * length ** 3 / 3.0
    j_xp = m * (e * length ** 2 / 2.0 + length ** 3 / 3.0)
    j_pp = m * (e * e * length + e * length ** 2 + length ** 3 / 3.0)
    mass = np.array([[n_b * j_xx, -n_b * j_xp], [-n_b * j_xp, n_b * j_pp + j_hub]])
    stiff = np.diag([n_b * k, k_mast])
    couple = 50.0
    force = np.array([-n_b * couple, n_b * couple])
    f = np.array([1.0, 3.3, 7.0, 20.0])
    exact = np.array([np.linalg.solve(stiff - (2 * np.pi * x) ** 2 * mass, force)[1]
                      for x in f])
    got = backends.get(solver).response(model, {"r1.lag": couple}, ["hub", "mast"], f).values
    assert np.max(np.abs(got[:, 0] - exact) / np.abs(exact)) < 1e-10
    assert np.max(np.abs(got[:, 1] - k_mast * exact) / np.abs(k_mast * exact)) < 1e-10
