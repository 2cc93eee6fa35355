#!/bin/bash
# alternate_rows.sh ROUNDS OUT "ARGS" BINARY...: runs `BINARY --child
# --hybrid ARGS` (one table row of `event_speed`) for every binary in turn,
# ROUNDS times, and appends "BINARY ROUND ROW" lines to OUT; summarise with
# alternate_rows.py OUT (per binary: the median of its cost over the first
# binary's in the same round).
r=$1; out=$2; args=$3; shift 3
: > "$out"
for k in $(seq 1 "$r"); do
  for bin in "$@"; do
    # shellcheck disable=SC2086
    row=$("$bin" --child --hybrid $args 2>/dev/null | grep '^|' | tail -1)
    echo "$(basename "$bin") $k $row" >> "$out"
  done
done
