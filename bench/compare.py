#!/usr/bin/env python3
"""Runs every solver on the same problems, checks that they agree, prints one table (bench/compare.sh calls it).

usage: compare.py [--quick] [--problems DIR (default $NMR_PROBLEMS_DIR, ../shared/problems or ../../shared/problems)] [--seq FILE] [--out DIR] [--no-python] [--no-sequence]

Solvers: ours (target/release/nmr-solve FILE --repeat N: cold "us_per_solve" and, for the per-file warm
re-solve, "us_per_solve_warm"), ours with the Clarabel backend (--backend clarabel), and, each in its own Python
process (bench/py_solve.py), DAQP, quadprog, ProxQP (proxsuite), OSQP and Clarabel.

Agreement, per problem: the status must match the expected one (the problem file's "expected.status"); an
"optimal" answer must have every row's violation / ||row|| <= 1e-7 and an objective ||C x - d||^2, computed here
from x, within 1e-6 relative (+1e-9 absolute) of the reference: the file's "expected.objective" when it has one
(the development set), otherwise the median of the objectives of the feasible answers (the generated families).
A solver that fails a problem is flagged in the table (its time still shows, marked).

The warm-start sequence (bench/gen_sequence.py): every solver solves the steps in order keeping its workspace
(ours: bench/rust-sequence); per step the objective must agree with the median of the feasible answers.
"""
import json
import os
import platform
import statistics
import subprocess
import sys
import time

import numpy as np

HERE = os.path.dirname(os.path.abspath(__file__))
ROOT = os.path.dirname(HERE)
NMR_SOLVE = os.path.join(ROOT, "target", "release", "nmr-solve")
RUST_SEQ = os.path.join(ROOT, "target", "release", "rust-sequence")
PY = sys.executable
OBJ_REL, OBJ_ABS, VIOL = 1e-6, 1e-9, 1e-7
PY_SOLVERS = ["daqp", "quadprog", "proxsuite", "osqp", "clarabel"]
COLUMNS = ["ours", "ours-clarabel"] + PY_SOLVERS

# family label -> predicate on (file name, file family)
DEV_FAMILIES = [
    ("robot", lambda n, f: f == "robot"),
    ("robot_eq", lambda n, f: f == "robot_eq"),
    ("slack", lambda n, f: f == "slack"),
    ("infeasible", lambda n, f: f == "infeasible"),
    ("rank_deficient", lambda n, f: n.startswith("degen_singular_arm_")),
    ("robot_dual", lambda n, f: f == "robot_dual"),
    ("random_dense", lambda n, f: n.startswith("random_max_")),
]
GEN_FAMILIES = ["s7_bounds", "s7_dense_eq", "s7_slack"]
UPSTREAM_US = {"s7_bounds": 4.95, "s7_dense_eq": 9.08, "s7_slack": 24.79}


def log(msg):
    print(msg, file=sys.stderr, flush=True)


def last_json(text):
    for line in reversed(text.strip().splitlines()):
        line = line.strip()
        if line.startswith("{"):
            try:
                return json.loads(line)
            except ValueError:
                continue
    return None


def arrays(doc):
    sys.path.insert(0, HERE)
    import py_solve

    return py_solve.arrays(doc)


def objective_and_violation(arr, x):
    C, d, A, b, E, f = arr
    x = np.asarray(x, dtype=float)
    obj = float(np.sum((C @ x - d) ** 2))
    worst = 0.0
    for M, rhs, eq in ((A, b, False), (E, f, True)):
        if len(rhs) == 0:
            continue
        r = M @ x - rhs
        v = np.abs(r) if eq else np.maximum(-r, 0.0)
        nrm = np.linalg.norm(M, axis=1)
        v = np.where(nrm > 0, v / np.where(nrm > 0, nrm, 1.0), v)
        worst = max(worst, float(np.max(v)))
    return obj, worst


def norm_status(s):
    if s is None:
        return "missing"
    s = str(s).lower()
    if s == "optimal":
        return "optimal"
    if "infeas" in s or "contradict" in s:
        return "infeasible"
    return s


def reps_for(n, backend):
    if backend == "clarabel":
        return 50 if n <= 13 else 20
    return 5000 if n <= 13 else (2000 if n <= 26 else 500)


def run_ours(files, docs, backend, quick):
    """Our solver through bench/rust-sequence --file (per-solve medians, like the Python harness) and through
    the CLI, nmr-solve --repeat (its median over batches: reported alongside, load-sensitive)."""
    res = {}
    if not os.path.exists(RUST_SEQ):
        log("  %s missing: ours not run" % RUST_SEQ)
        return res
    for path in files:
        n = len(docs[path]["C"][0]) if docs[path]["C"] else len(docs[path]["A"][0])
        reps = reps_for(n, backend)
        if quick:
            reps = max(10, reps // 10)
        bk = ["--backend", backend]
        try:
            p = subprocess.run([RUST_SEQ, "--file", path, "--repeat", str(reps)] + bk, capture_output=True,
                               text=True, timeout=600)
            out = last_json(p.stdout) or {"status": "error: no JSON (%s)" % p.stderr.strip()[:120]}
        except subprocess.TimeoutExpired:
            out = {"status": "timeout"}
        r = {"status": out.get("status"), "x": out.get("x"), "us": out.get("us_cold"),
             "us_warm": out.get("us_warm"), "iterations": out.get("iterations"), "reps": reps}
        if os.path.exists(NMR_SOLVE):
            try:
                p = subprocess.run([NMR_SOLVE, path, "--repeat", str(reps)] + bk, capture_output=True, text=True,
                                   timeout=600)
                o = last_json(p.stdout) or {}
            except subprocess.TimeoutExpired:
                o = {"status": "timeout"}
            r["cli_status"] = o.get("status")
            r["cli_us_per_solve"] = o.get("us_per_solve")
            r["cli_us_per_solve_warm"] = o.get("us_per_solve_warm")
        res[path] = r
    return res


def run_python(solver, files, quick):
    cmd = [PY, os.path.join(HERE, "py_solve.py"), solver, "files", "--target-ms", "30" if quick else "120"] + files
    p = subprocess.run(cmd, capture_output=True, text=True, timeout=1800)
    res, version, settings = {}, None, None
    for line in p.stdout.splitlines():
        try:
            o = json.loads(line)
        except ValueError:
            continue
        if "file" in o:
            us = o["us_internal"] if o.get("us_internal") is not None else o["us_wall"]
            res[o["file"]] = {"status": o["status"], "x": o.get("x"), "us": us, "us_wall": o["us_wall"],
                              "us_internal": o.get("us_internal"), "iterations": o.get("iterations"),
                              "reps": o["reps"]}
        elif "version" in o:
            version, settings = o["version"], o["settings"]
    if p.returncode != 0:
        log("  %s exited %d: %s" % (solver, p.returncode, p.stderr.strip()[-400:]))
    return res, version, settings


def grade_all(files, docs, results):
    """Adds 'ok', 'why', 'objective' to each result."""
    for path in files:
        doc = docs[path]
        arr = arrays(doc)
        exp = doc.get("expected", {})
        exp_status = exp.get("status", "optimal")
        objs = []
        for col in COLUMNS:
            r = results.get(col, {}).get(path)
            if r is None:
                continue
            r["status_n"] = norm_status(r["status"])
            if r["status_n"] == "optimal" and r.get("x") is not None and len(r["x"]) == arr[0].shape[1]:
                r["objective"], r["violation"] = objective_and_violation(arr, r["x"])
                if r["violation"] <= VIOL:
                    objs.append(r["objective"])
        ref = exp.get("objective")
        if ref is None and objs:
            ref = statistics.median(objs)
        for col in COLUMNS:
            r = results.get(col, {}).get(path)
            if r is None:
                continue
            if r["status_n"] != exp_status:
                r["ok"], r["why"] = False, "status %s, expected %s" % (r["status"], exp_status)
            elif exp_status == "optimal":
                if "objective" not in r:
                    r["ok"], r["why"] = False, "no x"
                elif r["violation"] > VIOL:
                    r["ok"], r["why"] = False, "violation %.1e" % r["violation"]
                elif ref is None or abs(r["objective"] - ref) > OBJ_REL * abs(ref) + OBJ_ABS:
                    r["ok"], r["why"] = False, "objective %.10g vs %.10g (rel %.1e)" % (
                        r["objective"], ref, abs(r["objective"] - ref) / max(abs(ref or 1.0), 1e-300))
                else:
                    r["ok"], r["why"] = True, ""
            else:
                r["ok"], r["why"] = True, ""


def run_sequence(seq, outdir, quick, with_python):
    """Returns {column: summary} with us_median, us_p99, us_max, mismatches."""
    limit = ["--limit", "1000"] if quick else []
    summaries, step_files = {}, {}
    if os.path.exists(RUST_SEQ):
        for name, extra in (("ours", []), ("ours-cold", ["--cold"]), ("ours-clarabel", ["--backend", "clarabel"])):
            out = os.path.join(outdir, "seq_%s.json" % name)
            lim = limit if name != "ours-clarabel" or quick else ["--limit", "2000"]
            p = subprocess.run([RUST_SEQ, seq, "--out", out] + extra + lim, capture_output=True, text=True,
                               timeout=1200)
            s = last_json(p.stdout)
            if s is None:
                log("  rust-sequence %s: %s" % (name, p.stderr.strip()[:300]))
                continue
            summaries[name] = {"us_median": s["us_median"], "us_p99": s["us_p99"], "us_max": s["us_max"],
                               "steps": s["steps"], "worst_iterations": s.get("worst_iterations"),
                               "us_median_in_place": s.get("us_median_in_place"),
                               "us_p99_in_place": s.get("us_p99_in_place")}
            step_files[name] = out
    else:
        log("  %s missing: ours not run on the sequence" % RUST_SEQ)
    if with_python:
        for solver in PY_SOLVERS:
            out = os.path.join(outdir, "seq_%s.json" % solver)
            lim = limit
            if solver in ("clarabel", "osqp", "proxsuite") and not quick:
                lim = ["--limit", "2000"]  # the slow ones: 2000 steps are enough for a median
            p = subprocess.run([PY, os.path.join(HERE, "py_solve.py"), solver, "sequence", seq, out] + lim,
                               capture_output=True, text=True, timeout=1800)
            s = last_json(p.stdout)
            if s is None or "steps" not in s:
                log("  %s sequence: %s" % (solver, p.stderr.strip()[-300:]))
                continue
            summaries[solver] = {"us_median": s["us_wall_median"], "us_p99": s["us_wall_p99"],
                                 "us_max": s["us_wall_max"], "steps": s["steps"]}
            step_files[solver] = out
    # Agreement per step against the median of the feasible objectives.
    with open(seq) as fh:
        lines = fh.readlines()
    steps = {k: json.load(open(v))["steps"] for k, v in step_files.items()}
    nsteps = max((len(v) for v in steps.values()), default=0)
    bad = {k: 0 for k in steps}
    for i in range(nsteps):
        arr = arrays(json.loads(lines[i]))
        objs, vals = [], {}
        for k, st in steps.items():
            if i >= len(st):
                continue
            s = st[i]
            if norm_status(s["status"]) != "optimal" or s["x"] is None:
                vals[k] = None
                continue
            o, v = objective_and_violation(arr, s["x"])
            vals[k] = (o, v)
            if v <= VIOL:
                objs.append(o)
        if not objs:
            continue
        ref = statistics.median(objs)
        for k, v in vals.items():
            if v is None or v[1] > VIOL or abs(v[0] - ref) > OBJ_REL * abs(ref) + OBJ_ABS:
                bad[k] += 1
    for k in summaries:
        summaries[k]["mismatches"] = bad.get(k)
    return summaries


def machine_info(versions):
    def sh(cmd):
        try:
            return subprocess.run(cmd, shell=True, capture_output=True, text=True, timeout=30).stdout.strip()
        except Exception:
            return ""

    model = sh("lscpu | sed -n 's/^Model name: *//p'") or platform.processor()
    return {
        "machine": model,
        "cores": os.cpu_count(),
        "load_average_at_start": os.getloadavg(),
        "date": time.strftime("%Y-%m-%d %H:%M:%S %Z"),
        "git": sh("git -C %s rev-parse --short HEAD" % ROOT),
        "rustc": sh("rustc --version"),
        "python": platform.python_version(),
        "versions": versions,
    }


def fmt_us(v):
    if v is None:
        return "-"
    return "%.3g" % v if v < 10 else "%.0f" % v if v >= 100 else "%.1f" % v


def main():
    args = sys.argv[1:]
    quick = "--quick" in args
    with_python = "--no-python" not in args
    with_seq = "--no-sequence" not in args

    def opt(name, default):
        return args[args.index(name) + 1] if name in args else default

    dev = opt("--problems", os.environ.get("NMR_PROBLEMS_DIR") or next(
        (p for p in (os.path.join(ROOT, "..", "shared", "problems"), os.path.join(ROOT, "..", "..", "shared",
                                                                                  "problems")) if os.path.isdir(p)),
        os.path.join(ROOT, "..", "shared", "problems")))
    seq = opt("--seq", os.path.join(HERE, "out", "sequence.jsonl"))
    outdir = opt("--out", os.path.join(HERE, "out"))
    os.makedirs(outdir, exist_ok=True)
    info0 = {"load": os.getloadavg()}

    families, files, docs = [], [], {}
    for label, pred in DEV_FAMILIES:
        fs = []
        if os.path.isdir(dev):
            for name in sorted(os.listdir(dev)):
                if name.endswith(".json"):
                    path = os.path.join(dev, name)
                    doc = json.load(open(path))
                    if pred(name[:-5], doc.get("family")):
                        fs.append(path)
                        docs[path] = doc
        if fs:
            families.append((label, fs))
    for fam in GEN_FAMILIES:
        fs = sorted(os.path.join(HERE, "problems", n) for n in os.listdir(os.path.join(HERE, "problems"))
                    if n.startswith(fam + "_") and n.endswith(".json"))
        for p in fs:
            docs[p] = json.load(open(p))
        families.append((fam, fs))
    for _, fs in families:
        files += fs
    log("%d problem files in %d families" % (len(files), len(families)))

    results, versions, settings = {}, {}, {}
    t0 = time.time()
    log("ours (native) ...")
    results["ours"] = run_ours(files, docs, "active-set", quick)
    for path, r in results["ours"].items():
        if r.get("cli_status") is not None and norm_status(r["cli_status"]) != norm_status(r["status"]):
            log("  nmr-solve says %s, the library %s: %s" % (r["cli_status"], r["status"], path))
    log("ours (Clarabel backend) ...")
    results["ours-clarabel"] = run_ours(files, docs, "clarabel", quick)
    if with_python:
        for s in PY_SOLVERS:
            log("%s ..." % s)
            results[s], versions[s], settings[s] = run_python(s, files, quick)
    log("files done in %.0f s" % (time.time() - t0))
    grade_all(files, docs, results)

    seq_sum = {}
    if with_seq and os.path.exists(seq):
        log("warm-start sequence ...")
        seq_sum = run_sequence(seq, outdir, quick, with_python)

    # ---- the table ----
    rows = []
    for label, fs in families:
        row = {"family": label, "files": len(fs)}
        for col in COLUMNS:
            rs = [results.get(col, {}).get(p) for p in fs]
            rs = [r for r in rs if r is not None and r.get("us") is not None]
            if not rs:
                row[col] = None
                continue
            fails = [os.path.basename(p)[:-5] + ": " + results[col][p]["why"] for p in fs
                     if p in results.get(col, {}) and not results[col][p].get("ok")]
            row[col] = {"us": statistics.median(r["us"] for r in rs), "fails": fails,
                        "us_wall": statistics.median(r.get("us_wall") or r["us"] for r in rs)}
            if col == "ours":
                warm = [r["us_warm"] for r in rs if r.get("us_warm") is not None]
                row["ours_warm"] = statistics.median(warm) if warm else None
        rows.append(row)

    info = machine_info(versions)
    info["load_average_at_end"] = os.getloadavg()
    lines = []
    lines.append("Median microseconds per solve (ratio = solver / ours, cold). Machine: %s, %s cores; "
                 "load average %.1f at start, %.1f at end (2 cores shared: numbers are noisy when the load "
                 "is above 1)." % (info["machine"], info["cores"], info0["load"][0], info["load_average_at_end"][0]))
    lines.append("")
    head = ["family", "n", "ours", "ours warm"] + ["ours-clarabel"] + PY_SOLVERS
    lines.append("| " + " | ".join(head) + " |")
    lines.append("|" + "---|" * len(head))
    flagged = []
    for row in rows:
        fs = [f for lab, f in families if lab == row["family"]][0]
        ns = sorted({len(docs[p]["C"][0]) if docs[p]["C"] else len(docs[p]["A"][0]) for p in fs})
        ours = row.get("ours")
        base = ours["us"] if ours else None
        cells = [row["family"] + " (%d)" % row["files"], "/".join(str(n) for n in ns)]
        cells.append((fmt_us(base) + (" !%d" % len(ours["fails"]) if ours["fails"] else "")) if ours else "-")
        cells.append(fmt_us(row.get("ours_warm")) if ours else "-")
        for col in ["ours-clarabel"] + PY_SOLVERS:
            c = row.get(col)
            if c is None:
                cells.append("-")
                continue
            ratio = " (%.3gx)" % (c["us"] / base) if base else ""
            mark = " !%d" % len(c["fails"]) if c["fails"] else ""
            cells.append(fmt_us(c["us"]) + ratio + mark)
            for fl in c["fails"]:
                flagged.append("%s / %s: %s" % (col, row["family"], fl))
        if ours:
            for fl in ours["fails"]:
                flagged.append("ours / %s: %s" % (row["family"], fl))
        lines.append("| " + " | ".join(cells) + " |")
    if seq_sum:
        o = seq_sum.get("ours")
        base = o["us_median"] if o else None
        cells = ["arm sequence, warm (%d steps)" % (o["steps"] if o else 0), "7",
                 fmt_us(base) + (" !%d" % o["mismatches"] if o and o["mismatches"] else "") if o else "-",
                 fmt_us(seq_sum["ours-cold"]["us_median"]) + " (cold)" if "ours-cold" in seq_sum else "-"]
        for col in ["ours-clarabel"] + PY_SOLVERS:
            c = seq_sum.get(col)
            if c is None:
                cells.append("-")
                continue
            ratio = " (%.3gx)" % (c["us_median"] / base) if base else ""
            mark = " !%d" % c["mismatches"] if c.get("mismatches") else ""
            cells.append(fmt_us(c["us_median"]) + ratio + mark)
            if c.get("mismatches"):
                flagged.append("%s / sequence: %d of %d steps disagree or infeasible" % (col, c["mismatches"],
                                                                                      c["steps"]))
        lines.append("| " + " | ".join(cells) + " |")
    lines.append("")
    lines.append("Timers: ours = bench/rust-sequence --file FILE --repeat N: each solve timed on its own, median "
                 "(cold: warm start forgotten before each solve; 'ours warm' re-solves the same problem warm); "
                 "nmr-solve --repeat's own numbers (median over batches) are in results.json. Python solvers: the solver's own timer "
                 "where it has one (DAQP setup+solve, ProxQP setup+solve, OSQP run time), else "
                 "perf_counter around the call (quadprog, Clarabel: constructor + solve); median over repetitions. "
                 "Sequence row: every solver timed per step around update + solve (Python: wall time including "
                 "the wrapper; quadprog and Clarabel cold each step, no warm API); OSQP, ProxQP and Clarabel over "
                 "the first 2000 steps. '!k' = k problems (or steps) failed the agreement check (listed below).")
    lines.append("Upstream cisst (its published timings of the Fortran LSI solver): s7_bounds %.2f us, s7_dense_eq %.2f us, "
                 "s7_slack %.2f us." % (UPSTREAM_US["s7_bounds"], UPSTREAM_US["s7_dense_eq"], UPSTREAM_US["s7_slack"]))
    lines.append("")
    if seq_sum:
        lines.append("Sequence percentiles (us): " + "; ".join(
            "%s p50 %s p99 %s max %s" % (k, fmt_us(v["us_median"]), fmt_us(v["us_p99"]), fmt_us(v["us_max"]))
            for k, v in seq_sum.items()))
        lines.append("")
        in_place = ["%s p50 %s p99 %s" % (k, fmt_us(v["us_median_in_place"]), fmt_us(v["us_p99_in_place"]))
                    for k, v in seq_sum.items() if v.get("us_median_in_place") is not None]
        if in_place:
            lines.append("Ours with each step first copied (outside the timer) into one reused problem, as a "
                         "controller reuses its tableau, so the solve reads cached data (us): " + "; ".join(in_place))
            lines.append("")
    lines.append("Python wall time per solve (perf_counter around the call, wrapper included), us: " + "; ".join(
        "%s: %s" % (row["family"], ", ".join("%s %s" % (col, fmt_us(row[col]["us_wall"]))
                                             for col in PY_SOLVERS if row.get(col)))
        for row in rows))
    lines.append("")
    lines.append("Flagged (%d):" % len(flagged))
    lines += ["  " + f for f in flagged] or ["  none"]
    lines.append("")
    lines.append("Versions: rustc %s; Python %s; %s" % (info["rustc"], info["python"], ", ".join(
        "%s %s" % (k, v) for k, v in versions.items())))
    lines.append("Settings: %s" % json.dumps(settings))
    lines.append("Date %s, git %s." % (info["date"], info["git"]))
    text = "\n".join(lines)
    print(text)
    with open(os.path.join(outdir, "table.md"), "w") as fh:
        fh.write(text + "\n")
    slim = {col: {p: {k: v for k, v in r.items() if k != "x"} for p, r in res.items()} for col, res in
            results.items()}
    with open(os.path.join(outdir, "results.json"), "w") as fh:
        json.dump({"info": info, "rows": rows, "sequence": seq_sum, "results": slim}, fh, indent=1, default=str)
    log("wrote %s and results.json" % os.path.join(outdir, "table.md"))


if __name__ == "__main__":
    main()
