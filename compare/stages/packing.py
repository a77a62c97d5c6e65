"""Stage ``packing``: one sample's packing (dem.assemble), resumed from its checkpoint."""
from __future__ import annotations

import os


def compute_packing(entry) -> dict:
    """The packing of one sample (dem.assemble), resumed from its checkpoint if one is there."""
    from dem import measure
    from dem.assemble import assemble
    from dem.commands.pack import _history_summary
    from dem.io import checkpoint_path, write_packing
    from dem.params import SECTIONS
    from powderwaves.cli import StageProgress

    p = entry.params
    cp, sp, ap = (SECTIONS[s](**p[s]) for s in ("contact", "sizes", "assembly"))
    out = entry.path("packing.h5")
    resume = os.path.exists(checkpoint_path(out))
    with StageProgress(["aggregation"] + [f"P*={x:g}" for x in ap.pressures], desc=f"pack sample {ap.seed}") as bar:
        final, ladder, info = assemble(ap, cp, sp, out=out, resume=resume, progress=bar,
                                       log=lambda h: bar.stage_done(h.get("rung", -1) + 2), keep_checkpoint=True)
    final.config = dict(final.config, history=info["history"], rebuilds=info["rebuilds"])
    write_packing(out, final, ladder)
    if os.path.exists(checkpoint_path(out)):
        os.remove(checkpoint_path(out))
    s = measure.summary(final)
    s.update(seed=ap.seed, steps=int(info["steps"]), seconds=float(info["seconds"]), resumed=resume,
             **_history_summary(info["history"]))
    s["converged"] = bool(s["converged"] and s["aggregation_one_cluster"] and s["aggregation_static"])
    return {"file": "packing.h5", "summary": s}
