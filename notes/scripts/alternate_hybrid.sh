#!/bin/bash
# alternate_hybrid.sh ROUNDS OUT BINARY_A BINARY_B: the hybrid-against-hard
# table (`event_speed --hybrid` at N = 32 000, nu = 0.1, 0.3, T* = 1e-8,
# 1e-6, modes hard, exact, resolved, 24 interleaved rounds inside each
# process) of two builds in turn, ROUNDS times each, into OUT; summarise
# with alternate_hybrid.py OUT.
r=$1; out=$2; a=$3; b=$4
: > "$out"
for k in $(seq 1 "$r"); do
  for bin in "$a" "$b"; do
    echo "== $(basename "$bin") $(date +%T) load $(cut -d' ' -f1-3 /proc/loadavg)" >> "$out"
    "$bin" --hybrid --sizes 32000 --densities 0.1,0.3 --t-stars 1e-8,1e-6 \
      --modes hard,exact,resolved --interleave 24 >> "$out" 2>/dev/null
  done
done
