"""dem.pack, the library function under ``dem pack``: the same file and the same summary as
the command line, the checkpoint gone; history_summary reads the stages' history."""
import json

import h5py
import numpy as np

from dem.packing import history_summary, pack
from dem.params import AssemblyParams


def test_history_summary_reads_rungs_and_aggregation():
    hist = [{"stage": "gas"}, {"stage": "aggregate", "one_cluster": True, "static": False, "clusters": 2,
                               "largest_cluster_fraction": 0.9, "steps": 700, "flights": 3},
            {"stage": "ladder", "converged": True, "steps": 100}, {"stage": "ladder", "converged": False, "steps": 250}]
    s = history_summary(hist)
    assert s["rungs_converged"] == [True, False] and s["rung_steps"] == [100, 250] and not s["converged"]
    assert s["aggregation_one_cluster"] and not s["aggregation_static"] and s["aggregation_clusters"] == 2
    assert s["aggregation_steps"] == 700 and s["aggregation_flights"] == 3
    assert history_summary(hist[:3])["converged"]
    assert not history_summary(hist[:2])["converged"]  # no rung: not converged
    assert history_summary([])["aggregation_flights"] == 0


def _arrays(path):
    out = {}
    with h5py.File(path, "r") as f:
        f.visititems(lambda n, o: out.__setitem__(n, o[()]) if isinstance(o, h5py.Dataset) else None)
    return out


def test_pack_is_dem_pack(tmp_path, capsys):
    from dem.cli import main
    from powderwaves.cli import run_cli

    ap = AssemblyParams(n=60, pressures=[0.1], seed=4, rung_max_steps=4000, final_rung_max_steps=4000)
    s = pack(ap, out=tmp_path / "a.h5")
    assert not (tmp_path / "a.h5.ckpt.h5").exists()
    assert s["n"] == 60 and s["seed"] == 4 and len(s["rungs_converged"]) == 1 and s["steps"] > 0
    scene = tmp_path / "s.toml"
    scene.write_text("[assembly]\nn = 60\npressures = [0.1]\nseed = 4\nrung_max_steps = 4000\n"
                     "final_rung_max_steps = 4000\n")
    import numba

    try:
        rc = run_cli(main, ["pack", "--config", str(scene), "--threads", "1", "--out", str(tmp_path / "b.h5"),
                            "--json", "--accept-unconverged"])
    finally:  # the command sets the process's thread count
        numba.set_num_threads(numba.config.NUMBA_NUM_THREADS)
    assert rc == 0
    cli = json.loads(capsys.readouterr().out.strip().splitlines()[-1])
    assert list(cli) == list(s)
    for k in s:
        if k != "seconds":
            assert cli[k] == json.loads(json.dumps(s[k], default=float)), k
    a, b = _arrays(tmp_path / "a.h5"), _arrays(tmp_path / "b.h5")
    assert a.keys() == b.keys() and all(np.array_equal(a[k], b[k]) for k in a)
