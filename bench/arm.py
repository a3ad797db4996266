"""A 7-joint arm (the Franka Panda's modified DH parameters) in pure Python, for the problem generators.

Pure Python on purpose (no numpy): the generated problem files are then the same bytes on every machine and
every numpy/BLAS version. The parameters and conventions are those of crates/saw-controllers/tests/common/mod.rs
(linear rows of the Jacobian first, base frame, at the point's origin).
"""
import math

# (a, d, alpha) per joint, Craig's modified DH convention; then the flange offset along z.
DH = [
    (0.0, 0.333, 0.0),
    (0.0, 0.0, -math.pi / 2),
    (0.0, 0.316, math.pi / 2),
    (0.0825, 0.0, math.pi / 2),
    (-0.0825, 0.384, -math.pi / 2),
    (0.0, 0.0, math.pi / 2),
    (0.088, 0.0, math.pi / 2),
]
FLANGE = 0.107

Q_HOME = [0.1, -0.4, 0.05, -2.0, 0.1, 1.6, 0.7]
Q_MIN = [-2.8973, -1.7628, -2.8973, -3.0718, -2.8973, -0.0175, -2.8973]
Q_MAX = [2.8973, 1.7628, 2.8973, -0.0698, 2.8973, 3.7525, 2.8973]
V_MAX = [2.175, 2.175, 2.175, 2.175, 2.61, 2.61, 2.61]


def matmul(a, b):
    return [[sum(a[i][k] * b[k][j] for k in range(4)) for j in range(4)] for i in range(4)]


def rot_x_trans(alpha, a):
    c, s = math.cos(alpha), math.sin(alpha)
    return [[1.0, 0.0, 0.0, a], [0.0, c, -s, 0.0], [0.0, s, c, 0.0], [0.0, 0.0, 0.0, 1.0]]


def rot_z_trans(theta, d):
    c, s = math.cos(theta), math.sin(theta)
    return [[c, -s, 0.0, 0.0], [s, c, 0.0, 0.0], [0.0, 0.0, 1.0, d], [0.0, 0.0, 0.0, 1.0]]


def cross(u, v):
    return [u[1] * v[2] - u[2] * v[1], u[2] * v[0] - u[0] * v[2], u[0] * v[1] - u[1] * v[0]]


def dot(u, v):
    return sum(a * b for a, b in zip(u, v))


def kinematics(q):
    """Returns (frames, axes, origins): frames[i] the 4x4 pose of joint frame i (i = 0..6) and frames[7] the
    flange; axes[i] and origins[i] the world z axis and origin of joint i."""
    t = [[1.0 if i == j else 0.0 for j in range(4)] for i in range(4)]
    frames, axes, origins = [], [], []
    for i, (a, d, alpha) in enumerate(DH):
        t = matmul(matmul(t, rot_x_trans(alpha, a)), rot_z_trans(q[i], d))
        frames.append(t)
        axes.append([t[0][2], t[1][2], t[2][2]])
        origins.append([t[0][3], t[1][3], t[2][3]])
    t = matmul(t, rot_z_trans(0.0, FLANGE))
    frames.append(t)
    return frames, axes, origins


def point_jacobian(axes, origins, p, upto=7):
    """3 x 7 linear Jacobian of world point p attached to link `upto` - 1 (joints >= upto do not move it)."""
    jac = [[0.0] * 7 for _ in range(3)]
    for i in range(upto):
        v = cross(axes[i], [p[k] - origins[i][k] for k in range(3)])
        for k in range(3):
            jac[k][i] = v[k]
    return jac


def flange(q):
    """(p, R, J): flange position, rotation (3x3 rows) and the 6 x 7 geometric Jacobian (linear rows first)."""
    frames, axes, origins = kinematics(q)
    t = frames[7]
    p = [t[0][3], t[1][3], t[2][3]]
    rot = [row[:3] for row in t[:3]]
    jl = point_jacobian(axes, origins, p)
    ja = [[axes[i][k] for i in range(7)] for k in range(3)]
    return p, rot, jl + ja


def wrist(q):
    """(p, J): the origin of joint frame 4 (the wrist centre region) and its 3 x 7 linear Jacobian."""
    frames, axes, origins = kinematics(q)
    p = origins[4]
    return p, point_jacobian(axes, origins, p, upto=4)


def elbow(q):
    """(p, J): the origin of joint frame 3 (the elbow) and its 3 x 7 linear Jacobian."""
    frames, axes, origins = kinematics(q)
    p = origins[3]
    return p, point_jacobian(axes, origins, p, upto=3)


def rotation_error(r_goal, r):
    """Axis-angle vector (world frame) of r_goal r^T, small-angle form 0.5 * vee(R_e - R_e^T) (exact enough
    for the small errors of the generators)."""
    re = [[sum(r_goal[i][k] * r[j][k] for k in range(3)) for j in range(3)] for i in range(3)]
    return [0.5 * (re[2][1] - re[1][2]), 0.5 * (re[0][2] - re[2][0]), 0.5 * (re[1][0] - re[0][1])]


def normalize(v):
    n = math.sqrt(dot(v, v))
    return [a / n for a in v]
