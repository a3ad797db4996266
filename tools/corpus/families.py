"""The problem families of the regression corpus, as pure-Python data (lists of floats).

Pure Python on purpose, with one `random.Random` per problem seeded from the corpus seed and the problem's
name: the problem data are then the same bytes on every machine and with every numpy/BLAS version (numpy only
computes the references, in `reference.py`). The 7-joint arm is the Panda of `bench/arm.py`.

Every builder returns a dict with the keys of the project's problem files (`C`, `d`, `A`, `b`, `E`, `f`, and
`lower`/`upper` where a family uses bounds, `None` meaning unbounded), plus `family` and `accuracy` (True for
the problems whose reference is also computed to 34 digits and whose x is graded to `x_tol`).

Minimise ||C x - d||^2 subject to A x >= b, E x = f, lower <= x <= upper.
"""
import math
import os
import random
import sys
import zlib

sys.path.insert(0, os.path.join(os.path.dirname(os.path.abspath(__file__)), "..", "..", "bench"))
import arm  # noqa: E402

GAIN = 20.0  # 1/s: a plane row asks n^T v >= -GAIN * gap
POSITION_GAIN = 10.0  # 1/s: joint position limits as velocity rows x_j >= POSITION_GAIN (q_min - q)


def rng_for(seed, name):
    """One generator per problem: adding or removing a problem changes no other problem's data."""
    return random.Random(seed * 1_000_003 + zlib.crc32(name.encode()))


# ---- small pure-Python linear algebra -------------------------------------------------------------------


def zeros(r, c):
    return [[0.0] * c for _ in range(r)]


def eye(n, scale=1.0):
    return [[scale if i == j else 0.0 for j in range(n)] for i in range(n)]


def matvec(m, x):
    return [sum(a * b for a, b in zip(row, x)) for row in m]


def matmul(a, b):
    bt = list(zip(*b))
    return [[sum(x * y for x, y in zip(row, col)) for col in bt] for row in a]


def pad(row, n, at=0):
    """The row placed at column `at` of an n-column row."""
    out = [0.0] * n
    out[at : at + len(row)] = row
    return out


def unit(rng, k):
    v = [rng.gauss(0.0, 1.0) for _ in range(k)]
    s = math.sqrt(sum(a * a for a in v))
    return [a / s for a in v]


def householder_product(rng, n, reflections=3):
    """A random orthogonal n x n matrix: a product of Householder reflections I - 2 v v^T."""
    q = eye(n)
    for _ in range(reflections):
        v = unit(rng, n)
        h = [[(1.0 if i == j else 0.0) - 2.0 * v[i] * v[j] for j in range(n)] for i in range(n)]
        q = matmul(q, h)
    return q


def random_config(rng, spread=0.35):
    return [qh + rng.uniform(-spread, spread) for qh in arm.Q_HOME]


# ---- rows of a velocity-IK tableau ----------------------------------------------------------------------


def joint_velocity_rows(n, at=0):
    """14 rows x_j >= -v_max_j and -x_j >= -v_max_j for the 7 joints starting at column `at`."""
    a, b = [], []
    for j in range(7):
        a.append(pad([1.0], n, at + j))
        b.append(-arm.V_MAX[j])
        a.append(pad([-1.0], n, at + j))
        b.append(-arm.V_MAX[j])
    return a, b


def joint_position_rows(q, n, at=0):
    """14 rows keeping the joints inside their position limits: x_j >= k (q_min - q), -x_j >= -k (q_max - q)."""
    a, b = [], []
    for j in range(7):
        a.append(pad([1.0], n, at + j))
        b.append(POSITION_GAIN * (arm.Q_MIN[j] - q[j]))
        a.append(pad([-1.0], n, at + j))
        b.append(-POSITION_GAIN * (arm.Q_MAX[j] - q[j]))
    return a, b


def velocity_bounds(n, at=0):
    lower, upper = [None] * n, [None] * n
    for j in range(7):
        lower[at + j] = -arm.V_MAX[j]
        upper[at + j] = arm.V_MAX[j]
    return lower, upper


def plane(rng, jp, push, gap, n, at=0):
    """A plane against the push direction: n^T J_p x >= -GAIN gap (gap < 0: inside, pushed out)."""
    normal = arm.normalize([-push[k] + 0.8 * rng.gauss(0.0, 1.0) for k in range(3)])
    row = [sum(normal[k] * jp[k][j] for k in range(3)) for j in range(7)]
    return pad(row, n, at), -GAIN * gap


def twist(rng, speed, omega):
    return [speed * a for a in unit(rng, 3)] + [omega * a for a in unit(rng, 3)]


def ik_objective(jac, tw, damping, n, at=0):
    """C = [J; damping I] on the 7 joint columns at `at`, d = [twist; 0]."""
    c = [pad(r, n, at) for r in jac] + [pad([damping], n, at + j) for j in range(7)]
    return c, list(tw) + [0.0] * 7


def problem(family, c, d, a=(), b=(), e=(), f=(), lower=None, upper=None, accuracy=False):
    return {
        "family": family,
        "C": [list(r) for r in c],
        "d": list(d),
        "A": [list(r) for r in a],
        "b": list(b),
        "E": [list(r) for r in e],
        "f": list(f),
        "lower": lower,
        "upper": upper,
        "accuracy": accuracy,
    }


def robot_rows(rng, q, jac, tw, n, planes, gaps, with_bounds):
    """Joint velocity limits (rows, or bounds when `with_bounds`), joint position rows and `planes` planes on
    the flange, the wrist and the elbow, each gap drawn from `gaps`."""
    pushes = arm.normalize(tw[:3])
    a, b = joint_position_rows(q, n)
    lower = upper = None
    if with_bounds:
        lower, upper = velocity_bounds(n)
    else:
        va, vb = joint_velocity_rows(n)
        a, b = va + a, vb + b
    points = [jac[:3], arm.wrist(q)[1], arm.elbow(q)[1]]
    for i in range(planes):
        r, rhs = plane(rng, points[i % 3], pushes, rng.uniform(*gaps), n)
        a.append(r)
        b.append(rhs)
    return a, b, lower, upper


# ---- families -------------------------------------------------------------------------------------------


def robot(rng, k, saturated=False):
    q = random_config(rng)
    _, _, jac = arm.flange(q)
    tw = twist(rng, 20.0, 30.0) if saturated else twist(rng, rng.uniform(0.05, 0.3), rng.uniform(0.1, 0.6))
    c, d = ik_objective(jac, tw, rng.uniform(0.01, 0.1), 7)
    a, b, lo, up = robot_rows(rng, q, jac, tw, 7, 3 + k % 4, (0.0, 0.02), with_bounds=k % 2 == 1)
    return problem("robot", c, d, a, b, lower=lo, upper=up)


def robot_eq(rng, k):
    """The tool's orientation held by 3 equality rows (the angular rows of J, f = 0)."""
    q = random_config(rng)
    _, _, jac = arm.flange(q)
    tw = twist(rng, rng.uniform(0.05, 0.3), 0.0)
    c, d = ik_objective(jac[:3], tw[:3], rng.uniform(0.01, 0.1), 7)
    a, b, lo, up = robot_rows(rng, q, jac, tw, 7, 3 + k % 3, (0.0, 0.02), with_bounds=k % 2 == 0)
    return problem("robot_eq", c, d, a, b, jac[3:], [0.0] * 3, lo, up)


def robot_dual(rng, k):
    """Two arms carrying one object: n = 26 (7 + 7 joints, 12 plane slacks), 80 rows, 6 equalities (the two
    tools move together)."""
    n = 26
    qs = [random_config(rng), random_config(rng)]
    jacs = [arm.flange(q)[2] for q in qs]
    tw = twist(rng, rng.uniform(0.05, 0.2), rng.uniform(0.1, 0.4))
    damping = rng.uniform(0.02, 0.1)
    slack_weight = rng.uniform(3.0, 30.0)
    c, d = [], []
    for arm_i in range(2):
        ci, di = ik_objective(jacs[arm_i], tw, damping, n, 7 * arm_i)
        c += ci
        d += di
    c += [pad([slack_weight], n, 14 + i) for i in range(12)]
    d += [0.0] * 12
    a, b = [], []
    for arm_i in range(2):
        va, vb = joint_velocity_rows(n, 7 * arm_i)
        pa, pb = joint_position_rows(qs[arm_i], n, 7 * arm_i)
        a += va + pa
        b += vb + pb
    push = arm.normalize(tw[:3])
    for i in range(12):
        arm_i = i % 2
        r, rhs = plane(rng, jacs[arm_i][:3], push, rng.uniform(-0.005, 0.01), n, 7 * arm_i)
        r[14 + i] = 1.0
        a.append(r)
        b.append(rhs)
    for i in range(12):
        a.append(pad([1.0], n, 14 + i))
        b.append(0.0)
    e = [pad(jacs[0][r], n) for r in range(6)]
    for r in range(6):
        e[r][7:14] = [-v for v in jacs[1][r]]
    return problem("robot_dual", c, d, a, b, e, [0.0] * 6)


def slack(rng, k, slack_weight=None):
    """n = 13: 7 joints and 6 slacks softening 6 planes that ask for more motion than the twist gives,
    0 <= s <= s_max (as bounds for odd k, as rows for even k)."""
    n = 13
    q = random_config(rng)
    _, _, jac = arm.flange(q)
    tw = twist(rng, rng.uniform(0.05, 0.2), rng.uniform(0.1, 0.4))
    w = slack_weight if slack_weight is not None else rng.uniform(1.0, 10.0)
    c, d = ik_objective(jac, tw, rng.uniform(0.02, 0.1), n)
    c += [pad([w], n, 7 + i) for i in range(6)]
    d += [0.0] * 6
    a, b, _, _ = robot_rows(rng, q, jac, tw, n, 0, (0.0, 0.0), with_bounds=False)
    push = arm.normalize(tw[:3])
    for i in range(6):
        r, rhs = plane(rng, jac[:3] if i % 2 == 0 else arm.wrist(q)[1], push, rng.uniform(-0.02, -0.002), n)
        r[7 + i] = 1.0
        a.append(r)
        b.append(rhs)
    s_max = rng.uniform(0.2, 0.5)
    lower = upper = None
    if k % 2 == 1:
        lower = [None] * 7 + [0.0] * 6
        upper = [None] * 7 + [s_max] * 6
    else:
        for i in range(6):
            a.append(pad([1.0], n, 7 + i))
            b.append(0.0)
            a.append(pad([-1.0], n, 7 + i))
            b.append(-s_max)
    return problem("slack" if slack_weight is None else "badly_scaled", c, d, a, b, lower=lower, upper=upper)


def slack_conflict(rng, k):
    """Pairs of opposing planes on the flange, feasible only through their slacks (n = 9, 11, 13)."""
    pairs = 1 + k % 3
    n = 7 + 2 * pairs
    q = random_config(rng)
    _, _, jac = arm.flange(q)
    tw = twist(rng, rng.uniform(0.05, 0.2), rng.uniform(0.1, 0.4))
    c, d = ik_objective(jac, tw, rng.uniform(0.02, 0.1), n)
    c += [pad([rng.uniform(1.0, 5.0)], n, 7 + i) for i in range(2 * pairs)]
    d += [0.0] * (2 * pairs)
    a, b = joint_velocity_rows(n)
    for p in range(pairs):
        normal = unit(rng, 3)
        row = [sum(normal[i] * jac[i][j] for i in range(3)) for j in range(7)]
        need = rng.uniform(0.05, 0.3)
        for sign, col in ((1.0, 7 + 2 * p), (-1.0, 8 + 2 * p)):
            r = pad([sign * v for v in row], n)
            r[col] = 1.0
            a.append(r)
            b.append(need)
    for i in range(2 * pairs):
        a.append(pad([1.0], n, 7 + i))
        b.append(0.0)
    return problem("slack_infeasible_unless_slack", c, d, a, b)


def infeasible_planes(rng, k):
    """Two opposing hard planes whose half-spaces do not meet, among the usual robot rows."""
    q = random_config(rng)
    _, _, jac = arm.flange(q)
    tw = twist(rng, rng.uniform(0.05, 0.3), rng.uniform(0.1, 0.4))
    c, d = ik_objective(jac, tw, 0.05, 7)
    a, b, lo, up = robot_rows(rng, q, jac, tw, 7, 2 + k % 3, (0.0, 0.02), with_bounds=k % 2 == 1)
    normal = unit(rng, 3)
    row = [sum(normal[i] * jac[i][j] for i in range(3)) for j in range(7)]
    a += [row, [-v for v in row]]
    b += [0.1, 0.05]  # n^T v >= 0.1 and n^T v <= -0.05
    return problem("infeasible", c, d, a, b, lower=lo, upper=up)


def infeasible_box(rng):
    q = random_config(rng)
    _, _, jac = arm.flange(q)
    c, d = ik_objective(jac, twist(rng, 0.1, 0.1), 0.05, 7)
    a, b, _, _ = robot_rows(rng, q, jac, twist(rng, 0.1, 0.1), 7, 3, (0.0, 0.02), False)
    a += [pad([1.0], 7, 3), pad([-1.0], 7, 3)]
    b += [0.5, -0.2]  # 0.5 <= x_3 <= 0.2
    return problem("infeasible", c, d, a, b)


def infeasible_speed(rng):
    """A clearance row asking for more speed than the joint velocity bounds allow."""
    q = random_config(rng)
    _, _, jac = arm.flange(q)
    c, d = ik_objective(jac, twist(rng, 0.1, 0.1), 0.05, 7)
    lo, up = velocity_bounds(7)
    a, b = joint_position_rows(q, 7)
    r, _ = plane(rng, jac[:3], unit(rng, 3), 0.0, 7)
    a.append(r)
    b.append(25.0)
    return problem("infeasible", c, d, a, b, lower=lo, upper=up)


def infeasible_simplex(rng):
    """x >= 0 and sum x <= -1 (n = 10)."""
    n = 10
    c = [[rng.uniform(-1, 1) for _ in range(n)] for _ in range(6)]
    d = [rng.uniform(-1, 1) for _ in range(6)]
    a = [pad([1.0], n, j) for j in range(n)] + [[-1.0] * n]
    return problem("infeasible", c, d, a, [0.0] * n + [1.0])


def eq_vs_ineq(rng):
    """x_0 + x_1 = 3 against x_0 + x_1 <= 1 (n = 6)."""
    n = 6
    c = eye(n)
    d = [rng.uniform(-1, 1) for _ in range(n)]
    return problem("infeasible", c, d, [pad([-1.0, -1.0], n)], [-1.0], [pad([1.0, 1.0], n)], [3.0])


def eq_inconsistent(rng, k, both=False):
    """3 orientation rows plus a duplicate of one with another right-hand side (k = 0, 1), or a linear
    combination of two with an inconsistent right-hand side (k = 2); `both` adds opposing planes too."""
    q = random_config(rng)
    _, _, jac = arm.flange(q)
    tw = twist(rng, 0.1, 0.0)
    c, d = ik_objective(jac[:3], tw[:3], 0.05, 7)
    a, b, _, _ = robot_rows(rng, q, jac, tw, 7, 3, (0.0, 0.02), False)
    e = [list(r) for r in jac[3:]]
    f = [0.0, 0.0, 0.0]
    if k < 2:
        e.append(list(e[k]))
        f.append(0.01 * (k + 1))
    else:
        e.append([2.0 * u + 0.5 * v for u, v in zip(e[0], e[1])])
        f.append(0.02)
    family = "inconsistent_equalities"
    if both:
        row = jac[0]
        a += [list(row), [-v for v in row]]
        b += [0.1, 0.05]
        family = "infeasible"
    return problem(family, c, d, a, b, e, f)


def duplicate_rows(rng, k):
    """Each plane row twice, and scaled copies (x 3 and x 0.5) of some: many dependent active rows."""
    q = random_config(rng)
    _, _, jac = arm.flange(q)
    tw = twist(rng, rng.uniform(1.0, 3.0), rng.uniform(1.0, 3.0))
    c, d = ik_objective(jac, tw, 0.05, 7)
    a, b, _, _ = robot_rows(rng, q, jac, tw, 7, 6, (0.0, 0.005), False)
    planes = list(zip(a[-6:], b[-6:]))
    for i, (r, rhs) in enumerate(planes):
        scale = [1.0, 3.0, 0.5][(i + k) % 3]
        a.append([scale * v for v in r])
        b.append(scale * rhs)
        if i % 2 == 0:
            a.append(list(r))
            b.append(rhs)
    return problem("degenerate", c, d, a, b)


def vertex_overdetermined(rng, n):
    """n + 3 rows through the vertex v (n independent ones and 3 positive combinations of them), the
    unconstrained optimum inside their normal cone: x = v with every row active."""
    v = [rng.uniform(-1, 1) for _ in range(n)]
    rows = [[rng.uniform(-1, 1) for _ in range(n)] for _ in range(n)]
    for _ in range(3):
        w = [rng.uniform(0.2, 1.0) for _ in range(n)]
        rows.append([sum(w[i] * rows[i][j] for i in range(n)) for j in range(n)])
    b = matvec(rows, v)
    t = rng.uniform(0.5, 2.0)
    d = [v[j] - t * sum(rows[i][j] for i in range(n)) for j in range(n)]
    return problem("degenerate", eye(n), d, rows, b)


def weakly_active(rng):
    """Rows tight at the unconstrained optimum (zero multipliers), and inactive ones (n = 5)."""
    n = 5
    v = [rng.uniform(-1, 1) for _ in range(n)]
    rows = [[rng.uniform(-1, 1) for _ in range(n)] for _ in range(7)]
    b = matvec(rows, v)
    for i in range(3, 7):
        b[i] -= rng.uniform(0.1, 1.0)
    c = [[rng.uniform(-1, 1) for _ in range(n)] for _ in range(n + 2)]
    return problem("degenerate", c, matvec(c, v), rows, b)


def redundant_equalities(rng):
    q = random_config(rng)
    _, _, jac = arm.flange(q)
    tw = twist(rng, 0.1, 0.0)
    c, d = ik_objective(jac[:3], tw[:3], 0.05, 7)
    a, b, _, _ = robot_rows(rng, q, jac, tw, 7, 4, (0.0, 0.02), False)
    e = [list(r) for r in jac[3:]]
    e.append(list(e[1]))
    e.append([2.0 * u - 0.5 * v for u, v in zip(e[0], e[2])])
    return problem("degenerate", c, d, a, b, e, [0.0] * 5)


def square_equalities(rng):
    """E square and invertible: x = E^-1 f whatever the objective (n = 6)."""
    n = 6
    e = [[rng.uniform(-1, 1) + (3.0 if i == j else 0.0) for j in range(n)] for i in range(n)]
    return problem(
        "degenerate",
        [[rng.uniform(-1, 1) for _ in range(n)] for _ in range(4)],
        [rng.uniform(-1, 1) for _ in range(4)],
        e=e,
        f=[rng.uniform(-1, 1) for _ in range(n)],
    )


def singular_arm(rng, k):
    """C = J (6 x 7, no damping) with joint 2 at zero (joints 1 and 3 aligned): C has rank 5, x is not unique."""
    q = random_config(rng)
    q[1] = 0.0
    _, _, jac = arm.flange(q)
    tw = twist(rng, rng.uniform(0.1, 0.3), rng.uniform(0.1, 0.5))
    a, b, lo, up = robot_rows(rng, q, jac, tw, 7, 3 + k, (0.0, 0.02), with_bounds=k == 1)
    return problem("rank_deficient", jac, tw, a, b, lower=lo, upper=up)


def zero_columns(rng):
    """Columns 2 and 5 appear nowhere (n = 8)."""
    n = 8
    live = [0, 1, 3, 4, 6, 7]
    c = [[rng.uniform(-1, 1) if j in live else 0.0 for j in range(n)] for _ in range(10)]
    d = [rng.uniform(-2, 2) for _ in range(10)]
    a = [[rng.uniform(-1, 1) if j in live else 0.0 for j in range(n)] for _ in range(20)]
    x0 = [rng.uniform(-1, 1) if j in live else 0.0 for j in range(n)]
    ax = matvec(a, x0)
    b = [ax[i] - (0.0 if i % 4 == 0 else rng.uniform(0.0, 1.0)) for i in range(20)]
    return problem("rank_deficient", c, d, a, b)


def wide_boxed(rng):
    """C 2 x 6 inside the box -1 <= x <= 1 (as rows): a whole face of optima."""
    n = 6
    c = [[rng.uniform(-1, 1) for _ in range(n)] for _ in range(2)]
    a, b = [], []
    for j in range(n):
        a += [pad([1.0], n, j), pad([-1.0], n, j)]
        b += [-1.0, -1.0]
    return problem("rank_deficient", c, matvec(c, [0.3] * n), a, b)


def scaled_rows(rng, sa, sc):
    """A robot problem with every other row of A scaled by sa and every other row of C by sc."""
    p = robot(rng, 2)
    p["family"] = "badly_scaled"
    for i in range(0, len(p["A"]), 2):
        p["A"][i] = [sa * v for v in p["A"][i]]
        p["b"][i] *= sa
    for i in range(0, len(p["C"]), 2):
        p["C"][i] = [sc * v for v in p["C"][i]]
        p["d"][i] *= sc
    return p


def random_dense(rng, k):
    """n = 40, 20-40 objective rows, 80 rows through a point z0 (every fourth active there, the rest slack)
    with a target beyond them, and 0, 3 or 6 equalities through z0."""
    n = 40
    m = [20, 30, 40][k]
    me = [0, 3, 6][k]
    z0 = [rng.uniform(-1, 1) for _ in range(n)]
    c = [[rng.gauss(0, 1) for _ in range(n)] for _ in range(m)]
    a = [[rng.uniform(-1, 1) for _ in range(n)] for _ in range(80)]
    az = matvec(a, z0)
    b = [az[i] - (0.0 if i % 4 == 0 else rng.uniform(0.0, 2.0)) for i in range(80)]
    target = [z - 0.3 * sum(a[i][j] for i in range(0, 80, 4)) for j, z in enumerate(z0)]
    e = [[rng.uniform(-1, 1) for _ in range(n)] for _ in range(me)]
    return problem("random_dense", c, matvec(c, target), a, b, e, matvec(e, z0))


def ill_conditioned(rng, cond, n):
    """C = U S V^T with singular values from 1 to 1/cond (m = n + 3), a few rows active at the optimum, one
    or two equalities: x is unique and its accuracy is limited by cond(C)."""
    m = n + 3
    u = householder_product(rng, m)
    v = householder_product(rng, n)
    s = [cond ** (-i / (n - 1)) for i in range(n)]
    c = [[sum(u[i][k] * s[k] * v[j][k] for k in range(n)) for j in range(n)] for i in range(m)]
    d = [rng.uniform(-1, 1) for _ in range(m)]
    x_feas = [rng.uniform(-1, 1) for _ in range(n)]
    a = [[rng.uniform(-1, 1) for _ in range(n)] for _ in range(2 * n)]
    ax = matvec(a, x_feas)
    b = [ax[i] - (0.0 if i % 3 == 0 else 0.5) for i in range(2 * n)]
    me = 1 + n % 2
    e = [[rng.uniform(-1, 1) for _ in range(n)] for _ in range(me)]
    f = matvec(e, x_feas)
    return problem("accuracy_ill_conditioned", c, d, a, b, e, f, accuracy=True)


def near_singular_arm(rng, eps):
    """C = [J; e_5^T] (7 x 7, no damping) with joint 2 at eps: joints 1 and 3 almost aligned, cond(C) ~ 1/eps;
    the joint position rows and two planes."""
    q = random_config(rng)
    q[1] = eps
    _, _, jac = arm.flange(q)
    tw = twist(rng, rng.uniform(0.1, 0.3), rng.uniform(0.1, 0.5))
    c = [list(r) for r in jac] + [pad([1.0], 7, 4)]
    d = list(tw) + [rng.uniform(-0.2, 0.2)]
    a, b, _, _ = robot_rows(rng, q, jac, tw, 7, 2, (0.0, 0.002), False)
    return problem("accuracy_near_singular_arm", c, d, a, b, accuracy=True)


def nearly_parallel(rng, angle):
    """Two rows `angle` rad apart, both active at the optimum (n = 6)."""
    n = 6
    a0 = unit(rng, n)
    w = unit(rng, n)
    dot = sum(x * y for x, y in zip(a0, w))
    w = [x - dot * y for x, y in zip(w, a0)]
    wn = math.sqrt(sum(x * x for x in w))
    a1 = [math.cos(angle) * x + math.sin(angle) * y / wn for x, y in zip(a0, w)]
    extra = [[rng.uniform(-1, 1) for _ in range(n)] for _ in range(4)]
    c = [[rng.uniform(-1, 1) + (2.0 if i == j else 0.0) for j in range(n)] for i in range(n)]
    x_free = [rng.uniform(-1, 1) for _ in range(n)]
    a = [a0, a1] + extra
    ax = matvec(a, x_free)
    b = [ax[0] + 0.5, ax[1] + 0.5] + [ax[i] - 1.0 for i in range(2, 6)]
    return problem("accuracy_nearly_parallel", c, matvec(c, x_free), a, b, accuracy=True)


def build_all(seed):
    """(name, builder) for every problem of the corpus, in a fixed order."""
    specs = []
    for k in range(8):
        specs.append((f"robot_arm7_{k}", lambda r, k=k: robot(r, k)))
    for k in range(2):
        specs.append((f"robot_saturated_{k}", lambda r, k=k: robot(r, k, saturated=True)))
    for k in range(4):
        specs.append((f"robot_eq_{k}", lambda r, k=k: robot_eq(r, k)))
    for k in range(3):
        specs.append((f"robot_dual26_{k}", lambda r, k=k: robot_dual(r, k)))
    for k in range(4):
        specs.append((f"slack_planes_{k}", lambda r, k=k: slack(r, k)))
    for k in range(4):
        specs.append((f"slack_conflict_{k}", lambda r, k=k: slack_conflict(r, k)))
    for k in range(4):
        specs.append((f"infeasible_planes_{k}", lambda r, k=k: infeasible_planes(r, k)))
    specs += [
        ("infeasible_box_contradiction", infeasible_box),
        ("infeasible_speed_vs_limits", infeasible_speed),
        ("infeasible_simplex", infeasible_simplex),
        ("infeasible_eq_vs_ineq", eq_vs_ineq),
        ("infeasible_eq_and_ineq", lambda r: eq_inconsistent(r, 0, both=True)),
        ("eq_inconsistent_dup_0", lambda r: eq_inconsistent(r, 0)),
        ("eq_inconsistent_dup_1", lambda r: eq_inconsistent(r, 1)),
        ("eq_inconsistent_combination", lambda r: eq_inconsistent(r, 2)),
        ("degen_duplicate_rows_0", lambda r: duplicate_rows(r, 0)),
        ("degen_duplicate_rows_1", lambda r: duplicate_rows(r, 1)),
        ("degen_vertex_overdetermined_n4", lambda r: vertex_overdetermined(r, 4)),
        ("degen_vertex_overdetermined_n7", lambda r: vertex_overdetermined(r, 7)),
        ("degen_vertex_overdetermined_n12", lambda r: vertex_overdetermined(r, 12)),
        ("degen_weakly_active", weakly_active),
        ("degen_eq_redundant_consistent", redundant_equalities),
        ("degen_eq_full_rank_square", square_equalities),
        ("rankdef_singular_arm_0", lambda r: singular_arm(r, 0)),
        ("rankdef_singular_arm_1", lambda r: singular_arm(r, 1)),
        ("rankdef_singular_arm_2", lambda r: singular_arm(r, 2)),
        ("rankdef_zero_columns", zero_columns),
        ("rankdef_wide_C_boxed", wide_boxed),
    ]
    for sa, sc in ((1e6, 1.0), (1e-6, 1.0), (1.0, 1e6), (1.0, 1e-6), (1e6, 1e-6)):
        specs.append((f"scaled_rows_A{sa:.0e}_C{sc:.0e}", lambda r, sa=sa, sc=sc: scaled_rows(r, sa, sc)))
    for w in (1e6, 1e-3):
        specs.append((f"scaled_slack_weight_{w:.0e}", lambda r, w=w: slack(r, 1, slack_weight=w)))
    for k in range(3):
        specs.append((f"random_dense_n40_{k}", lambda r, k=k: random_dense(r, k)))
    for cond in (1e5, 1e6, 1e7, 1e8):
        for n in (7, 13):
            specs.append((f"accuracy_ill_cond{cond:.0e}_n{n}", lambda r, c=cond, n=n: ill_conditioned(r, c, n)))
    for i, eps in enumerate((1e-3, 3e-4, 1e-4, 1e-5)):
        specs.append((f"accuracy_near_singular_arm_{i}", lambda r, e=eps: near_singular_arm(r, e)))
    for i, angle in enumerate((1e-5, 1e-6, 1e-7, 1e-8)):
        specs.append((f"accuracy_nearly_parallel_{i}", lambda r, a=angle: nearly_parallel(r, a)))
    out = []
    for name, build in specs:
        p = build(rng_for(seed, name))
        p["name"] = name
        out.append(p)
    return out
