#!/bin/bash
# instructions.sh BINARY NU [LL_BYTES]: hard-mode instructions per collision at
# N = 32 000 (callgrind, deterministic whatever the load): the run with 4
# collisions per particle timed minus the run with none, over 64 000
# collisions. With LL_BYTES (e.g. 524288, this AMD machine's L2) the cache is
# simulated too (8-way, 64-byte lines) and last-level misses per collision
# are printed as well.
b=$1; nu=$2; ll=${3:-}
count() {
  local sim=()
  [ -n "$ll" ] && sim=(--cache-sim=yes "--LL=$ll,8,64")
  valgrind --tool=callgrind "${sim[@]}" --callgrind-out-file=/dev/null "$b" --child --sizes 32000 \
    --densities "$nu" --calendars lazy --melt 6 --measure "$1" 2>&1 |
    awk '/I +refs/ {gsub(/,/, "", $4); i = $4} /LL misses/ {gsub(/,/, "", $4); m = $4} END {print i, (m == "" ? 0 : m)}'
}
read -r a am <<< "$(count 0)"; read -r c cm <<< "$(count 4)"
echo "$b nu=$nu $(( (c - a) / 64000 )) instructions per collision"
[ -n "$ll" ] && echo "$b nu=$nu $(awk -v x="$cm" -v y="$am" 'BEGIN {printf "%.1f", (x - y) / 64000}') last-level misses per collision (LL $ll B)"
exit 0
