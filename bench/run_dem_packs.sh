#!/usr/bin/env bash
# The physics runs of docs/dem-packing.md: cohesive packings at P* = 1 (default ladder
# 0.01, 0.03, 0.1, 0.3, 1), aspect 2, for several seeds and sizes, one thread each.
# Usage: bench/run_dem_packs.sh OUTDIR "N1 N2 ..." "SEED1 SEED2 ..."
set -euo pipefail
out=${1:-runs/pw}; sizes=${2:-6300}; seeds=${3:-"1 2 3"}
mkdir -p "$out"
for n in $sizes; do
  for s in $seeds; do
    python -m dem pack --n "$n" --seed "$s" --aspect 2 --threads 1 --out "$out/n${n}_s${s}.h5" --json \
      | tail -1 > "$out/n${n}_s${s}.json"
  done
done
python - "$out" <<'PY'
import json, sys, glob, numpy as np
rows = [json.load(open(f)) | {"file": f} for f in sorted(glob.glob(sys.argv[1] + "/n*_s*.json"))]
for r in rows:
    print(f"{r['file']}: n={r['n']} phi={r['phi']:.4f} z={r['z']:.3f} z_nr={r['z_nonrattler']:.3f} "
          f"rattlers={r['rattler_fraction']:.3f} P*={r['pressure']:.5f} maxF={r['max_force_imbalance']:.1e} "
          f"steps={r['steps']} {r['seconds']:.0f}s converged={r.get('converged')}")
PY
