#!/bin/bash
# instructions.sh BINARY NU: hard-mode instructions per collision at N = 32 000
# (callgrind, deterministic whatever the load): the run with 4 collisions per
# particle timed minus the run with none, over 64 000 collisions.
b=$1; nu=$2
count() {
  valgrind --tool=callgrind --callgrind-out-file=/dev/null "$b" --child --sizes 32000 \
    --densities "$nu" --calendars lazy --melt 6 --measure "$1" 2>&1 |
    awk '/I +refs/ {gsub(/,/, "", $4); print $4}'
}
a=$(count 0); c=$(count 4)
echo "$b nu=$nu $(( (c - a) / 64000 )) instructions per collision"
