"""The reference answer of a corpus problem, found by one solver and confirmed by independent methods.

Optimal problems:
  1. Clarabel (interior point, tight tolerances) on the lifted form min ||r||^2, r = C x - d, gives the
     active set (rows with a normalised slack below ACTIVE_TOL).
  2. The face solve: min ||C x - d||^2 on an independent subset of the active rows and the equalities, solved
     as its KKT system in mpmath at MP_DPS digits when C has full rank on the face (x unique), else in floats
     by minimum-norm least squares.
  3. The KKT check of that point: every row of A, the bounds and E hold (to FEAS_TOL relative to the row's
     norm, or 1e-25 in mpmath for the accuracy subset), and the gradient C^T (C x - d) is a combination of the
     active rows with non-negative inequality multipliers (non-negative least squares over every active row,
     so that dependent active rows are allowed), residual <= STAT_TOL relative.
  4. DAQP (a dual active-set solver) and Clarabel's own answer: objectives within AGREE_TOL relative.
  A reference is written only when step 3 passes and at least one solver of step 4 agrees.

Infeasible problems: Clarabel reports primal infeasibility, DAQP reports infeasibility, and a Farkas
certificate (y >= 0 on inequalities and bounds, free on equalities, y^T [A; E] = 0, y^T [b; f] = 1) is found
by HiGHS (scipy's linprog) and checked in floats. The kind of contradiction (equalities, inequalities, both)
follows from the least-squares residual of E x = f and a second certificate on the consistent part.
"""
import mpmath
import numpy as np
import scipy.linalg
import scipy.optimize
import scipy.sparse as sp

import clarabel
import daqp

ACTIVE_TOL = 1e-7
FEAS_TOL = 1e-9
STAT_TOL = 1e-9
AGREE_TOL = 1e-6
MP_DPS = 60
REF_DIGITS = 34


class ReferenceError(Exception):
    pass


def standard_form(p):
    """(C, d, G, h, E, f, names): the bounds appended to A as rows, each row of G x >= h named as the CLI
    names it (A<i>, lower<j>, upper<j>)."""
    c = np.array(p["C"], dtype=float).reshape(len(p["C"]), -1)
    n = c.shape[1] if p["C"] else len((p["A"] or p["E"])[0])
    c = c.reshape(-1, n)
    d = np.array(p["d"], dtype=float)
    g = [list(r) for r in p["A"]]
    h = list(p["b"])
    names = [f"A{i}" for i in range(len(g))]
    for key, sign in (("lower", 1.0), ("upper", -1.0)):
        for j, v in enumerate(p.get(key) or []):
            if v is not None:
                row = [0.0] * n
                row[j] = sign
                g.append(row)
                h.append(sign * v)
                names.append(f"{key}{j}")
    g = np.array(g, dtype=float).reshape(-1, n)
    e = np.array(p["E"], dtype=float).reshape(-1, n)
    return c, d, g, np.array(h), e, np.array(p["f"], dtype=float), names


def row_norms(m):
    return np.maximum(np.linalg.norm(m, axis=1), 1e-300)


def clarabel_solve(c, d, g, h, e, f):
    """Clarabel on min ||r||^2 s.t. C x - r = d, E x = f, G x >= h (variables [x; r])."""
    m, n = c.shape
    p = sp.block_diag([sp.csc_matrix((n, n)), 2.0 * sp.identity(m)], format="csc")
    q = np.zeros(n + m)
    rows = [sp.hstack([sp.csc_matrix(c), -sp.identity(m)])]
    rhs = [d]
    cones = []
    if m:
        cones.append(clarabel.ZeroConeT(m))
    if e.shape[0]:
        rows.append(sp.hstack([sp.csc_matrix(e), sp.csc_matrix((e.shape[0], m))]))
        rhs.append(f)
        cones.append(clarabel.ZeroConeT(e.shape[0]))
    if g.shape[0]:
        rows.append(sp.hstack([sp.csc_matrix(-g), sp.csc_matrix((g.shape[0], m))]))
        rhs.append(-h)
        cones.append(clarabel.NonnegativeConeT(g.shape[0]))
    a = sp.vstack(rows, format="csc")
    settings = clarabel.DefaultSettings()
    settings.verbose = False
    settings.tol_gap_abs = settings.tol_gap_rel = settings.tol_feas = 1e-12
    settings.tol_infeas_abs = settings.tol_infeas_rel = 1e-12
    settings.max_iter = 400
    sol = clarabel.DefaultSolver(sp.triu(p, format="csc"), q, a, np.concatenate(rhs), cones, settings).solve()
    return str(sol.status), np.array(sol.x[:n])


def daqp_solve(c, d, g, h, e, f):
    """DAQP on 1/2 x^T (2 C^T C) x - 2 d^T C x; proximal regularisation when C^T C is singular."""
    n = c.shape[1]
    hess = 2.0 * c.T @ c
    lin = -2.0 * c.T @ d
    a = np.vstack([g, e]) if (g.shape[0] or e.shape[0]) else np.zeros((0, n))
    upper = np.concatenate([np.full(g.shape[0], 1e30), f])
    lower = np.concatenate([h, f])
    sense = np.concatenate([np.zeros(g.shape[0]), np.full(e.shape[0], 5)]).astype(np.int32)
    singular = np.linalg.matrix_rank(hess) < n
    x, _, flag, _ = daqp.solve(hess, lin, a, upper, lower, sense, eps_prox=1e-6 if singular else 0.0)
    return flag, np.array(x)


def independent_rows(m, tol=1e-10):
    """Indices of a maximal independent subset of the rows of m (column-pivoted QR of m^T)."""
    if m.shape[0] == 0:
        return []
    _, r, piv = scipy.linalg.qr(m.T, mode="economic", pivoting=True)
    diag = np.abs(np.diag(r))
    rank = int(np.sum(diag > tol * max(diag[0], 1e-300)))
    return sorted(piv[:rank].tolist())


def face_solve_mp(c, d, m, r):
    """x minimising ||C x - d|| on M x = r, in mpmath: the KKT system [C^T C, M^T; M, 0] [x; -y] = [C^T d; r]
    (at MP_DPS digits the squared conditioning costs nothing). Returns (x, y) as mpmath matrices, or None when
    the system is singular (x not unique)."""
    mpmath.mp.dps = MP_DPS
    n = c.shape[1]
    k = m.shape[0]
    cm = mpmath.matrix(c.tolist()) if c.size else mpmath.zeros(0, n)
    mm = mpmath.matrix(m.tolist()) if k else None
    ctc = cm.T * cm
    ctd = cm.T * mpmath.matrix(d.tolist())
    kkt = mpmath.zeros(n + k, n + k)
    rhs = mpmath.zeros(n + k, 1)
    for i in range(n):
        rhs[i] = ctd[i]
        for j in range(n):
            kkt[i, j] = ctc[i, j]
    for i in range(k):
        rhs[n + i] = mpmath.mpf(r[i])
        for j in range(n):
            kkt[n + i, j] = mm[i, j]
            kkt[j, n + i] = mm[i, j]
    try:
        sol = mpmath.lu_solve(kkt, rhs)
    except ZeroDivisionError:
        return None
    # Reject a numerically singular system: the residual of the solve must be tiny at these digits.
    res = mpmath.norm(kkt * sol - rhs)
    if res > mpmath.mpf(10) ** (-MP_DPS // 2) * (1 + mpmath.norm(rhs)):
        return None
    x = mpmath.matrix([sol[i] for i in range(n)])
    y = mpmath.matrix([-sol[n + i] for i in range(k)]) if k else None
    # The KKT matrix is invertible exactly when C has full rank on the face's null space: check that C has
    # full rank there in floats too (a singular system may solve with a tiny pivot).
    if k:
        null = scipy.linalg.null_space(m)
        cz = c @ null if null.size else np.zeros((c.shape[0], 0))
    else:
        cz = c
    if cz.shape[1] and np.linalg.matrix_rank(cz, tol=1e-13 * max(np.linalg.norm(c), 1.0)) < cz.shape[1]:
        return None
    return x, y


def face_solve_float(c, d, m, r):
    """Minimum-norm solution of the (singular) KKT system in floats."""
    n = c.shape[1]
    k = m.shape[0]
    kkt = np.block([[c.T @ c, m.T], [m, np.zeros((k, k))]]) if k else c.T @ c
    rhs = np.concatenate([c.T @ d, r]) if k else c.T @ d
    sol = np.linalg.lstsq(kkt, rhs, rcond=1e-14)[0]
    return sol[:n]


def kkt_check(c, d, g, h, e, f, x, active):
    """Primal feasibility and dual feasibility by non-negative least squares on the active rows; returns the
    worst normalised violation and the stationarity residual relative to the gradient's scale."""
    viol = 0.0
    if g.shape[0]:
        viol = max(viol, float(np.max(np.maximum(h - g @ x, 0.0) / row_norms(g))))
    if e.shape[0]:
        viol = max(viol, float(np.max(np.abs(e @ x - f) / row_norms(e))))
    grad = 2.0 * c.T @ (c @ x - d)
    # grad = G_S^T lam + E^T mu, lam >= 0, mu free (as mu+ - mu-).
    cols = [g[i] for i in active] + [row for row in e] + [-row for row in e]
    if cols:
        basis = np.array(cols).T
        coef, res = scipy.optimize.nnls(basis, grad, maxiter=50 * basis.shape[1])
    else:
        res = float(np.linalg.norm(grad))
    scale = 2.0 * np.linalg.norm(c) * (np.linalg.norm(c) * np.linalg.norm(x) + np.linalg.norm(d)) + 1e-300
    return viol, res / scale


def face_reference(c, d, g, h, e, f, xs, tol):
    """The face of the rows active at xs (normalised slack <= tol), solved and checked; None when the check
    fails. Returns (x, mp, kind, active, keep, violation, stationarity)."""
    slack = (g @ xs - h) / row_norms(g) if g.shape[0] else np.zeros(0)
    active = [i for i in range(g.shape[0]) if slack[i] <= tol * (1.0 + abs(h[i]) / row_norms(g)[i])]
    m_all = np.vstack([e, g[active]]) if active else e
    r_all = np.concatenate([f, h[active]])
    keep = independent_rows(m_all)
    m, r = m_all[keep], r_all[keep]
    mp = face_solve_mp(c, d, m, r)
    if mp is not None:
        x = np.array([float(v) for v in mp[0]])
        kind = "unique"
    else:
        x = face_solve_float(c, d, m, r)
        kind = "not_unique"
    viol, stat = kkt_check(c, d, g, h, e, f, x, active)
    if viol > FEAS_TOL or stat > STAT_TOL:
        return None
    return x, mp, kind, active, keep, viol, stat


def objective(c, d, x):
    r = c @ x - d
    return float(r @ r)


def farkas(g, h, e, f):
    """A Farkas certificate by LP, or None: y_G >= 0, y_E = y+ - y-, G^T y_G + E^T y_E = 0, h^T y_G + f^T y_E = 1,
    minimising the sum of |y| (a sparse certificate)."""
    ng, ne = g.shape[0], e.shape[0]
    n = g.shape[1] if ng else e.shape[1]
    a_eq = np.vstack([np.hstack([g.T, e.T, -e.T]), np.concatenate([h, f, -f])[None, :]])
    b_eq = np.concatenate([np.zeros(n), [1.0]])
    res = scipy.optimize.linprog(np.ones(ng + 2 * ne), A_eq=a_eq, b_eq=b_eq, bounds=(0, None), method="highs")
    if res.status != 0:
        return None
    y = res.x
    yg, ye = y[:ng], y[ng : ng + ne] - y[ng + ne :]
    resid = np.linalg.norm(g.T @ yg + e.T @ ye)
    scale = np.linalg.norm(yg) * max(np.linalg.norm(g), 1.0) + np.linalg.norm(ye) * max(np.linalg.norm(e), 1.0)
    if resid > 1e-9 * scale or abs(h @ yg + f @ ye - 1.0) > 1e-9:
        raise ReferenceError(f"Farkas certificate residual {resid:e}")
    return yg, ye


def mp_str(v):
    return mpmath.nstr(v, REF_DIGITS, min_fixed=-mpmath.inf, max_fixed=mpmath.inf) if v != 0 else "0"


def reference(p):
    """The `expected` and `meta` entries of a problem file."""
    c, d, g, h, e, f, names = standard_form(p)
    n = c.shape[1]
    status, xc = clarabel_solve(c, d, g, h, e, f)
    if status in ("Solved", "AlmostSolved") and c.size and 1e-20 * float(d @ d) < objective(c, d, xc) < 1e-6:
        # A tiny optimal objective is below Clarabel's absolute tolerances: solve the same problem with the
        # objective scaled up (min ||(C x - d) / s||^2 has the same minimisers).
        s = np.sqrt(objective(c, d, xc))
        status, xc = clarabel_solve(c / s, d / s, g, h, e, f)
    flag, xd = daqp_solve(c, d, g, h, e, f)
    meta = {"n": n, "rows_C": c.shape[0], "rows_A": len(p["A"]), "rows_E": e.shape[0]}
    if status == "PrimalInfeasible":
        return infeasible_reference(p, g, h, e, f, names, flag, meta)
    if status not in ("Solved", "AlmostSolved"):
        raise ReferenceError(f"Clarabel: {status}")
    found = None
    for source, xs in (("clarabel", xc), ("daqp", xd if flag == 1 else None)):
        if xs is None:
            continue
        for tol in (ACTIVE_TOL, 1e-9, 1e-5, 1e-11, 1e-3):
            found = face_reference(c, d, g, h, e, f, xs, tol)
            if found is not None:
                break
        if found is not None:
            break
    if found is None:
        raise ReferenceError("no active set of Clarabel's or DAQP's point passes the KKT check")
    x, mp, kind, active, keep, viol, stat = found
    confirmed = [f"{source}(active set)", f"mpmath({MP_DPS} digits) face solve" if mp else "float minimum-norm face solve", "kkt(nnls)"]
    obj = objective(c, d, x)
    agree = []
    for solver, xs, ok in (("clarabel", xc, True), ("daqp", xd, flag == 1)):
        if ok and abs(objective(c, d, xs) - obj) <= AGREE_TOL * abs(obj) + 1e-12 * float(d @ d):
            agree.append(solver)
    if not agree:
        raise ReferenceError(f"no solver agrees with objective {obj:e}")
    confirmed += agree
    expected = {"status": "optimal", "objective": obj, "x": x.tolist(), "x_kind": kind}
    if kind == "unique":
        cond = float(np.linalg.cond(c)) if c.shape[0] >= n else float("inf")
        expected["x_tol"] = float(max(1e-8, 1000.0 * cond * np.finfo(float).eps)) if np.isfinite(cond) else 1e-8
        if np.isfinite(cond):
            meta["cond_C"] = cond
    if p["accuracy"]:
        if mp is None:
            raise ReferenceError("accuracy problem without a unique x")
        x_mp = mp[0]
        # Primal check in mpmath: every row at the 60-digit point.
        mpmath.mp.dps = MP_DPS
        worst = mpmath.mpf(0)
        for i in range(g.shape[0]):
            v = sum(mpmath.mpf(g[i, j]) * x_mp[j] for j in range(n)) - mpmath.mpf(h[i])
            worst = max(worst, -v / mpmath.mpf(float(row_norms(g)[i])))
        for i in range(e.shape[0]):
            v = sum(mpmath.mpf(e[i, j]) * x_mp[j] for j in range(n)) - mpmath.mpf(f[i])
            worst = max(worst, abs(v))
        if worst > mpmath.mpf(10) ** -25:
            raise ReferenceError(f"mpmath violation {worst}")
        y_mp = mp[1]
        n_eq = len([i for i in keep if i < e.shape[0]])
        if y_mp is not None and any(y_mp[i] < -mpmath.mpf(10) ** -30 for i in range(n_eq, len(keep))):
            raise ReferenceError("a negative inequality multiplier at the 60-digit point")
        expected["x_digits"] = [mp_str(v) for v in x_mp]
        meta["mp_violation"] = float(worst)
    meta.update({"confirmed_by": confirmed, "max_violation_of_x": viol, "stationarity": stat, "active": len(active)})
    return expected, meta


def infeasible_reference(p, g, h, e, f, names, flag, meta):
    cert = farkas(g, h, e, f)
    if cert is None:
        raise ReferenceError("Clarabel says infeasible, the LP finds no certificate")
    confirmed = ["clarabel", "farkas(highs)"]
    if flag == -1:
        confirmed.append("daqp")
    yg, ye = cert
    rows = [names[i] for i in range(len(yg)) if yg[i] > 1e-12] + [f"E{i}" for i in range(len(ye)) if abs(ye[i]) > 1e-12]
    kind = "inequalities"
    if e.shape[0]:
        x_ls = np.linalg.lstsq(e, f, rcond=1e-12)[0]
        if np.linalg.norm(e @ x_ls - f) > 1e-9 * (1.0 + np.linalg.norm(f)):
            kind = "equalities"
            # Inequalities against the least-squares compromise of the equalities: contradictory too?
            if g.shape[0] and farkas(g, h, e, e @ x_ls) is not None:
                kind = "both"
    meta.update({"confirmed_by": confirmed, "certificate_rows": rows})
    return {"status": "infeasible", "contradiction": kind}, meta
