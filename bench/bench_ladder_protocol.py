"""One assembly with protocol overrides, one JSON line: the figures of the ladder comparisons in
docs/dem-packing.md (Φ, z, z_nonrattler, contactless and single-contact fractions, |σ_xy|/P,
aspect, steps per stage, wall time).

    python bench/bench_ladder_protocol.py '{"n": 400, "seed": 1, "drag_spares_free": false, "cell_damping": 2.0}'

The JSON argument is a dict of dem.params.AssemblyParams fields (the rest take their defaults).
"""
import json
import sys
import time

from dem import measure
from dem.assemble import assemble
from dem.params import AssemblyParams


def main(argv):
    kw = json.loads(argv[1])
    t = time.perf_counter()
    final, ladder, info = assemble(AssemblyParams(**kw))
    s = measure.summary(final)
    rungs = [h for h in info["history"] if h.get("stage") == "ladder"]
    agg = next(h for h in info["history"] if h.get("stage") == "aggregate")
    print(json.dumps(dict(kw=kw, phi=round(s["phi"], 4), z=round(s["z"], 3), zb=round(s["z_nonrattler"], 3),
                          c0=s["contactless_fraction"], c1=s["single_contact_fraction"],
                          sxy=s["stress_xy"] / s["pressure"], aspect=round(s["aspect"], 3), steps=info["steps"],
                          agg_steps=agg["steps"], rung_steps=[h["steps"] for h in rungs],
                          conv=[h["converged"] for h in rungs], wall=round(time.perf_counter() - t, 1))))


if __name__ == "__main__":
    main(sys.argv)
