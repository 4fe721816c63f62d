#!/usr/bin/env bash
# The shear band of each shipped config (docs/replay.md "Shear band", docs/validation.md): one replay of a yield-locus
# point per config, its band's centre and width in mean diameters, the bed height, and whether the band fits inside.
# Usage: bench/shear_band.sh [OUT=out/shear_band] [CONFIG...]   (default: tiny.ini, fast.ini, liggghts/model.ini, trusted.ini)
set -euo pipefail
repo=$(cd "$(dirname "$0")/.." && pwd)
out=${1:-out/shear_band}; shift || true
configs=("$@")
[ ${#configs[@]} -eq 0 ] && configs=("$repo/data/configs/tiny.ini" "$repo/data/configs/fast.ini" "$repo/data/liggghts/model.ini" "$repo/data/configs/trusted.ini")
rstdem=${RSTDEM:-$repo/build/pipeline/rstdem}
mkdir -p "$out"
cat > "$out/plan.ini" <<PLAN
[plan]
name = band
sigma_pre_Pa = 4000
sigma_sh_Pa = 1600 3200
PLAN
printf "%-28s %8s %9s %9s %9s %6s %8s\n" config particles bed_d centre_d width_d fits wall_s
for c in "${configs[@]}"; do
  name=$(basename "$(dirname "$c")")_$(basename "$c" .ini)
  t0=$(date +%s.%N)
  "$rstdem" replay --config "$c" --test "$out/plan.ini" --out "$out/$name" -q > "$out/$name.log"
  t1=$(date +%s.%N)
  python3 - "$out/$name/summary.json" "$name" "$(echo "$t1 - $t0" | bc)" "$(grep -o 'particles [0-9]*' "$out/$name.log" | head -1 | cut -d' ' -f2)" <<'PY'
import json, sys
s = json.load(open(sys.argv[1]))
for b in s["shear_bands"]:
    print("%-28s %8s %9.1f %9.1f %9.1f %6s %8.0f" % (sys.argv[2] + " " + b["test_id"].split("_")[-2], sys.argv[4],
          b["bed_height_d"], b["centre_d"], b["width_d"], "yes" if b["fits_in_bed"] else "no", float(sys.argv[3])))
PY
done
