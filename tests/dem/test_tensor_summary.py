"""dem.moduli's closed forms on input built by hand: tensor_summary on tensors whose invariants
are known, and the affine couple modulus against the energy of a uniform rotation.

C is 4×4 over vec(E) = (xx, xy, yx, yy), W = ½ E_ab C_abcd E_cd. The isotropic tensor
C_abcd = λ δ_ab δ_cd + μ (δ_ac δ_bd + δ_ad δ_bc) has B = λ + μ, G = μ, C11 = λ + 2μ and no
anisotropy; an orthotropic one (C_xxxx = a, C_yyyy = b, C_xxyy = c, C_xyxy = g, minor
symmetric) has B = (a + b + 2c)/4, G = (a + b − 2c + 4g)/8 (module doc of dem.moduli); the
Cosserat part s (δ_ac δ_bd − δ_ad δ_bc), which makes an antisymmetric E (a rigid rotation)
cost energy, breaks the minor symmetry C_abcd = C_bacd by 2s.
"""
import numpy as np
import pytest

from dem import moduli

XX, XY, YX, YY = range(4)


def tensor(fn):
    C = np.zeros((4, 4))
    for a in range(2):
        for b in range(2):
            for c in range(2):
                for d in range(2):
                    C[2 * a + b, 2 * c + d] = fn(a, b, c, d)
    return C


def isotropic(lam, mu):
    return tensor(lambda a, b, c, d: lam * (a == b) * (c == d) + mu * ((a == c) * (b == d) + (a == d) * (b == c)))


def orthotropic(a_, b_, c_, g):
    C = np.zeros((4, 4))
    C[XX, XX], C[YY, YY] = a_, b_
    C[XX, YY] = C[YY, XX] = c_
    C[XY, XY] = C[XY, YX] = C[YX, XY] = C[YX, YX] = g
    return C


def test_isotropic_tensor():
    s = moduli.tensor_summary(isotropic(0.3, 0.7))
    assert s["B"] == pytest.approx(1.0) and s["G"] == pytest.approx(0.7) and s["lambda"] == pytest.approx(0.3)
    assert s["C11"] == pytest.approx(1.7) and s["C22"] == pytest.approx(1.7) and s["C12"] == pytest.approx(0.3)
    assert s["C66"] == pytest.approx(0.7)
    assert s["anisotropy"] < 1e-15 and s["anisotropy_axes"] == 0.0 and s["minor_symmetry_defect"] == 0.0


def test_orthotropic_tensor_invariants_and_anisotropy():
    a_, b_, c_, g = 2.0, 1.0, 0.4, 0.5
    s = moduli.tensor_summary(orthotropic(a_, b_, c_, g))
    B, G = (a_ + b_ + 2 * c_) / 4, (a_ + b_ - 2 * c_ + 4 * g) / 8
    assert s["B"] == pytest.approx(B) and s["G"] == pytest.approx(G) and s["lambda"] == pytest.approx(B - G)
    assert s["C11"] == pytest.approx(1.5) and s["C22"] == b_ and s["C12"] == c_ and s["C66"] == g
    assert s["Cxxxx"] == a_ and s["Cyyyy"] == b_ and s["Cxxxy"] == 0.0 and s["Cyyxy"] == 0.0
    assert s["anisotropy_axes"] == pytest.approx((a_ - b_) / (a_ + b_))
    # ‖C − C_iso‖/‖C‖ by hand: the isotropic part has λ + 2G on the diagonal normals, λ off
    # them, G on the four shear entries
    d2 = (a_ - B - G) ** 2 + (b_ - B - G) ** 2 + 2 * (c_ - (B - G)) ** 2 + 4 * (g - G) ** 2
    n2 = a_**2 + b_**2 + 2 * c_**2 + 4 * g**2
    assert s["anisotropy"] == pytest.approx(np.sqrt(d2 / n2), rel=1e-12)
    # a tensor rotated by 90° swaps the axes: the same invariants, the opposite axis contrast
    r = moduli.tensor_summary(orthotropic(b_, a_, c_, g))
    assert r["B"] == pytest.approx(B) and r["G"] == pytest.approx(G) and r["anisotropy"] == pytest.approx(s["anisotropy"])
    assert r["anisotropy_axes"] == pytest.approx(-s["anisotropy_axes"])


@pytest.mark.parametrize("kind", ["cosserat", "shear-normal"])
def test_minor_symmetry_defect_sees_any_asymmetry_of_a_pair(kind):
    C = isotropic(0.3, 0.7)
    if kind == "cosserat":
        # s (δ_ac δ_bd − δ_ad δ_bc): C_xyxy − C_yxxy = 2s; even under swapping both pairs
        # at once (C_abcd = C_badc), so only a swap of one pair sees it
        s = 0.05
        C = C + tensor(lambda a, b, c, d: s * ((a == c) * (b == d) - (a == d) * (b == c)))
        want = 2 * s / np.abs(C).max()
    else:
        # a normal stress from the xy shear only (C_xxxy ≠ C_xxyx), kept major-symmetric
        e = 0.03
        C[XX, XY] += e
        C[XY, XX] += e
        want = e / np.abs(C).max()
    assert moduli.tensor_summary(C)["minor_symmetry_defect"] == pytest.approx(want, rel=1e-12)


def test_minor_symmetry_defect_of_a_tensor_asymmetric_in_its_second_pair_only():
    # not major-symmetric: C_xxxy ≠ C_xxyx with the rows xy and yx equal, so only swapping the
    # second pair sees it
    C = isotropic(0.3, 0.7)
    C[XX, XY] += 0.04
    assert np.array_equal(C[XY], C[YX])
    assert moduli.tensor_summary(C)["minor_symmetry_defect"] == pytest.approx(0.04 / np.abs(C).max(), rel=1e-12)


@pytest.mark.parametrize("lever", ["radius", "contact"])
def test_affine_couple_modulus_is_the_energy_of_a_uniform_rotation(lever):
    # two independent expressions: the closed form Σ_c K_t (l_i + l_j)²/(4A) and the network's
    # stiffness matrix applied to a uniform rotation θ = 1 of every grain, centres held
    # (W/A = 2 α_aff θ²); unequal radii, so the levers differ from contact to contact
    from dem import linear

    pk = linear.disordered_test_packing(4, 4, np.random.default_rng(3))
    net = linear.network_from_packing(pk, lever=lever)
    assert np.ptp(net.lever_i + net.lever_j) > 0.05
    u = np.zeros(3 * net.n)
    u[2::3] = 1.0
    W = 0.5 * u @ (linear.stiffness(net) @ u)
    assert moduli.affine_couple_modulus(net) == pytest.approx(W / (2 * net.area), rel=1e-12)
