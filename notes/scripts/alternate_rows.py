#!/usr/bin/env python3
"""alternate_rows.py OUT: summary of alternate_rows.sh output. Per binary:
the median cost (ns per particle per t_f, the row's fifth column) and the
median, least and largest ratio of its cost to the first binary's in the
same round."""
import collections
import statistics
import sys

rounds = collections.defaultdict(dict)
order = []
for line in open(sys.argv[1]):
    words = line.split()
    if len(words) < 3 or not line.count("|"):
        continue
    cells = [c.strip() for c in line.split("|")]
    name, k = words[0], int(words[1])
    rounds[k][name] = float(cells[5])
    if name not in order:
        order.append(name)
base = order[0]
for name in order:
    costs = [r[name] for r in rounds.values() if name in r]
    ratios = [r[name] / r[base] for r in rounds.values() if name in r and base in r]
    print(f"{name}: median cost {statistics.median(costs):.1f}, over {base}: "
          f"median {statistics.median(ratios):.3f} ({min(ratios):.3f}-{max(ratios):.3f}), "
          f"{len(ratios)} rounds")
