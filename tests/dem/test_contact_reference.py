"""The numpy reference of the contact law (dem.contact.normal_force, contact_energy) by hand:
the branches of N(h), U(h, ξ, ψ) with ∂U/∂h = N, and U = 0 where the contact breaks."""
import numpy as np
import pytest

from dem import contact

KN, F0 = 1e4, 1.0


@pytest.mark.parametrize("D0", [0.0, 0.02])
def test_normal_force_branches(D0):
    h = np.array([2e-4, 1e-4, 0.0, -0.005, -0.01, -0.03])
    N = contact.normal_force(h, KN, F0, D0)
    # in contact: K_n h − F0 (zero at h = F0/K_n, −F0 at touching)
    assert N[0] == pytest.approx(KN * 2e-4 - F0) and N[1] == pytest.approx(0.0, abs=1e-12) and N[2] == -F0
    if D0 == 0:
        # no attraction range: −F0 for every h < 0 handed to the law (the contact breaks at h < 0)
        np.testing.assert_array_equal(N[3:], -F0)
    else:
        # linear decay of the adhesion to zero at h = −D0, zero beyond (h clipped at −D0)
        np.testing.assert_allclose(N[3:], [-F0 * 0.75, -F0 * 0.5, 0.0], atol=1e-15)


@pytest.mark.parametrize("D0", [0.0, 0.02])
def test_energy_is_the_integral_of_the_force(D0):
    Kt, Kr = 0.7 * KN, 3.0
    h = np.array([3e-4, 1e-4, 2e-5]) if D0 == 0 else np.array([3e-4, 1e-4, 2e-5, -0.004, -0.013])
    eps = 1e-7
    dU = (contact.contact_energy(h + eps, 0.0, 0.0, KN, Kt, Kr, F0, D0)
          - contact.contact_energy(h - eps, 0.0, 0.0, KN, Kt, Kr, F0, D0)) / (2 * eps)
    np.testing.assert_allclose(dU, contact.normal_force(h, KN, F0, D0), rtol=1e-6, atol=1e-6)
    # springs: + K_t ξ²/2 + K_r ψ²/2
    xi, psi = 2e-5, 3e-3
    d = contact.contact_energy(h, xi, psi, KN, Kt, Kr, F0, D0) - contact.contact_energy(h, 0.0, 0.0, KN, Kt, Kr, F0, D0)
    np.testing.assert_allclose(d, 0.5 * Kt * xi**2 + 0.5 * Kr * psi**2, rtol=1e-12)
    if D0 > 0:
        # zero where the contact breaks, −F0 D0/2 at touching (the hysteresis of the law)
        assert contact.contact_energy(np.array([-D0]), 0, 0, KN, Kt, Kr, F0, D0)[0] == pytest.approx(0.0, abs=1e-15)
        assert contact.contact_energy(np.array([0.0]), 0, 0, KN, Kt, Kr, F0, D0)[0] == pytest.approx(-0.5 * F0 * D0)
    else:
        # touching: U = 0; the well's bottom at h = F0/K_n is −F0²/(2 K_n)
        assert contact.contact_energy(np.array([0.0]), 0, 0, KN, Kt, Kr, F0, D0)[0] == 0.0
        # without an attraction range a gap holds no energy
        assert contact.contact_energy(np.array([-0.01]), 0, 0, KN, Kt, Kr, F0, D0)[0] == 0.0
        assert contact.contact_energy(np.array([F0 / KN]), 0, 0, KN, Kt, Kr, F0, D0)[0] == pytest.approx(-F0**2 / (2 * KN))


@pytest.mark.parametrize("D0", [0.0, 0.02])
def test_exact_touching_pulls_with_F0(D0):
    # disks at exactly R_i + R_j (binary-exact numbers: h = 0.0), in contact: N = −F0, the
    # tensile strength, from either branch of the law, and no division by D0 = 0
    from dem.io import Packing
    from dem.simulate import evaluate

    pk = Packing(lengths=[20, 20], position=[[5.0, 5.0], [5.75, 5.0]], radius=[0.5, 0.25],
                 params=dict(Kn=KN, Kt=KN, mu=0.3, F0=F0, D0=D0))
    pk.ci, pk.cj = np.array([0]), np.array([1])
    pk.normal = np.array([[1.0, 0.0]])
    pk.overlap = np.array([0.0])
    pk.normal_force = np.array([-F0])
    pk.tangential_force = np.zeros(1)
    pk.tangential_spring = np.zeros(1)
    f = evaluate(pk).force
    assert f[0, 0] == pytest.approx(F0, rel=1e-12) and f[1, 0] == pytest.approx(-F0, rel=1e-12)
