"""Rigid-body kinematics shared by the plant and the controllers.

Conventions (see the paper's eqs. (2), (4), (5), (37) and docs/ERRATA.md):

* vectors are 3-tuples of floats, matrices are 3-tuples of row 3-tuples;
* quaternions are scalar-last, ``q = (q1, q2, q3, q4) = [q_v; q4]``;
* ``R(q)`` maps body to inertial coordinates and ``q_dot = 1/2 Xi(q) w``
  with ``w`` the body angular rate, so that ``R_dot = R [w x]``;
* the inertial frame is NED-like: gravity is ``+g e3``.

Plain Python floats are used instead of numpy because 3-vectors are far
cheaper to handle this way in the 100 Hz loop (see ``quadfmu bench``).
"""
from __future__ import annotations

import math

#: A 3-vector, a quaternion (scalar last) and a 3x3 matrix (rows), all of plain floats.
Vec3 = tuple[float, float, float]
Quat = tuple[float, float, float, float]
Mat3 = tuple[Vec3, Vec3, Vec3]

E3: Vec3 = (0.0, 0.0, 1.0)
ZERO3: Vec3 = (0.0, 0.0, 0.0)
Q_IDENTITY: Quat = (0.0, 0.0, 0.0, 1.0)


def add(a: Vec3, b: Vec3) -> Vec3:
    return (a[0] + b[0], a[1] + b[1], a[2] + b[2])


def sub(a: Vec3, b: Vec3) -> Vec3:
    return (a[0] - b[0], a[1] - b[1], a[2] - b[2])


def scale(k: float, a: Vec3) -> Vec3:
    return (k * a[0], k * a[1], k * a[2])


def dot(a: Vec3, b: Vec3) -> float:
    return a[0] * b[0] + a[1] * b[1] + a[2] * b[2]


def cross(a: Vec3, b: Vec3) -> Vec3:
    """``[a x] b``, with ``[a x]`` the skew matrix of eq. (1)."""
    return (a[1] * b[2] - a[2] * b[1],
            a[2] * b[0] - a[0] * b[2],
            a[0] * b[1] - a[1] * b[0])


def norm(a: Vec3) -> float:
    return math.sqrt(a[0] * a[0] + a[1] * a[1] + a[2] * a[2])


def matvec(m: Mat3, a: Vec3) -> Vec3:
    return (m[0][0] * a[0] + m[0][1] * a[1] + m[0][2] * a[2],
            m[1][0] * a[0] + m[1][1] * a[1] + m[1][2] * a[2],
            m[2][0] * a[0] + m[2][1] * a[1] + m[2][2] * a[2])


def matTvec(m: Mat3, a: Vec3) -> Vec3:
    """``m^T a``."""
    return (m[0][0] * a[0] + m[1][0] * a[1] + m[2][0] * a[2],
            m[0][1] * a[0] + m[1][1] * a[1] + m[2][1] * a[2],
            m[0][2] * a[0] + m[1][2] * a[1] + m[2][2] * a[2])


def matmul(a: Mat3, b: Mat3) -> Mat3:
    c0 = (b[0][0], b[1][0], b[2][0])
    c1 = (b[0][1], b[1][1], b[2][1])
    c2 = (b[0][2], b[1][2], b[2][2])
    return ((_dot0(a[0], c0), _dot0(a[0], c1), _dot0(a[0], c2)),
            (_dot0(a[1], c0), _dot0(a[1], c1), _dot0(a[1], c2)),
            (_dot0(a[2], c0), _dot0(a[2], c1), _dot0(a[2], c2)))


def _dot0(a: Vec3, b: Vec3) -> float:
    """``a.b`` summed as ``sum()`` does on CPython < 3.12: ((0 + a0 b0) + a1 b1) + a2 b2."""
    return ((0.0 + a[0] * b[0]) + a[1] * b[1]) + a[2] * b[2]


def transpose(m: Mat3) -> Mat3:
    return ((m[0][0], m[1][0], m[2][0]),
            (m[0][1], m[1][1], m[2][1]),
            (m[0][2], m[1][2], m[2][2]))


def skew(a: Vec3) -> Mat3:
    """The skew-symmetric matrix ``[a x]`` of eq. (1)."""
    return ((0.0, -a[2], a[1]),
            (a[2], 0.0, -a[0]),
            (-a[1], a[0], 0.0))


def rotation(q: Quat) -> Mat3:
    """``R(q) = (q4^2 - qv.qv) I + 2 qv qv^T + 2 q4 [qv x]``, body to inertial."""
    x, y, z, w = q
    return ((w * w + x * x - y * y - z * z, 2.0 * (x * y - w * z), 2.0 * (x * z + w * y)),
            (2.0 * (x * y + w * z), w * w - x * x + y * y - z * z, 2.0 * (y * z - w * x)),
            (2.0 * (x * z - w * y), 2.0 * (y * z + w * x), w * w - x * x - y * y + z * z))


def qmul(a: Quat, b: Quat) -> Quat:
    """Hamilton product (37): ``[a4 bv + b4 av + av x bv ; a4 b4 - av.bv]``."""
    ax, ay, az, aw = a
    bx, by, bz, bw = b
    return (aw * bx + bw * ax + ay * bz - az * by,
            aw * by + bw * ay + az * bx - ax * bz,
            aw * bz + bw * az + ax * by - ay * bx,
            aw * bw - ax * bx - ay * by - az * bz)


def qconj(q: Quat) -> Quat:
    """Inverse of a unit quaternion: ``[-qv; q4]``."""
    return (-q[0], -q[1], -q[2], q[3])


def qnormalize(q: Quat) -> Quat:
    n = math.sqrt(q[0] * q[0] + q[1] * q[1] + q[2] * q[2] + q[3] * q[3])
    return (q[0] / n, q[1] / n, q[2] / n, q[3] / n)


def qdot(q: Quat, w: Vec3) -> Quat:
    """Quaternion kinematics ``q_dot = 1/2 Xi(q) w`` (eqs. (5), (7), (59))."""
    x, y, z, s = q
    return (0.5 * (s * w[0] + y * w[2] - z * w[1]),
            0.5 * (s * w[1] + z * w[0] - x * w[2]),
            0.5 * (s * w[2] + x * w[1] - y * w[0]),
            -0.5 * (x * w[0] + y * w[1] + z * w[2]))


def q_axis_angle(axis: Vec3, angle: float) -> Quat:
    """Unit quaternion of a rotation by ``angle`` about the unit vector ``axis``."""
    s = math.sin(0.5 * angle)
    return (s * axis[0], s * axis[1], s * axis[2], math.cos(0.5 * angle))


def q_yaw(psi: float) -> Quat:
    """``q_psi`` of eq. (38)."""
    return (0.0, 0.0, math.sin(0.5 * psi), math.cos(0.5 * psi))


def euler_zyx(q: Quat) -> Vec3:
    """(yaw, pitch, roll) of ``R(q) = Rz(yaw) Ry(pitch) Rx(roll)``, in rad."""
    r = rotation(q)
    pitch = math.asin(max(-1.0, min(1.0, -r[2][0])))
    return (math.atan2(r[1][0], r[0][0]), pitch, math.atan2(r[2][1], r[2][2]))
