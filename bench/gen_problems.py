#!/usr/bin/env python3
"""Writes the three problem families of upstream cisst's published speed table (its Fortran LSI timings) as problem files.

usage: python3 bench/gen_problems.py [OUT_DIR]        (default: bench/problems next to this script)

Pure Python and seeded (random.Random), so the files are the same bytes on every machine. x is the joint
increment of a 7-joint Panda over one 1 ms cycle; z = [x; s] with slacks s where a family has them. Every
constraint is written as a row (upstream's tableau has no bounds), nothing as `lower`/`upper`.

  s7_bounds_K    n=7:  C = J (6 x 7), d = twist * dt (fast enough to saturate several joints);
                       14 bound-style rows  x_j >= lo_j,  -x_j >= -hi_j  with lo/hi the joint increment limits
                       (velocity limit * dt, clipped by the position limits).
  s7_dense_eq_K  n=7:  C = J, d = twist * dt; 30 dense rows: 20 planes on the flange and 10 on the wrist,
                       n^T J_p x >= -(n^T p - o) (do not cross the plane this cycle; several planes within a few
                       mm, the twist pushing into them); 1 equality row: no rotation about the tool's z axis.
  s7_slack_K     n=13: z = [x; s], s = 6 slacks. 12 objective rows: [J 0] z = twist * dt and w s = 0 (w = 10);
                       40 rows: 14 joint increment bounds, 6 soft planes n^T J_p x + s_i >= b_i (each plane
                       currently needs more motion than the twist gives), s >= 0 (6), -s >= -s_max (6) and 8 hard
                       planes on the flange and the wrist.
"""
import json
import math
import os
import random
import sys

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
import arm  # noqa: E402

DT = 1e-3
INSTANCES = 4


def joint_rows(q, n_cols):
    """14 rows: x_j >= lo_j and -x_j >= -hi_j (bound-style), each padded to n_cols columns."""
    rows, rhs = [], []
    for j in range(7):
        lo = max(-arm.V_MAX[j] * DT, arm.Q_MIN[j] - q[j])
        hi = min(arm.V_MAX[j] * DT, arm.Q_MAX[j] - q[j])
        r = [0.0] * n_cols
        r[j] = 1.0
        rows.append(r)
        rhs.append(lo)
        r = [0.0] * n_cols
        r[j] = -1.0
        rows.append(r)
        rhs.append(-hi)
    return rows, rhs


def random_config(rng):
    return [qh + rng.uniform(-0.35, 0.35) for qh in arm.Q_HOME]


def random_unit(rng):
    return arm.normalize([rng.gauss(0.0, 1.0) for _ in range(3)])


def plane_row(rng, p, jp, push, gap_max, n_cols):
    """A plane n^T y >= o for the point p (Jacobian jp) with the normal chosen against the push direction
    (so the commanded motion heads into it) and the point gap in [0, gap_max] on the allowed side.
    Returns the row n^T J_p (padded) and rhs -(n^T p - o) = -gap."""
    n = arm.normalize([-push[k] + 0.8 * rng.gauss(0.0, 1.0) for k in range(3)])
    gap = rng.uniform(0.0, gap_max)
    row = [sum(n[k] * jp[k][j] for k in range(3)) for j in range(7)] + [0.0] * (n_cols - 7)
    return row, -gap


def twist(rng, speed, omega):
    v = random_unit(rng)
    w = random_unit(rng)
    return [speed * a for a in v] + [omega * a for a in w]


def family_bounds(k):
    rng = random.Random(1000 + k)
    q = random_config(rng)
    _, _, jac = arm.flange(q)
    tw = twist(rng, rng.uniform(3.0, 5.0), rng.uniform(4.0, 8.0))
    a, b = joint_rows(q, 7)
    return {"C": jac, "d": [t * DT for t in tw], "A": a, "b": b, "E": [], "f": []}


def family_dense_eq(k):
    rng = random.Random(2000 + k)
    q = random_config(rng)
    p, rot, jac = arm.flange(q)
    pw, jw = arm.wrist(q)
    tw = twist(rng, rng.uniform(1.0, 2.0), rng.uniform(0.3, 1.0))
    push = arm.normalize(tw[:3])
    a, b = [], []
    for i in range(20):
        r, rhs = plane_row(rng, p, jac[:3], push, 0.0005 if i < 10 else 0.05, 7)
        a.append(r)
        b.append(rhs)
    for i in range(10):
        r, rhs = plane_row(rng, pw, jw, push, 0.0003 if i < 5 else 0.05, 7)
        a.append(r)
        b.append(rhs)
    z_tool = [rot[0][2], rot[1][2], rot[2][2]]
    e = [[sum(z_tool[k] * jac[3 + k][j] for k in range(3)) for j in range(7)]]
    return {"C": jac, "d": [t * DT for t in tw], "A": a, "b": b, "E": e, "f": [0.0]}


def family_slack(k):
    rng = random.Random(3000 + k)
    n = 13
    q = random_config(rng)
    p, _, jac = arm.flange(q)
    pw, jw = arm.wrist(q)
    tw = twist(rng, rng.uniform(0.3, 1.0), rng.uniform(0.3, 1.0))
    push = arm.normalize(tw[:3])
    w = 10.0
    c = [row + [0.0] * 6 for row in jac]
    for i in range(6):
        r = [0.0] * n
        r[7 + i] = w
        c.append(r)
    d = [t * DT for t in tw] + [0.0] * 6
    a, b = joint_rows(q, n)
    s_max = 0.002
    for i in range(6):
        # Soft plane: the point must move at least `need` towards the normal n, or use the slack.
        nrm = arm.normalize([push[kk] + 0.7 * rng.gauss(0.0, 1.0) for kk in range(3)])
        need = rng.uniform(0.0002, 0.0015)
        r = [sum(nrm[kk] * jac[kk][j] for kk in range(3)) for j in range(7)] + [0.0] * 6
        r[7 + i] = 1.0
        a.append(r)
        b.append(need)
    for i in range(6):
        r = [0.0] * n
        r[7 + i] = 1.0
        a.append(r)
        b.append(0.0)
    for i in range(6):
        r = [0.0] * n
        r[7 + i] = -1.0
        a.append(r)
        b.append(-s_max)
    for i in range(8):
        if i < 5:
            r, rhs = plane_row(rng, p, jac[:3], push, 0.001 if i < 2 else 0.05, n)
        else:
            r, rhs = plane_row(rng, pw, jw, push, 0.001 if i < 6 else 0.05, n)
        a.append(r)
        b.append(rhs)
    return {"C": c, "d": d, "A": a, "b": b, "E": [], "f": []}


FAMILIES = [
    ("s7_bounds", family_bounds, "upstream table row 1: n=7, 6 objective rows, 14 bound-style rows"),
    ("s7_dense_eq", family_dense_eq, "upstream table row 2: n=7, 6 objective rows, 30 dense rows, 1 equality"),
    ("s7_slack", family_slack, "upstream table row 3: n=13 (7 joints + 6 slacks), 12 objective rows, 40 rows"),
]


def main():
    out = sys.argv[1] if len(sys.argv) > 1 else os.path.join(os.path.dirname(os.path.abspath(__file__)), "problems")
    os.makedirs(out, exist_ok=True)
    for fam, fn, what in FAMILIES:
        for k in range(INSTANCES):
            doc = {"name": "%s_%d" % (fam, k), "family": fam}
            doc.update(fn(k))
            # x = 0 satisfies every row of every family, so each problem is feasible; its optimum is not stored:
            # compare.py takes the solvers' consensus (the median of the feasible answers' objectives).
            doc["expected"] = {"status": "optimal"}
            doc["meta"] = {"generator": "bench/gen_problems.py", "what": what}
            assert all(math.isfinite(v) for row in doc["C"] + doc["A"] + doc["E"] for v in row)
            with open(os.path.join(out, doc["name"] + ".json"), "w") as fh:
                json.dump(doc, fh, separators=(",", ":"))
                fh.write("\n")
    print("wrote %d problems to %s" % (len(FAMILIES) * INSTANCES, out))


if __name__ == "__main__":
    main()
