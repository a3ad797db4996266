#!/usr/bin/env python3
"""Writes a warm-start sequence: the problems of a simulated 7-joint Panda's control loop, one JSON line each.

usage: python3 bench/gen_sequence.py OUT.jsonl [--steps N]        (default 10000 steps of 1 ms)

Pure Python and deterministic (no numpy, no random numbers): the same bytes on every machine.

The loop: the flange follows a target on a horizontal circle (radius 0.12 m, period 2 s) that also bobs up and
down (0.07 m, period 1.5 s), while keeping its start orientation. A wall (world x <= x0 + 0.072) cuts the circle
and a floor (z >= z0 - 0.05) cuts the bobbing, so the flange slides along them for part of each lap and the
active set changes a few times a second. Each cycle's problem, for the joint increment x (n = 7):

    minimise || [J; lambda I] x - [twist dt; 0] ||^2     (lambda = 0.03: damping rows)
    subject to 14 bound-style rows  x_j >= lo_j, -x_j >= -hi_j  (velocity limit * dt, clipped by the joint limits)
               3 plane rows  n^T J_p x >= -(n^T p - o)   (wall and floor for the flange, a far plane for the elbow)

twist = [10/s (p_target - p) + target velocity (capped at 0.5 m/s); 5/s rotation error]. The simulated arm moves
by the answer of a small dual coordinate-ascent QP solve (Hildreth) of that problem, so the Jacobian moves every
cycle and the next problem depends on the last answer, as in a real loop; the benchmarked solvers all solve the
recorded problems, so their answers do not feed back.
"""
import json
import math
import os
import sys

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
import arm  # noqa: E402

DT = 1e-3
LAMBDA = 0.03


def solve_spd(h, rhs):
    """Solves h y = rhs for symmetric positive definite h (Cholesky, pure Python)."""
    n = len(h)
    l = [[0.0] * n for _ in range(n)]
    for i in range(n):
        for j in range(i + 1):
            s = h[i][j] - sum(l[i][k] * l[j][k] for k in range(j))
            l[i][j] = math.sqrt(s) if i == j else s / l[j][j]
    y = [0.0] * n
    for i in range(n):
        y[i] = (rhs[i] - sum(l[i][k] * y[k] for k in range(i))) / l[i][i]
    x = [0.0] * n
    for i in reversed(range(n)):
        x[i] = (y[i] - sum(l[k][i] * x[k] for k in range(i + 1, n))) / l[i][i]
    return x


def hildreth(h, g, a, b, sweeps=60):
    """Approximately minimises 1/2 x^T h x + g^T x subject to a_i^T x >= b_i by dual coordinate ascent."""
    n = len(h)
    x = solve_spd(h, [-v for v in g])
    hinv_a = [solve_spd(h, row) for row in a]
    diag = [sum(r * c for r, c in zip(row, ha)) for row, ha in zip(a, hinv_a)]
    lam = [0.0] * len(a)
    for _ in range(sweeps):
        change = 0.0
        for i, row in enumerate(a):
            r = b[i] - sum(row[k] * x[k] for k in range(n))
            new = max(0.0, lam[i] + r / diag[i])
            step = new - lam[i]
            if step != 0.0:
                lam[i] = new
                for k in range(n):
                    x[k] += step * hinv_a[i][k]
                change = max(change, abs(step) * math.sqrt(diag[i]))
        if change < 1e-13:
            break
    return x


def main():
    args = sys.argv[1:]
    if not args:
        print(__doc__)
        sys.exit(2)
    steps = 10000
    if "--steps" in args:
        i = args.index("--steps")
        steps = int(args[i + 1])
        del args[i : i + 2]
    out = args[0]
    os.makedirs(os.path.dirname(os.path.abspath(out)), exist_ok=True)
    q = list(arm.Q_HOME)
    p0, r0, _ = arm.flange(q)
    radius, period, bob, bob_period = 0.12, 2.0, 0.07, 1.5
    centre = [p0[0], p0[1] - radius, p0[2]]
    planes = [  # (normal, offset, which point): n^T p >= o
        ([-1.0, 0.0, 0.0], -(p0[0] + 0.6 * radius), "flange"),
        ([0.0, 0.0, 1.0], p0[2] - 0.05, "flange"),
        ([0.0, 0.0, 1.0], 0.05, "elbow"),
    ]
    active_changes, last_active = 0, None
    with open(out, "w") as fh:
        for k in range(steps):
            t = k * DT
            ang = math.pi / 2 + 2 * math.pi * t / period
            w = 2 * math.pi / period
            wb = 2 * math.pi / bob_period
            pt = [centre[0] + radius * math.cos(ang), centre[1] + radius * math.sin(ang),
                  centre[2] - bob * math.sin(wb * t)]
            vt = [-radius * w * math.sin(ang), radius * w * math.cos(ang), -bob * wb * math.cos(wb * t)]
            p, rot, jac = arm.flange(q)
            v = [10.0 * (pt[i] - p[i]) + vt[i] for i in range(3)]
            speed = math.sqrt(arm.dot(v, v))
            if speed > 0.5:
                v = [c * 0.5 / speed for c in v]
            om = [5.0 * e for e in arm.rotation_error(r0, rot)]
            tw = v + om
            c = [list(row) for row in jac] + [[LAMBDA if i == j else 0.0 for j in range(7)] for i in range(7)]
            d = [x * DT for x in tw] + [0.0] * 7
            a, b = [], []
            for j in range(7):
                lo = max(-arm.V_MAX[j] * DT, arm.Q_MIN[j] - q[j])
                hi = min(arm.V_MAX[j] * DT, arm.Q_MAX[j] - q[j])
                a.append([1.0 if i == j else 0.0 for i in range(7)])
                b.append(lo)
                a.append([-1.0 if i == j else 0.0 for i in range(7)])
                b.append(-hi)
            pe, je = arm.elbow(q)
            for nrm, off, which in planes:
                pp, jp = (p, jac[:3]) if which == "flange" else (pe, je)
                a.append([sum(nrm[i] * jp[i][j] for i in range(3)) for j in range(7)])
                b.append(-(arm.dot(nrm, pp) - off))
            fh.write(json.dumps({"C": c, "d": d, "A": a, "b": b, "E": [], "f": []}, separators=(",", ":")))
            fh.write("\n")
            h = [[sum(c[r][i] * c[r][j] for r in range(len(c))) for j in range(7)] for i in range(7)]
            g = [-sum(c[r][i] * d[r] for r in range(len(c))) for i in range(7)]
            x = hildreth(h, g, a, b)
            act = tuple(i for i, row in enumerate(a) if sum(row[j] * x[j] for j in range(7)) - b[i] < 1e-12)
            if act != last_active:
                active_changes += 1
                last_active = act
            q = [qi + xi for qi, xi in zip(q, x)]
    print("wrote %d problems to %s (the simulated active set changed %d times)" % (steps, out, active_changes))


if __name__ == "__main__":
    main()
