#!/bin/bash
# Runs LIGGGHTS (run-peers.sh liggghts 1) and `rstdem bench shear-box` alternately, REPS times each, on the same
# shear-box case, and prints the medians per phase and the ratio rstdem / LIGGGHTS (particle-steps per second,
# wall clock, one thread each). Usage: bench/compare-peers.sh [REPS=3] [RSTDEM=build/pipeline/rstdem]
set -euo pipefail
reps=${1:-3}
here=$(cd "$(dirname "$0")" && pwd)
rstdem=${2:-$here/../build/pipeline/rstdem}
peers=${PEERS_DIR:-/work/shared/peers}
log=$(mktemp)
for r in $(seq "$reps"); do
  bash "$peers/run-peers.sh" liggghts 1 | sed 's/^/liggghts /' | tee -a "$log"
  "$rstdem" bench shear-box | sed 's/^/rstdem /' | tee -a "$log"
done
echo "uptime: $(uptime)"
python3 - "$log" <<'PY'
import re, statistics, sys
rates = {}
for line in open(sys.argv[1]):
    m = re.search(r'^liggghts .*phase (\w+): .*?, ([0-9.e+]+) particle-steps/s', line)
    if m: rates.setdefault(('liggghts', m.group(1)), []).append(float(m.group(2))); continue
    m = re.search(r'^rstdem phase (\w+): ([0-9.e+]+) particle-steps/s', line)
    if m: rates.setdefault(('rstdem', m.group(1)), []).append(float(m.group(2)))
for phase in ('settle', 'shear'):
    l, r = rates.get(('liggghts', phase), []), rates.get(('rstdem', phase), [])
    if not l or not r: print(f'{phase}: missing runs'); continue
    ml, mr = statistics.median(l), statistics.median(r)
    print(f'{phase}: liggghts median {ml:.3e} ({len(l)} runs, min {min(l):.3e} max {max(l):.3e}); '
          f'rstdem median {mr:.3e} ({len(r)} runs, min {min(r):.3e} max {max(r):.3e}); ratio {mr/ml:.2f}')
PY
rm -f "$log"
