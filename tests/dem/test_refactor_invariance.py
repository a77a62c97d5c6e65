"""The default protocol's final state of a small fixed pack (N = 160, seed 3), bitwise.

The fingerprint below was made by the code as it stood before dem/ was split by concern
(``python -m dem pack --n 160 --seed 3`` on that code, then :func:`fingerprint` of the file).
It pins the engine's arithmetic: any change to it (an operation reordered, a kernel fused
differently, a default changed) moves the fingerprint, and must update it deliberately,
with the reason in the commit message. The moduli of that packing are pinned the same way
(to 1e-10 relative: the sparse solves round differently with another BLAS or CPU; measured
6.4e-12 on α between two x86-64 machines of the same kind, while any change of the physics
moves the moduli by far more).

The protocol is pinned by explicit parameters (OLD_PROTOCOL: the drag-held ladder with the
cell damping of that code), so that a change of the default protocol does not move the
fingerprint: the test guards the engine's arithmetic, not the choice of defaults."""
import hashlib

import numpy as np
import pytest

from dem.assemble import assemble
from dem.params import AssemblyParams

pytestmark = pytest.mark.usefixtures("one_thread")

FINGERPRINT = "b8499cbb0b7c92b84ec98c0e6f079826afe5ed3c7dabd7cd4967abff1070b84d"
PHI, Z, STEPS = 0.7878339007744471, 2.85, 1149000
OLD_PROTOCOL = dict(drag=0.0005, drag_relax=0.005, damping=0.01, damping_relax=0.5, cell_damping=2.0,
                    cell_mass=0.5, local_damping=0.0, fire=False, drag_spares_free=False, cell_shape="free", inertial_number=0.03)
MODULI = {"C11": 0.2742281265935923, "C22": 0.28251285640384044, "C12": 0.21468858505278146,
          "G": 0.03741827839660934, "alpha": 0.0018042143240261828, "omega0": 5.154015655893308}


def fingerprint(pk) -> str:
    """sha256 of the state's arrays (cell, positions, rotations, radii, contact pairs, forces and
    springs) and of (phi, z, steps)."""
    h = hashlib.sha256()
    for a in (pk.lengths, pk.position, pk.rotation, pk.radius, pk.ci, pk.cj, pk.normal_force,
              pk.tangential_force, pk.tangential_spring):
        h.update(np.ascontiguousarray(a).tobytes())
    h.update(repr((float(pk.phi), float(pk.z), int(pk.steps))).encode())
    return h.hexdigest()


@pytest.fixture(scope="module")
def pack160(one_thread, tmp_path_factory):
    from dem.io import read_packing, write_packing

    final, ladder, info = assemble(AssemblyParams(n=160, seed=3, **OLD_PROTOCOL))
    path = tmp_path_factory.mktemp("inv") / "n160_s3.h5"
    write_packing(path, final, ladder)
    return read_packing(path)


def test_default_pack_is_bitwise_the_same(pack160):
    assert (pack160.phi, pack160.z, pack160.steps) == (PHI, Z, STEPS)
    assert fingerprint(pack160) == FINGERPRINT


def test_moduli_of_the_fixed_pack(pack160):
    from dem.moduli import compute_moduli

    r = compute_moduli(pack160)
    for k, v in MODULI.items():
        assert abs(r[k] - v) <= 1e-10 * abs(v), k
