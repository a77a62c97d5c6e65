"""Stage ``packing``: one sample's packing (dem.assemble), resumed from its checkpoint."""
from __future__ import annotations

import os


def compute_packing(entry) -> dict:
    """The packing of one sample (:func:`dem.pack`), resumed from its checkpoint if one is there."""
    from dem.io import checkpoint_path
    from dem.packing import pack
    from dem.params import SECTIONS

    p = entry.params
    cp, sp, ap = (SECTIONS[s](**p[s]) for s in ("contact", "sizes", "assembly"))
    out = entry.path("packing.h5")
    resume = os.path.exists(checkpoint_path(out))
    s = pack(ap, cp, sp, out=out, resume=resume, desc=f"pack sample {ap.seed}")
    s["resumed"] = resume
    s["converged"] = bool(s["converged"] and s["aggregation_one_cluster"] and s["aggregation_static"])
    return {"file": "packing.h5", "summary": s}
