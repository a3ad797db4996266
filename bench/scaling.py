#!/usr/bin/env python3
"""Scaling: where does Clarabel overtake the dense active-set solver?

usage: python3 bench/scaling.py [--sizes 7,13,26,50,100,200] [--instances K] [--out DIR]

For each n, K random feasible problems like the development set's random_dense family, at about 3n rows:
C (n x n, full rank, condition ~ 10), d; A (3n x n) with b chosen so that a random point x0 satisfies every
row with a random margin and about a third of the rows cut the unconstrained optimum off (several active rows
at the solution); no equalities. Pure Python, seeded: the same files everywhere (bench/out/scaling/).
Each file is timed with bench/rust-sequence --file (per-solve medians, cold and warm) for the native backend
and for our Clarabel backend; both must agree on the objective to 1e-6 relative. Prints a table.
"""
import json
import math
import os
import random
import subprocess
import sys

HERE = os.path.dirname(os.path.abspath(__file__))
ROOT = os.path.dirname(HERE)
RUST_SEQ = os.path.join(ROOT, "target", "release", "rust-sequence")


def gen(n, k):
    rng = random.Random(7919 * n + k)
    c = [[rng.gauss(0.0, 1.0) + (3.0 if i == j else 0.0) for j in range(n)] for i in range(n)]
    d = [rng.gauss(0.0, 1.0) for _ in range(n)]
    x0 = [rng.gauss(0.0, 0.1) for _ in range(n)]
    a, b = [], []
    for _ in range(3 * n):
        row = [rng.gauss(0.0, 1.0) for _ in range(n)]
        ax0 = sum(r * x for r, x in zip(row, x0))
        b.append(ax0 - rng.uniform(0.0, 1.0))
        a.append(row)
    return {"name": "scaling_n%d_%d" % (n, k), "C": c, "d": d, "A": a, "b": b, "E": [], "f": []}


def objective(doc, x):
    return sum((sum(cij * xj for cij, xj in zip(row, x)) - di) ** 2 for row, di in zip(doc["C"], doc["d"]))


def run(path, backend, reps):
    p = subprocess.run([RUST_SEQ, "--file", path, "--repeat", str(reps), "--backend", backend],
                       capture_output=True, text=True, timeout=1200)
    for line in reversed(p.stdout.strip().splitlines()):
        if line.startswith("{"):
            return json.loads(line)
    return {"status": "error: " + p.stderr.strip()[:200]}


def median(v):
    v = sorted(v)
    return v[len(v) // 2] if v else float("nan")


def main():
    args = sys.argv[1:]

    def opt(name, default):
        return args[args.index(name) + 1] if name in args else default

    sizes = [int(s) for s in opt("--sizes", "7,13,26,50,100,200").split(",")]
    instances = int(opt("--instances", "3"))
    out = opt("--out", os.path.join(HERE, "out", "scaling"))
    os.makedirs(out, exist_ok=True)
    rows = []
    for n in sizes:
        res = {"native": [], "native_warm": [], "clarabel": [], "active": [], "iters": [], "bad": 0}
        for k in range(instances):
            doc = gen(n, k)
            path = os.path.join(out, doc["name"] + ".json")
            with open(path, "w") as fh:
                json.dump(doc, fh)
            reps_n = max(5, int(2e5 / (n * n)))
            reps_c = 3 if n >= 100 else max(3, int(2e3 / n))
            a = run(path, "active-set", reps_n)
            c = run(path, "clarabel", reps_c)
            if a.get("status") != "optimal" or c.get("status") != "optimal":
                res["bad"] += 1
                print("  n=%d #%d: native %s, clarabel %s" % (n, k, a.get("status"), c.get("status")),
                      file=sys.stderr)
                continue
            oa, oc = objective(doc, a["x"]), objective(doc, c["x"])
            if abs(oa - oc) > 1e-6 * abs(oa) + 1e-9:
                res["bad"] += 1
                print("  n=%d #%d: objectives differ %.12g vs %.12g" % (n, k, oa, oc), file=sys.stderr)
            res["native"].append(a["us_cold"])
            res["native_warm"].append(a["us_warm"])
            res["clarabel"].append(c["us_cold"])
            res["iters"].append(a["iterations"])
            x = a["x"]
            res["active"].append(sum(1 for row, bi in zip(doc["A"], doc["b"])
                                     if sum(r * xi for r, xi in zip(row, x)) - bi
                                     <= 1e-9 * math.sqrt(sum(r * r for r in row))))
        nat, cla = median(res["native"]), median(res["clarabel"])
        rows.append((n, 3 * n, median(res["active"]), median(res["iters"]), nat, median(res["native_warm"]), cla,
                     cla / nat if nat else float("nan"), res["bad"]))
        print("n=%d done" % n, file=sys.stderr, flush=True)
    lines = ["| n | rows | active at optimum | native iterations | native cold us | native warm us | "
             "Clarabel us | Clarabel / native | disagreements |", "|---|---|---|---|---|---|---|---|---|"]
    for r in rows:
        lines.append("| %d | %d | %d | %d | %.4g | %.4g | %.4g | %.3g | %d |" % r)
    text = "\n".join(lines)
    print(text)
    with open(os.path.join(out, "table.md"), "w") as fh:
        fh.write(text + "\n")


if __name__ == "__main__":
    main()
