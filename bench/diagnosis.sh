#!/usr/bin/env bash
# How far a fit can trust a diagnosis cell (issue 35): for each config, the seed scatter of tau at its base
# parameters, the share of settled replays over a Latin-hypercube sample of the default free ranges, and the wall
# time per evaluation (one locus at every sigma_sh of the thesis plans: 400 / 800 / 1600 / 3200 Pa after 4 kPa).
# A replay that does not settle within the config's travel limit is replayed with the limit times SETTLE_FACTOR,
# as calibrate and diagnose do (--settle-travel-factor; the stage ends on travel, so that is the same run
# continued). docs/validation.md records what it printed.
# Usage: bench/diagnosis.sh [SEEDS] [LHS_POINTS] [OUT_DIR] [CONFIG...]
#   defaults: 5 seeds, 8 points, out/diagnosis-bench, data/configs/trusted.ini, tiny.ini, fast.ini,
#   data/liggghts/model.ini
# Environment: RSTDEM (the binary; default build/pipeline/rstdem), THREADS (engine threads per replay, default 2),
# SETTLE_FACTOR (default 3).
set -euo pipefail
repo=$(cd "$(dirname "$0")/.." && pwd)
seeds=${1:-5}
points=${2:-8}
out=$(realpath -m "${3:-$repo/out/diagnosis-bench}")
shift $(( $# < 3 ? $# : 3 ))
configs=("$@")
[ ${#configs[@]} -gt 0 ] || configs=("$repo/data/configs/trusted.ini" "$repo/data/configs/tiny.ini" "$repo/data/configs/fast.ini" "$repo/data/liggghts/model.ini")
rstdem=${RSTDEM:-$repo/build/pipeline/rstdem}
threads=${THREADS:-2}
factor=${SETTLE_FACTOR:-3}
mkdir -p "$out"
plan=$out/plan.ini
printf '[plan]\nname = bench\nsigma_pre_Pa = 4000\nsigma_sh_Pa = 400 800 1600 3200\n' > "$plan"

# tau_sh per sigma_sh (ascending; "nan" where excluded) and whether the preshear settled
read_replay() { python3 "$repo/bench/replay_tau.py" "$1"; }
levels = sorted(float(r["sigma_sh_Pa"]) for r in qc)
steady = all("preshear did not reach steady state" not in (r.get("reason") or "") for r in qc)
vals = [min(tau.items(), key=lambda kv: abs(kv[0] - s))[1] if tau and min(abs(k - s) for k in tau) < 0.05 * s else "nan" for s in levels]
print(" ".join(vals) if qc else "-", "settled" if steady and tau else "unsettled")
EOF
}

# the config's preshear travel limit [m] (following based_on; the engine default 0.03 m when no file sets it)
travel_limit() {
  python3 - "$1" <<'EOF'
import configparser, os, sys
def limit(path):
    cp = configparser.ConfigParser(inline_comment_prefixes=("#",))
    cp.read_string("[top]\n" + open(path).read())
    if cp.has_option("procedure", "preshear_max_displacement_m"):
        return cp.get("procedure", "preshear_max_displacement_m")
    if cp.has_option("top", "based_on"):
        return limit(os.path.join(os.path.dirname(path), cp.get("top", "based_on")))
    return "0.03"
print(limit(sys.argv[1]))
EOF
}

# replays into D at the config's limit and, when it did not settle, into D.longer at the limit x factor; prints
# read_replay's line, with "(rerun at X m)" after a rerun
replay_adaptive() {
  local cfg=$1 d=$2 r longer
  shift 2
  "$rstdem" replay --config "$cfg" --threads "$threads" "$@" --test "$plan" --out "$d" > "$d.log" 2>&1 || true
  r=$(read_replay "$d" 2>/dev/null || echo "- failed")
  if [[ $r == *" unsettled" ]]; then
    longer=$(python3 -c "print('%.6g' % ($(travel_limit "$cfg") * $factor))")
    "$rstdem" replay --config "$cfg" --threads "$threads" "$@" --procedure.preshear_max_displacement_m "$longer" \
      --test "$plan" --out "$d.longer" > "$d.longer.log" 2>&1 || true
    r="$(read_replay "$d.longer" 2>/dev/null || echo "- failed") (rerun at $longer m)"
  fi
  echo "$r"
}

for cfg in "${configs[@]}"; do
  name=$(basename "$cfg" .ini)
  mkdir -p "$out/$name"
  echo "== $name ($cfg), travel limit $(travel_limit "$cfg") m"
  # 1. seed scatter at the base parameters
  taus=()
  t0=$(date +%s.%N)
  for s in $(seq 1 "$seeds"); do
    taus+=("$(replay_adaptive "$cfg" "$out/$name/seed$s" --simulation.seed "$s" | sed 's/ (rerun.*//')")
  done
  t1=$(date +%s.%N)
  printf '%s\n' "${taus[@]}" | python3 -c '
import math, sys, statistics as st
rows = [l.split() for l in sys.stdin if l.strip()]
vals = [[float(x) for x in r[:-1]] for r in rows if r[0] != "-"]
print("  seeds %d, settled %d" % (len(rows), sum(r[-1] == "settled" for r in rows)))
for k, s in enumerate((400, 800, 1600, 3200)):
    v = [x[k] for x in vals if len(x) > k and not math.isnan(x[k])]
    if len(v) > 1:
        print("  sigma_sh %4d Pa: tau %.0f +- %.0f Pa (%.1f %%, %d seeds)" % (s, st.mean(v), st.stdev(v), 100 * st.stdev(v) / st.mean(v), len(v)))
'
  echo "  wall time per evaluation: $(python3 -c "print('%.1f s' % (($t1 - $t0) / $seeds))") ($threads threads)"
  # 2. settled share over a Latin-hypercube sample of the default ranges (friction 0.1-0.9, surface energy
  #    0.05-4 J/m2 real), a fixed seed so that the sample is the same every run
  python3 - "$points" > "$out/$name.lhs" <<'EOF'
import random, sys
n = int(sys.argv[1]); rng = random.Random(12345)
a = [(i + rng.random()) / n for i in range(n)]; b = [(i + rng.random()) / n for i in range(n)]
rng.shuffle(b)
for u, v in zip(a, b):
    print("%.4f %.4f" % (0.1 + 0.8 * u, 0.05 * (4 / 0.05) ** v))
EOF
  settled=0
  rerun=0
  while read -r mu gamma; do
    r=$(replay_adaptive "$cfg" "$out/$name/lhs_${mu}_$gamma" --material.static_friction "$mu" --material.surface_energy_J_m2 "$gamma")
    echo "  mu $mu gamma $gamma J/m2: $r"
    if [[ $r == *" settled"* ]]; then settled=$((settled + 1)); fi
    if [[ $r == *" settled (rerun"* ]]; then rerun=$((rerun + 1)); fi
  done < "$out/$name.lhs"
  echo "  settled over the sample: $settled of $points ($rerun of them only with the longer travel limit)"
done
