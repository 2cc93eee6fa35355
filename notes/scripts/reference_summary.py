#!/usr/bin/env python3
"""Summarise notes/scripts/reference_edmd.sh output.

Usage: reference_summary.py OUT [OUT ...]

Per volume fraction: the median (and maximum) rate of our hard mode and of
each reference variant, the median (min-max) of our per-round ratio to each
variant, and to the faster reference variant of the same round. The machine's
speed drifts by up to 2x within minutes, so only the paired ratios mean much.
"""
import collections
import statistics as st
import sys

rounds = collections.defaultdict(dict)
for path in sys.argv[1:]:
    for line in open(path):
        f = line.split()
        # round R nu NU WHO RATE ...
        rounds[(path, f[1], f[3])][f[4]] = float(f[5])

for nu in sorted({key[2] for key in rounds}, key=float):
    rs = [d for key, d in rounds.items() if key[2] == nu]
    refs = sorted({k for d in rs for k in d if k.startswith("ref_")})
    ours = sorted({k for d in rs for k in d if not k.startswith("ref_")})
    print(f"nu = {nu}: {len(rs)} rounds")
    for k in refs:
        rate = [d[k] for d in rs if k in d]
        print(f"  {k}: median {st.median(rate):.3e} (max {max(rate):.3e})")
    for o in ours:
        mine = [d for d in rs if o in d]
        rate = [d[o] for d in mine]
        line = f"  {o}: median {st.median(rate):.3e} (max {max(rate):.3e})"
        for k in refs:
            ratio = [d[o] / d[k] for d in mine if k in d]
            line += f"; / {k} {st.median(ratio):.3f} ({min(ratio):.3f}-{max(ratio):.3f})"
        best = [d[o] / max(d[k] for k in refs if k in d) for d in mine]
        line += f"; / faster reference of the round {st.median(best):.3f} ({min(best):.3f}-{max(best):.3f})"
        print(line)
