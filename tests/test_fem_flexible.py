"""Flexible blades coupled to hub torsion (FEM): blade alone, representations, rigid limit."""
import math

import numpy as np
import pytest

import rotortrain
from rotortrain.common import loads, replace_element
from rotortrain.common.blade import rigid_blade
from rotortrain.fem.beam import blade_lag_frequencies


@pytest.mark.parametrize("name", ["table7_blade_hinged", "table7_blade_hingeless"])
@pytest.mark.parametrize("rpm", [0.0, 458.0, 565.0])
def test_blade_alone_on_a_grounded_hub_is_the_beam(name, rpm):
    model = rotortrain.load(name)
    res = rotortrain.fem.modes(model, rpm=rpm, blades="flexible", count=5)
    w = np.array([m.omega_rad_s for m in res])
    beam = blade_lag_frequencies(model.rotors[0], rpm * math.pi / 30, count=5)
    # the same 96-element pencil solved two ways (coupled assembly with the hub grounded,
    # fem.beam alone): measured <= 1e-13 relative rotating, 1.15e-9 for the free hinge at
    # rest (its near-mechanism pencil is the ill-conditioned one); rtol 1e-8 leaves a margin
    # of ~9 there. The free hinge's rigid rotation is exactly 0 in both (no atol).
    np.testing.assert_allclose(w, beam, rtol=1e-8, atol=0.0)
    # and the default mesh is within the README's 1e-6 of the converged TMM on the first
    # five lag modes (measured 4.3e-7 at most: hingeless, mode 5; the mesh's h^4 error)
    tmm = np.array([m.omega_rad_s for m in
                    rotortrain.tmm.modes(model, rpm=rpm, blades="flexible", count=5)])
    np.testing.assert_allclose(w, tmm, rtol=1e-6, atol=0.0)
    assert set(res.modes[0].shape) == {"hub"} | {f"r1.V{j}" for j in range(1, 7)}


def test_free_hinge_at_rest_is_a_zero_frequency_mode():
    res = rotortrain.fem.modes(rotortrain.load("table7_blade_hinged"), blades="flexible", count=2)
    assert res.modes[0].frequency_hz == pytest.approx(0.0, abs=1e-6)
    assert not res.modes[0].rigid_body          # a mechanism of the blade, counted like others


def test_lag_is_flap_minus_omega_squared():
    """Lag and flap differ only by -m Omega^2 V: K_lag = K_flap - Omega^2 M to rounding, so
    w_lag^2 = w_flap^2 - Omega^2 (eigenvalues to the pencil's conditioning)."""
    from rotortrain.fem.beam import beam_matrices

    rotor = rotortrain.load("table7_blade_hingeless").rotors[0]
    om = 565 * math.pi / 30
    M, K_lag, _ = beam_matrices(rotor, om)
    _, K_flap, _ = beam_matrices(rotor, om, flap=True)
    np.testing.assert_allclose(K_lag + om ** 2 * M, K_flap, rtol=0, atol=1e-9 * abs(K_flap).max())
    lag = blade_lag_frequencies(rotor, om, count=5)
    flap = blade_lag_frequencies(rotor, om, count=5, flap=True)
    np.testing.assert_allclose(lag ** 2, flap ** 2 - om ** 2, rtol=1e-7)


@pytest.mark.parametrize("name", ["xv15_config2_table7", "leadlag_validation"])
@pytest.mark.parametrize("rpm", [0.0, 565.0])
def test_collective_equals_blades_for_flexible_rotors(name, rpm):
    model = rotortrain.load(name)
    col = rotortrain.fem.modes(model, rpm=rpm, blades="flexible", elements=24, count=8)
    bl = rotortrain.fem.modes(model, rpm=rpm, blades="flexible", elements=24, rotor="blades")
    s = bl.eigenvalues
    for z in col.eigenvalues:
        assert np.min(np.abs(s - z)) <= 1e-8 * max(abs(z), 1.0)


@pytest.mark.parametrize("rpm", [0.0, 300.0, 565.0])
def test_rigid_blade_recovered_as_ei_grows(rpm):
    """Hinged blade with a root spring on the leadlag_validation drive train: the flexible
    model's gap to the rigid one (eq. 50) falls like 1/EI, and the Richardson limit of EI x 1e3
    and x 1e4 is the rigid model."""
    base = replace_element(rotortrain.load("leadlag_validation"), "r1", root="hinged")
    rigid = rotortrain.fem.modes(base, rpm=rpm, count=3).frequencies_hz[1:]
    flex = []
    for scale in (1e3, 1e4):
        stiff = tuple(type(seg)(span=seg.span, mass=seg.mass,
                                lag_stiffness=seg.lag_stiffness * scale)
                      for seg in base.rotors[0].segments)
        model = replace_element(base, "r1", segments=stiff)
        flex.append(rotortrain.fem.modes(model, rpm=rpm, blades="flexible", elements=24,
                                         count=3).frequencies_hz[1:])
    gaps = [np.abs(f / rigid - 1) for f in flex]
    assert np.all((gaps[0] / gaps[1] > 7) & (gaps[0] / gaps[1] < 13))     # ~ 1/EI
    limit = flex[1] + (flex[1] - flex[0]) / 9
    np.testing.assert_allclose(limit, rigid, rtol=2e-6)


def test_flexible_needs_section_data_and_not_mbc():
    from rotortrain.common import RotortrainError

    with pytest.raises(RotortrainError, match="section data"):
        rotortrain.fem.modes(rotortrain.load("xv15_config2"), blades="flexible")
    with pytest.raises(RotortrainError, match="mbc"):
        rotortrain.fem.modes(rotortrain.load("leadlag_validation"), blades="flexible",
                             rotor="mbc")


def test_hingeless_lag_frequencies_rise_with_speed_no_divergence():
    """Under eq. 51 the clamped lag frequencies rise with speed: no mode of the coupled
    xv15_config2_table7 model (24 elements per blade) diverges or falls over 0-600 rpm, and
    they rise at the Southwell rate. Both centrifugal terms (the tension P(x) and the spin
    softening -m Omega^2 V) are proportional to Omega^2 and M does not depend on Omega, so
    K(t) = K0 + t K1 with t = Omega^2 (asserted on the assembled matrices). Then
    lam = w^2 = lam0 + K t + O(t^2) with the Southwell coefficient K = phi^T K1 phi
    (M-normalised phi: Hellmann-Feynman), and the sum S_k of the lowest k eigenvalues is
    concave in t (Ky Fan: a minimum of traces affine in t). So each secant slope of S_k
    between consecutive speeds lies between S_k'(t) at 600 rpm and at 0 rpm and the
    secants decrease: exact, up to rounding (tol below)."""
    import scipy.linalg

    from rotortrain.fem.modes import reduced_matrices

    model = rotortrain.load("xv15_config2_table7")
    rpms = (0.0, 200.0, 400.0, 600.0)
    t = (np.array(rpms) * math.pi / 30) ** 2
    lam = []
    for rpm in rpms:
        res = rotortrain.fem.modes(model, rpm=rpm, blades="flexible", elements=24, count=6)
        assert all(m.eigenvalue.real == 0 for m in res)            # no divergence
        assert res.modes[0].rigid_body and not any(m.rigid_body for m in res.modes[1:])
        lam.append([m.omega_rad_s ** 2 for m in res.modes[1:]])
    lam = np.array(lam)                                            # speeds x 5 elastic modes
    assert np.all(lam[0] > 0) and np.all(np.diff(lam, axis=0) > 0)   # every mode rises
    mats = [reduced_matrices(model, "mcs", rpm, None, "flexible", 24) for rpm in rpms]
    M0, _, K0, _, _ = mats[0]
    K1 = (mats[-1][2] - K0) / t[-1]
    for (M, _, K, _, _), tt in zip(mats, t):
        np.testing.assert_array_equal(M, M0)
        np.testing.assert_allclose(K, K0 + tt * K1, rtol=0, atol=1e-14 * abs(K).max())

    def southwell(M, K):
        """phi^T K1 phi of the 5 elastic modes (the rigid one, K1 phi = 0, is left out)."""
        _, vec = scipy.linalg.eigh(K, M, subset_by_index=[0, 5])
        return np.array([v @ K1 @ v for v in vec.T[1:]])

    hf0, hf_end = southwell(M0, K0), southwell(mats[-1][0], mats[-1][2])
    assert np.all(hf_end > 0)                       # positive Southwell coefficients
    secant = np.diff(np.cumsum(lam, axis=1), axis=0) / np.diff(t)[:, None]
    bounds = np.vstack([np.cumsum(hf0), secant, np.cumsum(hf_end)])
    # rounding: fem.modes' lam agree with an independent flexibility-pencil eigh of the same
    # matrices to 2e-12 (3.6 rad/s mode), 2e-8 (68, 83 rad/s), 1.1e-5 (the two 159-207 rad/s
    # blade modes, 4e-10 relative); allowing 1e-9 relative on each lam, a secant of S_k over
    # dt >= 439 s^-2 is good to 2e-9 S_k / dt (4e-10 for S_5, 6e-14 for S_1), well under the
    # smallest slack (5e-7: S_1's Hellmann-Feynman slope at rest minus its first secant)
    tol = 2e-9 * np.cumsum(lam[-1]) / np.diff(t).min()
    assert np.all(np.diff(bounds, axis=0) <= tol), bounds


def test_spin_softening_on_the_hub_rotation_would_erase_the_first_mode():
    """The README's explanation of the seed's '-' entries: with -m Omega^2 applied to the
    rigid in-plane motion x psi as well as to V, the first coupled mode diverges once the
    speed passes 34.6 rpm (Omega = 3.62 rad/s, just above that mode's own 3.61 rad/s at
    rest), so at the seed's 458 and 565 rpm; at 10 rpm it is still a (softened) mode. The
    threshold is where its lam crosses 0 (Brent, 1e-6 rpm): measured 34.604843 rpm on 12
    and 24 elements per blade alike (a rotor mode: the mesh does not move it), held here to
    the README's printed digit (34.6, half a unit)."""
    import scipy.linalg
    import scipy.optimize

    from rotortrain.fem.modes import reduced_matrices

    model = rotortrain.load("xv15_config2_table7")
    n_d = len(model.disks)

    def wrong_lam(rpm):
        om = rpm * math.pi / 30
        M, _, K, _, _ = reduced_matrices(model, "mcs", rpm, None, "flexible", 12)
        blade_part = M.copy()
        blade_part[:n_d, :n_d] -= np.diag([d.inertia for d in model.disks])
        wrong = np.zeros_like(M)
        wrong[:n_d, :] = blade_part[:n_d, :]
        wrong[:, :n_d] = blade_part[:, :n_d]
        return np.sort(scipy.linalg.eigvals(K - om ** 2 * wrong, M).real)

    for rpm in (100.0, 458.0, 565.0):
        lam = wrong_lam(rpm)
        assert lam[0] < 0 and lam[1] < 0, rpm   # rigid rotation and first mode: divergence
        right = rotortrain.fem.modes(model, rpm=rpm, blades="flexible", elements=12, count=2)
        assert right.modes[1].frequency_hz > 0.5, rpm
    assert wrong_lam(10.0)[1] > 0                 # not yet at 10 rpm
    onset = scipy.optimize.brentq(lambda r: wrong_lam(r)[1], 10.0, 100.0, xtol=1e-6)
    assert abs(onset - 34.6) <= 0.05, onset


def test_a_divergence_is_a_real_root_never_nan():
    """README: 'a mode driven through zero stiffness would be reported as a real root (a
    divergence), never NaN'. An indefinite K (lam = -4 and 9 on M = I: no Cholesky factor,
    so the stiffness pencil) gives s = +sqrt(4) = 2 (real) and 3i, finite, exactly."""
    from rotortrain.fem.eigen import undamped_indefinite

    sol = undamped_indefinite(np.eye(2), np.diag([-4.0, 9.0]))
    assert np.all(np.isfinite(sol.s)) and not sol.rigid.any()
    np.testing.assert_array_equal(sol.s, [2.0, 3.0j])


@pytest.mark.parametrize("rpm, spring", [(10.0, 0.0), (0.0, 100.0)])
def test_a_very_soft_lag_mode_is_not_zeroed(rpm, spring):
    """A free hinge at 10 rpm (0.0589 Hz) or a 100 N m/rad root spring at rest (0.0765 Hz)
    is a real, soft mode: only exact mechanisms (common.blade.flexible_mechanisms: a free
    hinge at rest or on the axis) are listed at 0 Hz. The FEM used to zero any lam below
    ~1 rad^2/s^2 on the 96-element mesh. Its accuracy on such a near-mechanism is limited by
    the rounding of the assembled K (entries ~EI/h^3 cancelling on the hinge rotation):
    measured 2.9e-5 against the TMM, whose transfer chain has no such cancellation."""
    from rotortrain.common import replace_element

    m = rotortrain.load("table7_blade_hinged")
    m = replace_element(m, m.rotors[0].id, lag_spring=spring)
    f = rotortrain.fem.modes(m, rpm=rpm, blades="flexible", count=2).frequencies_hz
    t = rotortrain.tmm.modes(m, rpm=rpm, blades="flexible", count=2).frequencies_hz
    assert f[0] > 0.05
    np.testing.assert_allclose(f, t, rtol=1e-4)
