#!/usr/bin/env python3
"""Alternated hard-mode speed runs of several event_speed binaries.

Usage: alternate.py ROUNDS N NU BINARY [BINARY ...]

Each round runs every binary once (`--child --sizes N --densities NU
--calendars lazy --melt 10 --measure 8`), in forward order on even rounds and
reversed on odd ones, and reads the collisions/s column. Prints, per binary,
the median and the maximum rate and the median (min-max) of its per-round
ratio to the first binary. The machine's speed drifts by up to 2x over
minutes, so only ratios taken within a round mean much.
"""
import statistics
import subprocess
import sys

rounds, n, nu = int(sys.argv[1]), sys.argv[2], sys.argv[3]
binaries = sys.argv[4:]
rates = [[] for _ in binaries]
args = ["--child", "--sizes", n, "--densities", nu, "--calendars", "lazy",
        "--melt", "10", "--measure", "8"]
for r in range(rounds):
    order = range(len(binaries)) if r % 2 == 0 else reversed(range(len(binaries)))
    for k in order:
        row = subprocess.run(binaries[k].split() + args, capture_output=True,
                             text=True, check=True).stdout
        rates[k].append(float(row.split("|")[4]))
for k, b in enumerate(binaries):
    ratio = [x / y for x, y in zip(rates[k], rates[0])]
    print(f"{b:40s} median {statistics.median(rates[k]):.3e}  max {max(rates[k]):.3e}  "
          f"paired/first {statistics.median(ratio):.3f} ({min(ratio):.2f}-{max(ratio):.2f})")
