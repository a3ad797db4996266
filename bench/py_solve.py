#!/usr/bin/env python3
"""Times one Python QP solver on problem files or on a warm-start sequence, in its own process.

usage:
  py_solve.py SOLVER files [--target-ms MS] [--max-reps N] FILE...      one JSON line per file
  py_solve.py SOLVER sequence SEQ.jsonl OUT.json [--limit N]           one JSON summary line; OUT.json per step

SOLVER: daqp | quadprog | proxsuite | osqp | clarabel.

The problem  min ||C z - d||^2  s.t.  A z >= b, E z = f  (lower <= z <= upper written as rows) is given to
each solver as the QP  min 1/2 z^T H z + g^T z  with H = C^T C, g = -C^T d, in that solver's own constraint
form. Setup (reading, H, g, the solver's matrix formats) happens once, outside the timer; the timer
(time.perf_counter_ns) is around the solver call(s) that take the prepared arrays to an answer, nothing else.

"files": each file is solved `reps` times from scratch (cold: a new solve each time, the solver's setup and
factorisation included), reps chosen so the file takes about --target-ms; the median is reported as us_wall.
Where the solver reports its own time (DAQP setup+solve, ProxQP setup+solve, OSQP run time = setup + solve +
polish), its median is reported as us_internal: that is the solver without the Python wrapper's cost.

"sequence": the solver keeps its workspace from step to step (DAQP Model.update, ProxQP QP.update with
WARM_START_WITH_PREVIOUS_RESULT, OSQP update with warm starting; quadprog and Clarabel have no warm start and
are solved cold each step). Each step is timed once (update + solve); the summary gives median, p99, max.

Tolerances are tightened so the solvers can meet the 1e-6 objective agreement (the defaults of OSQP (1e-3) and
ProxQP (1e-3) cannot): see SETTINGS.
"""
import json
import math
import statistics
import sys
import time

import numpy as np

INF = 1e20  # "no upper bound" for the solvers that take l <= Ax <= u

SETTINGS = {
    # DAQP: primal_tol tightened from its 1e-6 default (an absolute violation the 1e-7 check would flag).
    # Its default eps_prox = 0 needs H positive definite; when H is singular (rank-deficient C; decided in
    # prepare(), outside the timer) the proximal settings of "daqp_singular" are used: its automatic mode
    # (eps_prox < 0) stopped 5e-3 high on s7_dense_eq with the default eta_prox and needed ~1000 iterations with
    # eta_prox = 1e-12; a forced eps_prox = 1e-6 with eta_prox = 1e-12 was exact in a few iterations.
    "daqp": dict(primal_tol=1e-9, iter_limit=10000),
    "daqp_singular": dict(primal_tol=1e-9, iter_limit=10000, eps_prox=1e-6, eta_prox=1e-12),
    "quadprog": {},
    # ProxQP: it does not detect the infeasibility of the infeasible family (it runs to max_iter; with 10000 one
    # solve took 150 s), so max_iter is capped at 500 (the feasible problems here need at most about 100).
    # eps_abs = 1e-9 left robot objectives 2e-6..6e-6 high; 1e-11 agrees at about the same cost.
    "proxsuite": dict(eps_abs=1e-11, eps_rel=0.0, max_iter=500),
    "osqp": dict(eps_abs=1e-9, eps_rel=1e-9, eps_prim_inf=1e-9, eps_dual_inf=1e-9, polishing=True,
                 max_iter=200000, verbose=False),
    "clarabel": dict(tol_gap_abs=1e-10, tol_gap_rel=1e-10, tol_feas=1e-10),
}


def load(path):
    with open(path) as fh:
        return json.load(fh)


def arrays(doc):
    """C, d, A, b, E, f as float arrays; lower/upper bounds become rows of A."""
    cm = doc.get("C") or []
    n = len(cm[0]) if cm else len((doc.get("A") or doc.get("E"))[0])
    C = np.array(cm, dtype=float).reshape(-1, n)
    d = np.array(doc.get("d") or [], dtype=float)
    A = np.array(doc.get("A") or [], dtype=float).reshape(-1, n)
    b = np.array(doc.get("b") or [], dtype=float)
    E = np.array(doc.get("E") or [], dtype=float).reshape(-1, n)
    f = np.array(doc.get("f") or [], dtype=float)
    extra_a, extra_b = [], []
    for key, sign in (("lower", 1.0), ("upper", -1.0)):
        for j, v in enumerate(doc.get(key) or []):
            if v is not None and math.isfinite(v):
                r = np.zeros(n)
                r[j] = sign
                extra_a.append(r)
                extra_b.append(sign * v)
    if extra_a:
        A = np.vstack([A, np.array(extra_a)])
        b = np.concatenate([b, np.array(extra_b)])
    return C, d, A, b, E, f


def qp(C, d):
    H = C.T @ C
    H = 0.5 * (H + H.T)
    return np.ascontiguousarray(H), np.ascontiguousarray(-(C.T @ d))


def dense_csc(M, upper=False):
    """A CSC matrix holding every entry of M (explicit zeros kept, so the pattern never changes between
    updates); with upper=True only the upper triangle."""
    import scipy.sparse as sp

    m, n = M.shape
    data, idx, ptr = [], [], [0]
    for j in range(n):
        rows = range(0, j + 1) if upper else range(m)
        for i in rows:
            data.append(M[i, j])
            idx.append(i)
        ptr.append(len(data))
    return sp.csc_matrix((np.array(data), np.array(idx, dtype=np.int64), np.array(ptr, dtype=np.int64)),
                         shape=(m, n))


def csc_values(M, upper=False):
    n = M.shape[1]
    if upper:
        return np.concatenate([M[: j + 1, j] for j in range(n)])
    return np.ascontiguousarray(M.T).reshape(-1)


# ---------------------------------------------------------------------------------------------------------
# One adapter per solver: prepare(C, d, A, b, E, f) -> state (outside the timer), cold(state) -> result
# (inside the timer), and for sequences: warm_init(state), warm_step(state) -> result.
# A result is (status, x, internal_seconds_or_None, iterations_or_None), status "optimal" / "infeasible" / other.
# ---------------------------------------------------------------------------------------------------------


class Daqp:
    name = "daqp"

    def __init__(self):
        import daqp

        self.daqp = daqp
        self.version = getattr(daqp, "__version__", None) or _dist_version("daqp")

    def prepare(self, C, d, A, b, E, f):
        H, g = qp(C, d)
        M = np.ascontiguousarray(np.vstack([E, A]))
        bu = np.concatenate([f, np.full(len(b), INF)])
        bl = np.concatenate([f, b])
        sense = np.concatenate([np.full(len(f), 5), np.zeros(len(b))]).astype(np.int32)
        ev = np.linalg.eigvalsh(H)
        singular = ev[0] <= 1e-12 * max(ev[-1], 1e-300)
        return dict(H=H, g=g, M=M, bu=bu, bl=bl, sense=sense,
                    settings=SETTINGS["daqp_singular" if singular else "daqp"])

    def _result(self, x, flag, info):
        st = "optimal" if flag in (1, 2) else ("infeasible" if flag == -1 else "exitflag_%d" % flag)
        return st, np.asarray(x), info["setup_time"] + info["solve_time"], info.get("iterations")

    def cold(self, s):
        x, _, flag, info = self.daqp.solve(s["H"], s["g"], s["M"], s["bu"], s["bl"], s["sense"],
                                           **s["settings"])
        return self._result(x, flag, info)

    def warm_init(self, s):
        self.model = self.daqp.Model()
        self.model.setup(s["H"], s["g"], s["M"], s["bu"], s["bl"], s["sense"])
        self.model.settings = s["settings"]

    def warm_step(self, s):
        self.model.update(H=s["H"], f=s["g"], A=s["M"], bupper=s["bu"], blower=s["bl"])
        x, _, flag, info = self.model.solve()
        return self._result(x, flag, info)


class Quadprog:
    name = "quadprog"

    def __init__(self):
        import quadprog

        self.qp = quadprog
        self.version = _dist_version("quadprog")

    def prepare(self, C, d, A, b, E, f):
        H, g = qp(C, d)
        return dict(G=H, a=-g, Ct=np.ascontiguousarray(np.vstack([E, A]).T), b=np.concatenate([f, b]),
                    meq=len(f))

    def cold(self, s):
        try:
            x = self.qp.solve_qp(s["G"], s["a"], s["Ct"], s["b"], s["meq"])[0]
        except ValueError as e:
            msg = str(e)
            if "inconsistent" in msg:
                return "infeasible", None, None, None
            return "error: " + msg, None, None, None
        return "optimal", x, None, None

    def warm_init(self, s):
        pass

    def warm_step(self, s):
        return self.cold(s)


class Proxsuite:
    name = "proxsuite"

    def __init__(self):
        import proxsuite
        from proxsuite import proxqp

        self.proxqp = proxqp
        self.version = proxsuite.__version__

    def prepare(self, C, d, A, b, E, f):
        H, g = qp(C, d)
        return dict(H=H, g=g, E=np.ascontiguousarray(E), f=f, A=np.ascontiguousarray(A), b=b,
                    u=np.full(len(b), INF), n=C.shape[1])

    def _result(self, r):
        px = self.proxqp
        st = r.info.status
        if st == px.PROXQP_SOLVED:
            status = "optimal"
        elif st == px.PROXQP_PRIMAL_INFEASIBLE:
            status = "infeasible"
        else:
            status = str(st)
        t = (r.info.setup_time + r.info.solve_time) * 1e-6  # ProxQP reports microseconds
        return status, np.array(r.x), t, r.info.iter

    def cold(self, s):
        st = SETTINGS["proxsuite"]
        r = self.proxqp.dense.solve(s["H"], s["g"], s["E"], s["f"], s["A"], s["b"], s["u"],
                                    eps_abs=st["eps_abs"], eps_rel=st["eps_rel"], max_iter=st["max_iter"],
                                    compute_timings=True)
        return self._result(r)

    def warm_init(self, s):
        px = self.proxqp
        self.model = px.dense.QP(s["n"], len(s["f"]), len(s["b"]))
        st = SETTINGS["proxsuite"]
        self.model.settings.eps_abs = st["eps_abs"]
        self.model.settings.eps_rel = st["eps_rel"]
        self.model.settings.max_iter = st["max_iter"]
        self.model.settings.compute_timings = True
        self.model.settings.verbose = False
        self.model.init(s["H"], s["g"], s["E"], s["f"], s["A"], s["b"], s["u"])
        self.model.settings.initial_guess = px.InitialGuess.WARM_START_WITH_PREVIOUS_RESULT

    def warm_step(self, s):
        self.model.update(s["H"], s["g"], s["E"], s["f"], s["A"], s["b"], s["u"])
        self.model.solve()
        return self._result(self.model.results)


class Osqp:
    name = "osqp"

    def __init__(self):
        import osqp

        self.osqp = osqp
        self.version = osqp.__version__

    def prepare(self, C, d, A, b, E, f):
        H, g = qp(C, d)
        M = np.vstack([E, A])
        return dict(P=dense_csc(H, upper=True), q=g, A=dense_csc(M), l=np.concatenate([f, b]),
                    u=np.concatenate([f, np.full(len(b), np.inf)]), Hd=H, Md=M)

    def _result(self, res):
        st = res.info.status
        if st == "solved":
            status = "optimal"
        elif st == "primal infeasible":
            status = "infeasible"
        else:
            status = st
        x = None if res.x is None else np.array(res.x)
        return status, x, res.info.run_time, res.info.iter

    def cold(self, s):
        prob = self.osqp.OSQP()
        prob.setup(s["P"], s["q"], s["A"], s["l"], s["u"], **SETTINGS["osqp"])
        return self._result(prob.solve())

    def warm_init(self, s):
        self.model = self.osqp.OSQP()
        self.model.setup(s["P"], s["q"], s["A"], s["l"], s["u"], warm_starting=True, **SETTINGS["osqp"])
        self.first = True

    def warm_step(self, s):
        if not self.first:
            self.model.update(q=s["q"], l=s["l"], u=s["u"], Px=csc_values(s["Hd"], True),
                              Ax=csc_values(s["Md"]))
        self.first = False
        res = self.model.solve()
        # A warm step's run_time is update + solve + polish; OSQP reports the update time separately.
        return self._result(res)


class Clarabel:
    name = "clarabel"

    def __init__(self):
        import clarabel

        self.cl = clarabel
        self.version = clarabel.__version__

    def prepare(self, C, d, A, b, E, f):
        H, g = qp(C, d)
        # Clarabel: M z + s = h, s in cones. E z = f -> zero cone; A z >= b  ->  -A z + s = -b, s >= 0.
        M = np.vstack([E, -A])
        h = np.concatenate([f, -b])
        cones = []
        if len(f):
            cones.append(self.cl.ZeroConeT(len(f)))
        if len(b):
            cones.append(self.cl.NonnegativeConeT(len(b)))
        st = self.cl.DefaultSettings()
        st.verbose = False
        for k, v in SETTINGS["clarabel"].items():
            setattr(st, k, v)
        return dict(P=dense_csc(H, upper=True), q=g, M=dense_csc(M), h=h, cones=cones, settings=st)

    def _result(self, sol):
        st = str(sol.status)
        if st == "Solved":
            status = "optimal"
        elif st == "PrimalInfeasible":
            status = "infeasible"
        else:
            status = st
        # Clarabel's solve_time excludes the constructor's set-up: the wall time is the fair number.
        return status, np.array(sol.x), None, sol.iterations

    def cold(self, s):
        solver = self.cl.DefaultSolver(s["P"], s["q"], s["M"], s["h"], s["cones"], s["settings"])
        return self._result(solver.solve())

    def warm_init(self, s):
        pass

    def warm_step(self, s):
        return self.cold(s)


ADAPTERS = {"daqp": Daqp, "quadprog": Quadprog, "proxsuite": Proxsuite, "osqp": Osqp, "clarabel": Clarabel}


def _dist_version(name):
    try:
        from importlib.metadata import version

        return version(name)
    except Exception:
        return None


def time_file(ad, path, target_s, max_reps):
    doc = load(path)
    C, d, A, b, E, f = arrays(doc)
    state = ad.prepare(C, d, A, b, E, f)
    t0 = time.perf_counter_ns()
    res = ad.cold(state)  # warm-up, and the estimate of the cost
    first = (time.perf_counter_ns() - t0) * 1e-9
    reps = int(max(5 if first < 0.05 else 1, min(max_reps, target_s / max(first, 1e-7))))
    walls, internals = [], []
    for _ in range(reps):
        t0 = time.perf_counter_ns()
        res = ad.cold(state)
        walls.append(time.perf_counter_ns() - t0)
        if res[2] is not None:
            internals.append(res[2])
    status, x, _, iters = res
    out = {"file": path, "solver": ad.name, "status": status, "reps": reps,
           "us_wall": statistics.median(walls) * 1e-3,
           "us_internal": statistics.median(internals) * 1e6 if internals else None,
           "iterations": iters}
    if x is not None and status == "optimal":
        out["x"] = [float(v) for v in x]
    return out


def run_sequence(ad, seq_path, out_path, limit):
    with open(seq_path) as fh:
        docs = [json.loads(line) for i, line in enumerate(fh) if limit is None or i < limit]
    states = [ad.prepare(*arrays(doc)) for doc in docs]
    ad.warm_init(states[0])
    walls, internals, steps = [], [], []
    for s in states:
        t0 = time.perf_counter_ns()
        res = ad.warm_step(s)
        walls.append(time.perf_counter_ns() - t0)
        if res[2] is not None:
            internals.append(res[2] * 1e6)
        status, x, _, iters = res
        steps.append({"status": status, "x": None if x is None else [float(v) for v in x],
                      "iterations": iters})
    with open(out_path, "w") as fh:
        json.dump({"solver": ad.name, "steps": steps}, fh)
    w = sorted(v * 1e-3 for v in walls)
    summary = {"solver": ad.name, "steps": len(w), "us_wall_median": statistics.median(w),
               "us_wall_p99": w[min(len(w) - 1, int(0.99 * len(w)))], "us_wall_max": w[-1],
               "us_internal_median": statistics.median(internals) if internals else None,
               "not_optimal": sum(1 for s in steps if s["status"] != "optimal")}
    return summary


def main():
    args = sys.argv[1:]
    if len(args) < 2 or args[0] not in ADAPTERS:
        print(__doc__)
        sys.exit(2)
    ad = ADAPTERS[args[0]]()
    mode = args[1]
    rest = args[2:]

    def opt(name, default, conv):
        if name in rest:
            i = rest.index(name)
            v = conv(rest[i + 1])
            del rest[i : i + 2]
            return v
        return default

    settings = {k: v for k, v in SETTINGS.items() if k.startswith(ad.name)}
    print(json.dumps({"solver": ad.name, "version": ad.version, "settings": settings}), flush=True)
    if mode == "files":
        target = opt("--target-ms", 150.0, float) * 1e-3
        max_reps = opt("--max-reps", 20000, int)
        for path in rest:
            print(json.dumps(time_file(ad, path, target, max_reps)), flush=True)
    elif mode == "sequence":
        limit = opt("--limit", None, int)
        print(json.dumps(run_sequence(ad, rest[0], rest[1], limit)), flush=True)
    else:
        print(__doc__)
        sys.exit(2)


if __name__ == "__main__":
    main()
