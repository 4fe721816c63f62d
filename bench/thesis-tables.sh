#!/usr/bin/env bash
# The thesis' own EDEM results (Kalpoe 2024, Tables 4.4, 4.5, 4.7/4.9 and the section 4.3.1 trends) replayed on the
# quarter cell: rstdem's tau beside the thesis', with the seed scatter. docs/validation.md has the table it prints.
# Usage: bench/thesis-tables.sh [SEEDS] [OUT_DIR] [CASES]   (default 3 seeds, out/thesis-tables, all cases)
#   CASES: a regular expression on the case names below (e.g. 'reference', 'trend_mu' or '^dt_'; the 10 % of
#   Table 4.4 is the reference case)
# Environment: RSTDEM (the binary; default build/pipeline/rstdem), THREADS (default 2).
set -euo pipefail
repo=$(cd "$(dirname "$0")/.." && pwd)
seeds=${1:-3}
out=$(realpath -m "${2:-$repo/out/thesis-tables}")
filter=${3:-.}
rstdem=${RSTDEM:-$repo/build/pipeline/rstdem}
threads=${THREADS:-2}
cfg=$repo/data/configs
plans=$repo/data/plans
mkdir -p "$out"

# name | config | plan | extra overrides | thesis tau at each sigma_sh of the plan (Pa) | source
cases=(
  "reference|$cfg/thesis-reference-case.ini|$plans/thesis-reference-case.ini||3505|Table 4.5 (+-147 Pa, 95 %)"
  "set_0.5h|$cfg/thesis-0.5h-set.ini|$plans/thesis-calibration-points.ini||3600 5000|Tables 4.7/4.9"
  "set_1h|$cfg/thesis-1h-set.ini|$plans/thesis-calibration-points.ini||4200 5800|Tables 4.7/4.9"
  "trend_mu_0.1|$cfg/thesis-reference-case.ini|$plans/thesis-reference-case.ini|--material.static_friction 0.1|3000|Fig 4.7 (read off, about)"
  "trend_mu_1.0|$cfg/thesis-reference-case.ini|$plans/thesis-reference-case.ini|--material.static_friction 1.0|7000|Fig 4.7 (read off, about)"
  "trend_gamma_1|$cfg/thesis-reference-case.ini|$plans/thesis-reference-case.ini|--material.surface_energy_J_m2 0.142857|4000|Fig 4.7 (read off, about)"
  "trend_gamma_100|$cfg/thesis-reference-case.ini|$plans/thesis-reference-case.ini|--material.surface_energy_J_m2 14.285714|5500|Fig 4.7 (read off, about)"
  # the pull-off force's ends, 0.0005 and 0.05 N at model scale (x 1/s^2 = 1/49 real, as the reference's -0.01 N)
  "trend_f0_0.0005|$cfg/thesis-reference-case.ini|$plans/thesis-reference-case.ini|--material.pull_off_force_N -1.0204082e-5|4500|section 4.3.1 (about)"
  "trend_f0_0.05|$cfg/thesis-reference-case.ini|$plans/thesis-reference-case.ini|--material.pull_off_force_N -1.0204082e-3|4700|section 4.3.1 (about)"
  # Table 4.4: the reference case at 5-50 % of the Rayleigh time (one EDEM trial each)
  "dt_5|$cfg/thesis-reference-case.ini|$plans/thesis-reference-case.ini|--simulation.rayleigh_fraction 0.05|2910|Table 4.4 (1 trial)"
  "dt_7.5|$cfg/thesis-reference-case.ini|$plans/thesis-reference-case.ini|--simulation.rayleigh_fraction 0.075|2857|Table 4.4 (1 trial)"
  "dt_15|$cfg/thesis-reference-case.ini|$plans/thesis-reference-case.ini|--simulation.rayleigh_fraction 0.15|3231|Table 4.4 (1 trial)"
  "dt_20|$cfg/thesis-reference-case.ini|$plans/thesis-reference-case.ini|--simulation.rayleigh_fraction 0.2|3109|Table 4.4 (1 trial)"
  "dt_30|$cfg/thesis-reference-case.ini|$plans/thesis-reference-case.ini|--simulation.rayleigh_fraction 0.3|3086|Table 4.4 (1 trial)"
  "dt_40|$cfg/thesis-reference-case.ini|$plans/thesis-reference-case.ini|--simulation.rayleigh_fraction 0.4|3501|Table 4.4 (1 trial)"
  "dt_50|$cfg/thesis-reference-case.ini|$plans/thesis-reference-case.ini|--simulation.rayleigh_fraction 0.5|1751|Table 4.4 (1 trial)"
)

tau_of() {  # a replay folder -> tau_sh at each sigma_sh of the plan (ascending), "nan" where the analysis excluded it
  python3 "$repo/bench/replay_tau.py" "$1" | sed 's/ [a-z]*settled$//'
}

printf '%-16s %-28s %-24s %-22s %s\n' case "rstdem tau_sh (Pa), seeds" "mean +- sd" thesis source
for c in "${cases[@]}"; do
  IFS='|' read -r name config plan extra thesis source <<<"$c"
  [[ "$name" =~ $filter ]] || continue
  all=()
  for s in $(seq 1 "$seeds"); do
    dir=$out/$name/seed$s
    if [ ! -f "$dir/summary.json" ]; then
      # shellcheck disable=SC2086
      "$rstdem" replay --config "$config" --test "$plan" --out "$dir" --quiet --threads "$threads" --simulation.seed "$s" $extra \
        > "$out/$name.seed$s.log" 2>&1 || { echo "$name seed $s failed: $out/$name.seed$s.log" >&2; continue; }
    fi
    all+=("$(tau_of "$dir")")
  done
  stats=$(printf '%s\n' "${all[@]}" | python3 -c 'import sys,statistics as st
rows=[l.split() for l in sys.stdin if l.strip()]
cols=[[float(v) for v in c if v != "nan"] for c in zip(*rows)]
print("  ".join(("%.0f +- %.0f (n %d)" % (st.mean(c), st.stdev(c) if len(c) > 1 else 0, len(c))) if c else "all excluded" for c in cols))')
  printf '%-16s %-28s %-24s %-22s %s\n' "$name" "$(printf '%s; ' "${all[@]}")" "$stats" "$thesis" "$source"
done
