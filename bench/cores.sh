#!/usr/bin/env bash
# Are the two CPUs real cores? Runs a square-root loop (the DEM force loop's bottleneck) alone, then two copies
# side by side, and prints the wall times: about equal means two cores; about 2x means one core shared (SMT or a
# busy host). Usage: bench/cores.sh   (needs gcc; builds into a temporary folder)
set -euo pipefail
dir=$(mktemp -d)
trap 'rm -rf "$dir"' EXIT
cat > "$dir/sqrt_loop.c" <<'C'
#include <math.h>
#include <stdio.h>
#include <time.h>
int main(void) {
  struct timespec a, b;
  clock_gettime(CLOCK_MONOTONIC, &a);
  double x[8] = {1.1, 1.2, 1.3, 1.4, 1.5, 1.6, 1.7, 1.8}, s = 0;
  for (long i = 0; i < 100000000; ++i)
    for (int k = 0; k < 8; ++k) x[k] = sqrt(x[k] * 1.0000001 + 0.5);
  for (int k = 0; k < 8; ++k) s += x[k];
  clock_gettime(CLOCK_MONOTONIC, &b);
  printf("%.3f s (checksum %g)\n", (double)(b.tv_sec - a.tv_sec) + 1e-9 * (double)(b.tv_nsec - a.tv_nsec), s);
  return 0;
}
C
gcc -O2 -o "$dir/sqrt_loop" "$dir/sqrt_loop.c" -lm
echo "alone:        $("$dir/sqrt_loop")"
"$dir/sqrt_loop" > "$dir/a" & "$dir/sqrt_loop" > "$dir/b"; wait
echo "side by side: $(cat "$dir/a") and $(cat "$dir/b")"
