#!/bin/bash
# The three-sample dispersion/fit/contrast study of docs/compare-fit-contrast.md.
#   bench/run_phys_samples.sh BASE 1,2,3 [DATA]    (DATA default .: DATA/n6300_sS.h5)
# Per sample S: BASE/sS/{moduli.json, dx, dy, waves.h5, fit, fit_x, fit_y, contrast}; then the
# pooled fits BASE/pool<SS>/{x,y,xy,xy_ab,x_ab,xy_aJ,xy_LT} on the mean moduli record
# BASE/moduli_mean_<SS>.json. Each command is timed (/usr/bin/time -v into *.time). Run from
# the repository root with PYTHONPATH set; one Numba thread.
set -e
BASE=$1; SS=$2; DATA=${3:-.}
export MPLBACKEND=Agg NUMBA_NUM_THREADS=1
PY=${PY:-python}
T="/usr/bin/time -v"
for S in $(echo $SS | tr , ' '); do
  P=$DATA/n6300_s$S.h5; D=$BASE/s$S; mkdir -p $D
  $T $PY -m dem moduli $P --out $D/moduli.json --json > $D/moduli.log 2> $D/moduli.time
  for dr in x y; do
    $T $PY -m compare dispersion $P --method time --direction $dr --kmax 2 --moduli $D/moduli.json --out $D/d$dr --json > $D/d$dr.log 2> $D/d$dr.time
  done
  $T $PY -m dem waves $P --polarization P,S --omega ${OMEGAS:-0.05,0.1,0.25,0.5,1,2,4.7,8} --out $D/waves.h5 --json > $D/waves.log 2> $D/waves.time
  $T $PY -m compare fit $D/dx/dispersion.json $D/dy/dispersion.json --moduli $D/moduli.json --free alpha --out $D/fit --json > $D/fit.log 2> $D/fit.time
  for dr in x y; do
    $PY -m compare fit $D/d$dr/dispersion.json --moduli $D/moduli.json --free alpha --n-boot 0 --out $D/fit_$dr --json > /dev/null
  done
  $T $PY -m compare contrast $D/waves.h5 --moduli $D/moduli.json --fit $D/fit/fit.json --out $D/contrast --json > $D/contrast.log 2> $D/contrast.time
done
tag=$(echo $SS | tr -d ,)
$PY - $BASE $SS <<'PYEOF'
import json, sys
base, S = sys.argv[1], sys.argv[2].split(",")
ms = [json.load(open(f"{base}/s{s}/moduli.json")) for s in S]
out = dict(ms[0])
for key, v in ms[0].items():
    if isinstance(v, (int, float)) and not isinstance(v, bool):
        out[key] = sum(m[key] for m in ms) / len(ms)
        if isinstance(v, int):
            out[key] = int(round(out[key]))
out["source"] = "mean of " + ", ".join(m["source"] for m in ms)
json.dump(out, open(f"{base}/moduli_mean_{''.join(S)}.json", "w"))
PYEOF
M=$BASE/moduli_mean_$tag.json; mkdir -p $BASE/pool$tag
X=""; Y=""
for S in $(echo $SS | tr , ' '); do X="$X $BASE/s$S/dx/dispersion.json"; Y="$Y $BASE/s$S/dy/dispersion.json"; done
$PY -m compare fit $X --moduli $M --free alpha --out $BASE/pool$tag/x --json > /dev/null
$PY -m compare fit $Y --moduli $M --free alpha --out $BASE/pool$tag/y --json > /dev/null
$PY -m compare fit $X $Y --moduli $M --free alpha --out $BASE/pool$tag/xy --json > /dev/null
$PY -m compare fit $X $Y --moduli $M --free alpha,beta --out $BASE/pool$tag/xy_ab --json > /dev/null
$PY -m compare fit $X --moduli $M --free alpha,beta --out $BASE/pool$tag/x_ab --json > /dev/null
$PY -m compare fit $X $Y --moduli $M --free alpha,J --out $BASE/pool$tag/xy_aJ --json > /dev/null
$PY -m compare fit $X $Y --moduli $M --free alpha --branches L,T --out $BASE/pool$tag/xy_LT --json > /dev/null
$PY bench/phys_tables.py $BASE $SS
