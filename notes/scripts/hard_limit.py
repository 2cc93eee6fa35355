#!/usr/bin/env python3
"""Hard-limit check of Eq. 26 from a contact_time CSV (notes/contact_time.md,
"Full sweep"): measured t_c/t_f over Eq. 26 against the parameter-free
prediction (21.294 / 21.0) * g_KLM / g_PY at the lowest T* of each nu.

Usage: hard_limit.py CSV
"""
import csv
import sys

rows = [r for r in csv.DictReader(open(sys.argv[1])) if float(r["dem"]) == 0.0]
lowest = min(float(r["target_t_star"]) for r in rows)
for r in rows:
    if float(r["target_t_star"]) != lowest:
        continue
    nu = float(r["nu"])
    z = (1 + nu + nu**2 - (2 / 3) * nu**3 * (1 + nu)) / (1 - nu) ** 3
    g_klm = (z - 1) / (4 * nu)
    g_py = (1 + nu / 2) / (1 - nu) ** 2
    predicted = 21.294 / 21.0 * g_klm / g_py
    eq26 = float(r["eq26_21.0"])
    meas = float(r["tc_over_tf"]) / eq26
    err = float(r["tc_over_tf_stderr"]) / eq26
    print(f"nu {nu}: meas/26 {meas:.4f} ± {err:.4f}, predicted {predicted:.4f}, "
          f"meas/pred {meas / predicted:.4f} ({(meas - predicted) / err:+.1f} sigma), "
          f"multi-body {float(r['multibody_fraction']):.3f}")
