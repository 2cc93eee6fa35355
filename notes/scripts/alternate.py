#!/usr/bin/env python3
"""Alternated hard-mode speed runs of several event_speed binaries.

Usage: alternate.py [--melt M] [--measure K] ROUNDS N NU BINARY [BINARY ...]

Each round runs every binary once (`--child --sizes N --densities NU
--calendars lazy --melt M --measure K`, default M = 10, K = 8; session 11's
runs, matched to the reference code's windows, used 20 and 16), in forward
order on even rounds and
reversed on odd ones, and reads the collisions/s column. Prints, per binary,
the median and the maximum rate and the median (min-max) of its per-round
ratio to the first binary. The machine's speed drifts by up to 2x over
minutes, so only ratios taken within a round mean much.
"""
import statistics
import subprocess
import sys

argv = sys.argv[1:]
melt, measure = "10", "8"
while argv and argv[0] in ("--melt", "--measure"):
    if argv[0] == "--melt":
        melt = argv[1]
    else:
        measure = argv[1]
    argv = argv[2:]
rounds, n, nu = int(argv[0]), argv[1], argv[2]
binaries = argv[3:]
rates = [[] for _ in binaries]
args = ["--child", "--sizes", n, "--densities", nu, "--calendars", "lazy",
        "--melt", melt, "--measure", measure]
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
