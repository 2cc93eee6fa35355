#!/bin/bash
# reference_edmd.sh ROUNDS OURS OUT [N]
#   OURS may list several event_speed binaries, space-separated and quoted;
#   each is labelled by its file name ("ours" if only one is given).
#
# Hard mode against Smallenburg's reference event-driven code (EDMD,
# github.com/FSmallenburg/EDMD, commit 65a9972; Eur. Phys. J. E 45, 22,
# 2022), run in turn on the same machine: each round runs the reference's
# best variants and then our `event_speed` binary OURS at nu = 0.1, 0.3 and
# 0.45, and appends one line per run to OUT
# ("round R nu NU WHO collisions/s load L"). Summarise with
# notes/scripts/reference_summary.py OUT.
#
# The reference is not part of softgran. REF_DIR (default
# /work/scratch/edmd/build) must hold its variants built with their own
# Makefiles (gcc -Wall -Ofast -funroll-loops -march=native), as
# REF_DIR/Cell/md and REF_DIR/Single/md, each changed only to take
# "packfrac N melttime measuretime" on the command line, to start from FCC
# with the thermostat off, and to time the stretch after melttime (wall
# clock) and print "BENCH coll C wall W ... z Z" for it; see
# notes/event_speed.md, session 11.
#
# Matched windows: the reference's collision counter over N is 10 (melt) and
# 8 (timed) per particle, i.e. 20 and 16 collisions in which each particle
# takes part, which is what our --melt 20 --measure 16 count. Reduced times
# for that: 20/omega and 16/omega with omega the Enskog collision rate from
# the KLM z; at nu = 0.45 the melt is 0.90 (the FCC start collides more
# slowly than the fluid; calibrated on the counter). Both codes start from
# FCC at nu = 0.45; ours starts from random placement below.
#
# Overrides (environment): NUS (volume fractions, default "0.1 0.3 0.45"),
# OURS_MELT (default 20), REF_MELT (reference melt time for every listed nu,
# default the table below). Session 11's fully melted run at nu = 0.45:
#   NUS=0.45 OURS_MELT=84 REF_MELT=3.0 reference_edmd.sh 16 BIN OUT
set -eu
rounds=$1; ours=$2; out=$3; n=${4:-32000}
ref=${REF_DIR:-/work/scratch/edmd/build}
declare -A TMELT=([0.1]=11.33 [0.3]=1.98 [0.45]=0.90)
declare -A TMEAS=([0.1]=9.06 [0.3]=1.584 [0.45]=0.5625)
declare -A VARIANTS=([0.1]="Cell" [0.3]="Cell Single" [0.45]="Single")
work=$(mktemp -d)
trap 'rm -rf "$work"' EXIT
nus=${NUS:-0.1 0.3 0.45}
ours_melt=${OURS_MELT:-20}
for r in $(seq 1 "$rounds"); do
  for nu in $nus; do
    for v in ${VARIANTS[$nu]}; do
      # The reference writes its own output files into the working directory.
      rate=$(cd "$work" && "$ref/$v/md" "$nu" "$n" "${REF_MELT:-${TMELT[$nu]}}" "${TMEAS[$nu]}" |
        awk '/^BENCH /{for(i=2;i<NF;i+=2){if($i=="coll")c=$(i+1); if($i=="wall")w=$(i+1)}; printf "%.4e", c/w}')
      echo "round $r nu $nu ref_$v $rate load $(cut -d' ' -f1 /proc/loadavg)" >> "$out"
    done
    for b in $ours; do
      label=ours
      [ "$b" = "$ours" ] || label=$(basename "$b")
      rate=$("$b" --child --sizes "$n" --densities "$nu" --calendars lazy --melt "$ours_melt" --measure 16 2>&1 |
        awk -F'|' '/LazyHeap/{gsub(/ /,"",$5); print $5}')
      echo "round $r nu $nu $label $rate load $(cut -d' ' -f1 /proc/loadavg)" >> "$out"
    done
  done
done
