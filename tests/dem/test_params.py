"""dem.params is the one home of the parameters: the CLI options, their help and the TOML keys
come from its fields; K_t defaults to K_n; a missing or unknown key is refused by name."""
import argparse
from dataclasses import fields

import h5py
import numpy as np
import pytest

from powderwaves.errors import InputError
from dem import contact, linear
from dem.commands import pack
from dem.io import read_packing, write_packing
from dem.params import KN_DEFAULT, AssemblyParams, ContactParams, SizeParams, help_text


def parse(*argv):
    p = argparse.ArgumentParser()
    pack.add_arguments(p)
    return pack.build_params(p.parse_args([*argv, "--out", "never_written.h5"]))


def test_kt_defaults_to_kn_everywhere():
    assert ContactParams().Kt == ContactParams().Kn == KN_DEFAULT
    assert ContactParams(Kn=2e5).Kt == 2e5
    assert ContactParams(Kn=2e5, Kt=1e5).Kt == 1e5
    assert ContactParams.from_dict({"Kn": 3e5}).Kt == 3e5
    cp, _, _ = parse("--Kn", "2e5")
    assert cp.Kt == 2e5
    assert linear.triangular_lattice(4, 4, Kn=2e5).params["Kt"] == 2e5


def test_cli_options_and_help_come_from_the_fields():
    p = argparse.ArgumentParser()
    pack.add_arguments(p)
    helps = {a.dest: a.help for a in p._actions}
    for cls in (ContactParams, SizeParams, AssemblyParams):
        for f in fields(cls):
            if f.metadata.get("cli"):
                assert helps[f.name] == help_text(f)
    assert "(default 1e5)" in helps["Kn"] and "(default Kn)" in helps["Kt"]
    cp, sp, ap = parse("--n", "50", "--pressure", "0.1,1", "--mu", "0.5", "--d-min", "0.7", "--cell-shape", "aspect")
    assert (ap.n, ap.pressures, cp.mu, sp.d_min, ap.cell_shape) == (50, [0.1, 1.0], 0.5, 0.7, "aspect")
    assert parse()[2] == AssemblyParams()


@pytest.mark.parametrize("table,key", [("assembly", "nn"), ("contact", "Kn_typo"), ("sizes", "dmin")])
def test_unknown_toml_key_is_refused_by_name(tmp_path, table, key):
    scene = tmp_path / "s.toml"
    scene.write_text(f"[{table}]\n{key} = 1\n")
    with pytest.raises(InputError, match=key):
        parse("--config", str(scene))


@pytest.mark.parametrize("key", ["Kn", "Kt"])
def test_packing_without_a_stiffness_is_refused_by_name(tmp_path, key):
    pk = linear.triangular_lattice(4, 4)
    write_packing(tmp_path / "p.h5", pk)
    with h5py.File(tmp_path / "p.h5", "r+") as f:
        del f.attrs[key]
    with pytest.raises(InputError, match=key):
        read_packing(tmp_path / "p.h5")
    pk.params = {k: v for k, v in pk.params.items() if k != key}
    with pytest.raises(InputError, match=key):
        write_packing(tmp_path / "q.h5", pk)


def test_linear_network_without_kn_is_refused_by_name():
    pk = linear.triangular_lattice(4, 4)
    pk.params = {"Kt": 1e5, "mu": 0.3, "F0": 1.0, "D0": 0.0}
    with pytest.raises(InputError, match="Kn"):
        linear.network_from_packing(pk)


def test_normal_force_reference_matches_the_law_by_hand():
    h = np.array([2e-5, 1e-5, 0.0, -0.01, -0.05, -0.2])
    assert np.array_equal(contact.normal_force(h, 1e5, 1.0, 0.0), [1.0, 0.0, -1.0, -1.0, -1.0, -1.0])
    # attraction range D0 = 0.1: linear decay from -F0 at touching to 0 at h = -D0, clipped beyond
    assert np.allclose(contact.normal_force(h, 1e5, 1.0, 0.1), [1.0, 0.0, -1.0, -0.9, -0.5, 0.0])
    # the energy's derivative is the force (finite differences), on both branches
    for D0 in (0.0, 0.1):
        hh = np.array([3e-5, -0.03]) if D0 else np.array([3e-5, 1e-6])
        e = 1e-9
        dU = (contact.contact_energy(hh + e, 0, 0, 1e5, 1e5, 0, 1.0, D0)
              - contact.contact_energy(hh - e, 0, 0, 1e5, 1e5, 0, 1.0, D0)) / (2 * e)
        assert np.allclose(dU, contact.normal_force(hh, 1e5, 1.0, D0), rtol=1e-5)
