"""Stage ``dispersion``: the spectral functions of one packing's linear network (compare.dispersion)."""
from __future__ import annotations

import os


def compute_dispersion(entry, packing_file: str) -> dict:
    import pickle

    from compare.dispersion import Dispersion
    from dem.io import read_packing

    p = entry.params
    d = Dispersion(direction=p["direction"], kmax=p["kmax"], method=p["method"],
                   broadening=p["broadening"]).compute(read_packing(packing_file))
    tmp = entry.path("dispersion.pkl.tmp")
    with open(tmp, "wb") as f:
        pickle.dump(d, f)
    os.replace(tmp, entry.path("dispersion.pkl"))
    return {"file": "dispersion.pkl", "summary": d.as_dict(maps=False)}
