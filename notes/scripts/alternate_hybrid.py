#!/usr/bin/env python3
"""alternate_hybrid.py OUT: per (nu, T*, mode) and build, the range and
median over the runs of the cost over hard mode in the same process (the
tables' ratio of sums)."""
import collections
import statistics
import sys

data = collections.defaultdict(list)
build = None
for line in open(sys.argv[1]):
    if line.startswith("=="):
        build = line.split()[1]
        continue
    if not line.startswith("|"):
        continue
    cells = [c.strip() for c in line.strip().strip("|").split("|")]
    if len(cells) < 7 or cells[3] not in ("hard", "exact", "resolved"):
        continue
    try:
        data[(cells[1], cells[2], cells[3], build)].append(float(cells[6]))
    except ValueError:
        continue
builds = sorted({k[3] for k in data})
for key in sorted({k[:3] for k in data}):
    row = f"{key[0]:>4} {key[1]:>5} {key[2]:>9}"
    for b in builds:
        v = data.get(key + (b,), [])
        if v:
            row += f" | {b}: {min(v):.2f}-{max(v):.2f} (median {statistics.median(v):.2f})"
    print(row)
