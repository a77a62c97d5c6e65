"""Stage ``fit``: the reduced Cosserat medium fitted to the DEM dispersions (compare.fit)."""
from __future__ import annotations

from powderwaves.errors import InputError


def compute_fit(entry, dispersions: list, moduli_file: str) -> dict:
    """A fit that cannot be made (no finite branch point) is recorded as such, not fatal."""
    from compare.fit import CosseratFit
    from powderwaves.files import dumps, write_text_atomic

    p = entry.params
    try:
        f = CosseratFit(free=p["free"], n_boot=p["n_boot"], seed=0).compute(dispersions, moduli_file)
    except InputError as e:
        return {"error": str(e)}
    d = f.as_dict()
    write_text_atomic(entry.path("fit.json"), dumps(d) + "\n")
    return {"file": "fit.json", "fit": d}
