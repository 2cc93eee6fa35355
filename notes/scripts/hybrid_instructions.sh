#!/bin/bash
# hybrid_instructions.sh BINARY NU TSTAR MODE [N]: instructions of the event
# loop (`run_until`, inclusive: set-up and melt excluded) of one
# `event_speed --child --hybrid` table row (MODE: hard, resolved, exact or stepped;
# N default 32 000), counted by callgrind: deterministic whatever the load.
b=$1; nu=$2; t=$3; mode=$4; n=${5:-32000}
valgrind --tool=callgrind --toggle-collect='*run_until*' --callgrind-out-file=/dev/null \
  "$b" --child --hybrid --sizes "$n" --densities "$nu" --t-stars "$t" --modes "$mode" 2>&1 |
  awk -v b="$b" -v nu="$nu" -v t="$t" -v m="$mode" -v n="$n" \
    '/Collected/ {gsub(/,/, "", $4); print b, "N=" n, "nu=" nu, "T*=" t, m, $4, "loop instructions"}'
