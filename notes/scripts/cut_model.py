#!/usr/bin/env python3
"""What a drift cut does to a binary Hertz contact: a stand-alone model of the
hybrid's kick-drift-kick with merged kicks (relative coordinate, reduced
units: sigma = 1, k = 1e6, member mass 1, relative speed 1, impact parameter
b = 0.25), integrated once on its own grid and once cut at `fraction` of the
contact the way `cluster::cut` does it (members stay where the drift took
them, the opening half-kick is reduced to the drift taken) and then stepped
on a new grid from the cut. With `--fix-position` the cut also moves the
members back to where the shortened kick would have taken them (what a
proper short step does, but a move the event engine cannot make: a touch at
exactly 2R would no longer be one).

Prints, per fraction and n: the relative change of the outgoing relative
velocity, and | |v'|^2 - 1 | without and with the cut.

    python3 notes/scripts/cut_model.py [--fix-position]
"""
import math
import sys


def add(a, b):
    return (a[0] + b[0], a[1] + b[1])


def mul(a, s):
    return (a[0] * s, a[1] * s)


def dot(a, b):
    return a[0] * b[0] + a[1] * b[1]


def run(n, cut_fraction=None, fix=False, b=0.25):
    sigma, k, mu, m = 1.0, 1.0e6, 0.5, 1.0
    v = (-1.0, 0.0)
    r = (math.sqrt(1 - b * b), b)
    vn = -dot(r, v) / math.sqrt(dot(r, r))
    peak = (5 * mu * vn**2 / (4 * k)) ** 0.4
    tc = 2.94 * peak / vn
    dt = tc / n
    t, last, done = 0.0, 0.0, False
    cut_at = None if cut_fraction is None else cut_fraction * tc
    while True:
        d = math.sqrt(dot(r, r))
        normal = mul(r, 1 / d)
        overlap = sigma - d
        if overlap <= 0 and dot(v, normal) >= 0 and t > 0:
            return v
        force = k * max(overlap, 0) ** 1.5
        weight = 0.5 * ((t - last) + dt)
        kick = mul(normal, 2 * force / m)
        v = add(v, mul(kick, weight))
        planned, last = t + dt, t
        if cut_at is not None and not done and t < cut_at < t + dt:
            s = cut_at - t
            r = add(r, mul(v, s))
            excess = planned - cut_at
            v = add(v, mul(kick, -0.5 * excess))
            if fix:
                r = add(r, mul(kick, -0.5 * excess * s))
            t, done = cut_at, True
            continue
        r = add(r, mul(v, dt))
        t += dt


def main():
    fix = "--fix-position" in sys.argv[1:]
    print("fraction n relative_velocity_change energy_error_uncut energy_error_cut")
    for fraction in [0.0537, 0.4123, 0.8311]:
        for n in [100, 400, 1600]:
            a = run(n)
            c = run(n, fraction, fix)
            dv = (a[0] - c[0], a[1] - c[1])
            print(
                f"{fraction} {n} {math.sqrt(dot(dv, dv) / dot(a, a)):.3e} "
                f"{abs(dot(a, a) - 1):.3e} {abs(dot(c, c) - 1):.3e}"
            )


if __name__ == "__main__":
    main()
