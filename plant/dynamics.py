"""Rigid-body quadrotor model of the paper's eqs. (2) and (5), in the body frame.

Conventions (docs/ERRATA.md): NED-like inertial frame with gravity ``+g e3`` (z points
down, so altitude is ``-p_z``); thrust acts along ``-e3`` of the body;
quaternions are scalar-last and ``R(q)`` maps body to inertial coordinates.

State
    ``p`` inertial position (m), ``v`` body-frame linear velocity (m/s),
    ``q`` unit quaternion (scalar last), ``w`` body angular rate (rad/s).

Inputs (held constant over a step: zero-order hold)
    ``T`` total thrust (N), ``tau`` body torques (N m), ``b`` constant
    acceleration bias (m/s^2), in the inertial frame (``bias_frame = "inertial"``,
    the default) or in the body frame (``bias_frame = "body"``).

Actuator limits. The rotors cannot pull, so a negative thrust command is applied
as 0. Optionally (``T_max > 0``, ``tau_max[i] > 0``; 0 means no limit, the
default, which is the paper's ideal actuator) the thrust is also clipped to
``T_max`` and each body torque component to ``[-tau_max[i], tau_max[i]]``: a box
model of what the rotors can give. Every step whose command was clipped is
counted, the thrust and the torques separately (:attr:`QuadrotorPlant.clipped_T`,
:attr:`QuadrotorPlant.clipped_tau`), so a run can tell whether it applied what
its controllers asked for.

Equations of motion::

    p_dot = R v                                         (2)
    v_dot = -w x v - (T/m) e3 + R^T (g e3 + b) - D v    (2), plus the bias b and drag
    v_dot = -w x v - (T/m) e3 + R^T g e3 + b - D v      (bias_frame = "body")
    q_dot = 1/2 Xi(q) w                                 (5), (7)
    w_dot = J^-1 (tau - w x J w)                        (5)

Drag (optional, ``drag = (d_x, d_y, d_z)``, 1/s, default 0: none, the paper's model):
linear aerodynamic drag per unit mass in the body frame, ``D = diag(drag)``, on the
velocity relative to the ground (wind enters through ``b``); the linear "rotor drag"
of small quadrotors (e.g. Faessler, Franchi and Scaramuzza, IEEE RA-L 3(2), 2018). A
coasting velocity component decays as ``v_i(t) = v_i(0) exp(-d_i t)``. With zero
coefficients the equations are evaluated exactly as without the option.

Bias frame (``bias_frame``): ``"inertial"`` (default) applies ``b`` as an acceleration
fixed in the inertial frame, so the body sees ``R^T b`` (a wind push, a tilted
ground); ``"body"`` adds ``b`` to the body-frame acceleration (2) as it stands, a
constant bias "in the position acceleration dynamics" as Remark 2 of the paper
writes them (a thrust-axis misalignment, an accelerometer-like offset). In the
inertial dynamics a body-frame ``b`` is ``R b``, which turns with the vehicle.

Ground contact (``ground=True``): a flat, rigid ground occupies ``p_z > 0``.
The inertial vertical specific force acting on the vehicle is
``a_z = g + b_z - (T/m) (R e3)_z`` (positive pushes it down into the ground), with
``(R b)_z`` in place of ``b_z`` for a body-frame bias.

* A vehicle that is ``landed`` stays exactly at rest (``v = w = 0``, ``p_z = 0``,
  horizontal position and attitude unchanged) as long as ``a_z >= 0`` at the
  start of a step: the ground supplies whatever normal force and friction hold
  it still, and the torques do not rotate it.
* As soon as ``a_z < 0`` at the start of a step it lifts off and the step is
  integrated in free flight.
* A flying vehicle whose ``p_z`` is ``>= 0`` at the end of a step touches down
  inelastically: ``p_z`` is clamped to 0, ``v`` and ``w`` are set to 0 and it
  becomes ``landed``.

Hence a vehicle resting on level ground stays at rest while ``T < m g`` (also
``T = m g``) and leaves the ground when ``T > m g``.

Only plain Python floats and tuples are used in :meth:`QuadrotorPlant.step`:
for 3-vectors this is much faster than numpy in CPython.
"""
from __future__ import annotations

import math

from quadfmu import paper

from .kinematics import ZERO3, Q_IDENTITY, Mat3, Quat, Vec3, euler_zyx
from .validation import (ParameterError, inertia as _inertia, integer, nonnegative, one_of,
                         positive, vector as _vector)

#: Inertia of the paper's vehicle (Section 5), kg m^2.
J_PAPER: Mat3 = paper.J

#: The frames the bias input ``b`` can be given in (the ``bias_frame`` parameter).
BIAS_FRAMES: tuple[str, ...] = ("inertial", "body")

#: The 13 state rates (p_dot, v_dot, q_dot, w_dot) that :meth:`QuadrotorPlant._rates` returns.
Rates = tuple[float, float, float, float, float, float, float, float, float, float, float, float, float]


class QuadrotorPlant:
    """Quadrotor rigid body of eqs. (2) and (5) with an optional flat ground.

    Parameters: mass ``m`` (kg), inertia ``J`` (kg m^2, 3x3 symmetric positive
    definite, or 3 principal moments), gravity ``g`` (m/s^2), initial state
    ``p0, v0, q0, w0`` (``q0`` is normalised), ``ground`` (enable contact with
    the plane ``p_z = 0``), ``substeps`` (RK4 substeps per :meth:`step`) and the
    actuator limits ``T_max`` (N) and ``tau_max`` (N m, per body axis), 0 for none, and
    the linear drag coefficients ``drag`` (1/s, per body axis, >= 0), and ``bias_frame``
    (``"inertial"`` or ``"body"``: the frame of the bias input ``b``).
    Invalid values raise :class:`ParameterError`.

    Attributes ``p, v, q, w`` (tuples) and ``landed`` (bool) give the state;
    ``clipped_T`` and ``clipped_tau`` count the steps whose thrust (below 0 or above
    ``T_max``) or torque command (outside ``tau_max``) was clipped.
    """
    p: Vec3
    v: Vec3
    q: Quat
    w: Vec3
    landed: bool
    clipped_T: int
    clipped_tau: int

    def __init__(self, m: float = paper.M, J: object = J_PAPER, g: float = paper.G,
                 p0: object = ZERO3, v0: object = ZERO3, q0: object = Q_IDENTITY, w0: object = ZERO3,
                 ground: bool = True, substeps: int = 4, T_max: float = 0.0,
                 tau_max: object = ZERO3, drag: object = ZERO3,
                 bias_frame: str = "inertial") -> None:
        self.m = positive("m", m)
        self.J, self.Jinv = _inertia(J)
        self.g = positive("g", g)
        self.substeps = integer("substeps", substeps, 1, 1000)
        self.ground = bool(ground)
        self.T_max = nonnegative("T_max", T_max)                 # 0: no upper thrust limit
        lim = _vec3("tau_max", tau_max)
        self.tau_max: Vec3 = (nonnegative("tau_max", lim[0]), nonnegative("tau_max", lim[1]),
                              nonnegative("tau_max", lim[2]))
        self._tau_limited = lim[0] > 0.0 or lim[1] > 0.0 or lim[2] > 0.0
        d = _vec3("drag", drag)
        self.drag: Vec3 = (nonnegative("drag", d[0]), nonnegative("drag", d[1]), nonnegative("drag", d[2]))
        self._dragged = d[0] > 0.0 or d[1] > 0.0 or d[2] > 0.0
        self.bias_frame = one_of("bias_frame", bias_frame, BIAS_FRAMES)
        self._body_bias = self.bias_frame == "body"
        self._bb: Vec3 = ZERO3           # the body-frame bias of the step being integrated
        p0_ = _vec3("p0", p0)
        v0_ = _vec3("v0", v0)
        w0_ = _vec3("w0", w0)
        qv = _vector("q0", q0, 4)
        nq = math.sqrt(((0.0 + qv[0] * qv[0] + qv[1] * qv[1]) + qv[2] * qv[2]) + qv[3] * qv[3])
        if not nq > 0.0:
            raise ParameterError("q0", "must be a nonzero quaternion")
        q0_: Quat = (qv[0] / nq, qv[1] / nq, qv[2] / nq, qv[3] / nq)
        if self.ground and p0_[2] > 0.0:
            raise ParameterError("p0", f"p0[2] = {p0_[2]} is below the ground (z points down)")
        landed0 = self.ground and p0_[2] >= 0.0 and v0_ == ZERO3 and w0_ == ZERO3
        self._initial: tuple[Vec3, Vec3, Quat, Vec3, bool] = (p0_, v0_, q0_, w0_, landed0)
        self.reset()

    # ------------------------------------------------------------------ state
    def reset(self) -> None:
        """Restore the initial state (and zero the clipping counts)."""
        self.p, self.v, self.q, self.w, self.landed = self._initial
        self.clipped_T = 0
        self.clipped_tau = 0

    @property
    def roll_pitch_yaw(self) -> Vec3:
        """(phi, theta, psi): the Z-Y-X Euler angles of R(q) (3), rad; psi in (-pi, pi]."""
        yaw, pitch, roll = euler_zyx(self.q)
        return roll, pitch, yaw

    @property
    def on_ground(self) -> float:
        """1.0 while the vehicle rests on the ground, else 0.0."""
        return 1.0 if self.landed else 0.0

    def state(self) -> list[float]:
        """``[p (3), v (3), q (4, scalar last), w (3), landed, clipped_T, clipped_tau]``:
        16 floats; ``landed`` is 1.0 when landed and 0.0 otherwise."""
        return [*self.p, *self.v, *self.q, *self.w, 1.0 if self.landed else 0.0,
                float(self.clipped_T), float(self.clipped_tau)]

    def set_state(self, state: object) -> None:
        """Restore a list from :meth:`state` exactly (no renormalisation), so that
        the continuation is bit-identical. A 13-float list means ``landed = False``;
        13 or 14 floats leave the clipping counts at 0."""
        s = _floats(state)
        if len(s) not in (13, 14, 16):
            raise ValueError(f"state must have 13, 14 or 16 entries, got {len(s)}")
        self.p = (s[0], s[1], s[2])
        self.v = (s[3], s[4], s[5])
        self.q = (s[6], s[7], s[8], s[9])
        self.w = (s[10], s[11], s[12])
        self.landed = len(s) >= 14 and s[13] != 0.0
        self.clipped_T = int(s[14]) if len(s) == 16 else 0
        self.clipped_tau = int(s[15]) if len(s) == 16 else 0

    def applied(self, T: float, tau: Vec3) -> tuple[float, Vec3]:
        """The thrust and torques the actuators apply for the commands ``T``, ``tau``
        (clipped to their limits), without counting them."""
        T = T if T > 0.0 else 0.0
        if 0.0 < self.T_max < T:
            T = self.T_max
        if self._tau_limited:
            lim = self.tau_max
            tau = (_clip(tau[0], lim[0]), _clip(tau[1], lim[1]), _clip(tau[2], lim[2]))
        return T, tau

    # -------------------------------------------------------------- equations
    def _rates(self, aT: float, G: Vec3, tau: Vec3, vx: float, vy: float, vz: float, qx: float,
               qy: float, qz: float, qw: float, wx: float, wy: float, wz: float) -> Rates:
        """The right-hand side of (2) and (5) at ``(v, q, w)`` for fixed inputs (13 scalars out:
        p_dot, v_dot, q_dot, w_dot). ``aT = T/m``, ``G = g e3 + b`` (inertial; ``g e3`` alone
        for a body-frame bias, which is ``self._bb``), ``tau`` the torque."""
        (J11, J12, J13), (J21, J22, J23), (J31, J32, J33) = self.J
        (K11, K12, K13), (K21, K22, K23), (K31, K32, K33) = self.Jinv
        Gx, Gy, Gz = G
        tx, ty, tz = tau
        # R(q), body to inertial (eq. (4) in scalar-last form)
        xx = qx * qx; yy = qy * qy; zz = qz * qz; ww = qw * qw
        xy = qx * qy; xz = qx * qz; yz = qy * qz
        wx_ = qw * qx; wy_ = qw * qy; wz_ = qw * qz
        r11 = ww + xx - yy - zz; r12 = 2.0 * (xy - wz_); r13 = 2.0 * (xz + wy_)
        r21 = 2.0 * (xy + wz_); r22 = ww - xx + yy - zz; r23 = 2.0 * (yz - wx_)
        r31 = 2.0 * (xz - wy_); r32 = 2.0 * (yz + wx_); r33 = ww - xx - yy + zz
        # Jw and the gyroscopic torque w x Jw
        hx = J11 * wx + J12 * wy + J13 * wz
        hy = J21 * wx + J22 * wy + J23 * wz
        hz = J31 * wx + J32 * wy + J33 * wz
        cx = tx - (wy * hz - wz * hy)
        cy = ty - (wz * hx - wx * hz)
        cz = tz - (wx * hy - wy * hx)
        ax = vy * wz - vz * wy + r11 * Gx + r21 * Gy + r31 * Gz           # v_dot, (2)
        ay = vz * wx - vx * wz + r12 * Gx + r22 * Gy + r32 * Gz
        az = vx * wy - vy * wx + r13 * Gx + r23 * Gy + r33 * Gz - aT
        if self._body_bias:                                               # + b (body frame)
            bx, by, bz = self._bb
            ax += bx
            ay += by
            az += bz
        if self._dragged:                                                 # - D v
            dx, dy, dz = self.drag
            ax -= dx * vx
            ay -= dy * vy
            az -= dz * vz
        return (r11 * vx + r12 * vy + r13 * vz,                          # p_dot = R v
                r21 * vx + r22 * vy + r23 * vz,
                r31 * vx + r32 * vy + r33 * vz,
                ax, ay, az,
                0.5 * (qw * wx + qy * wz - qz * wy),                      # q_dot, (5)
                0.5 * (qw * wy + qz * wx - qx * wz),
                0.5 * (qw * wz + qx * wy - qy * wx),
                -0.5 * (qx * wx + qy * wy + qz * wz),
                K11 * cx + K12 * cy + K13 * cz,                           # w_dot, (5)
                K21 * cx + K22 * cy + K23 * cz,
                K31 * cx + K32 * cy + K33 * cz)

    def derivative(self, p: Vec3, v: Vec3, q: Quat, w: Vec3, T: float, tau: Vec3 = ZERO3,
                   b: Vec3 = ZERO3) -> tuple[Vec3, Vec3, Quat, Vec3]:
        """Free-flight time derivative ``(p_dot, v_dot, q_dot, w_dot)`` of the state
        ``(p, v, q, w)`` under inputs ``T, tau, b`` (no ground contact; the commands
        clipped to the actuator limits, see :meth:`applied`). ``p`` does not enter the
        equations."""
        T, tau = self.applied(T, (tau[0], tau[1], tau[2]))
        d = self._rates(T / self.m, self._set_bias(b), tau,
                        v[0], v[1], v[2], q[0], q[1], q[2], q[3], w[0], w[1], w[2])
        return (d[0], d[1], d[2]), (d[3], d[4], d[5]), (d[6], d[7], d[8], d[9]), (d[10], d[11], d[12])

    # ------------------------------------------------------------ integration
    def step(self, h: float, T: float, tau: Vec3 = (0.0, 0.0, 0.0), b: Vec3 = (0.0, 0.0, 0.0)) -> None:
        """Advance the state from ``t`` to ``t + h`` (s).

        The inputs ``T``, ``tau``, ``b`` are held constant over the step; ``T`` and
        ``tau`` are clipped to the actuator limits first, and a clipped command is
        counted in ``clipped_T`` or ``clipped_tau``. The free-flight equations are integrated with the classical fourth-order
        Runge-Kutta method over ``substeps`` equal substeps of ``h/substeps``;
        the quaternion is renormalised after every substep. Ground contact is
        handled at the start of the step (rest or lift-off) and at its end
        (touchdown), as described in the module docstring.
        """
        if not 0.0 <= h < math.inf:
            raise ValueError(f"step size h must be finite and >= 0, got {h}")
        if not T > 0.0:
            if T != T:
                raise ValueError("thrust T is NaN")
            if T < 0.0:
                self.clipped_T += 1
            T = 0.0
        elif 0.0 < self.T_max < T:
            self.clipped_T += 1
            T = self.T_max
        if self._tau_limited:
            tau = (tau[0], tau[1], tau[2])
            applied = self.applied(T, tau)[1]
            if applied != tau:
                self.clipped_tau += 1
                tau = applied
        aT = T / self.m
        G = self._set_bias(b)
        if self.landed:
            x, y, z, s = self.q
            bz = b[2] if not self._body_bias else (
                2.0 * (x * z - s * y) * b[0] + 2.0 * (y * z + s * x) * b[1]
                + (s * s - x * x - y * y + z * z) * b[2])     # (R b)_z
            if self.g + bz - aT * (s * s - x * x - y * y + z * z) >= 0.0:
                self.v = ZERO3                          # held at rest by the ground
                self.w = ZERO3
                if self.p[2] != 0.0:
                    self.p = (self.p[0], self.p[1], 0.0)
                return
            self.landed = False                         # lift-off
        if h == 0.0:
            return
        px, py, pz = self.p
        vx, vy, vz = self.v
        qx, qy, qz, qw = self.q
        wx, wy, wz = self.w
        n = self.substeps
        hs = h / n
        h2 = 0.5 * hs
        h6 = hs / 6.0
        for _ in range(n):
            a0, a1, a2, a3, a4, a5, a6, a7, a8, a9, a10, a11, a12 = self._rates(
                aT, G, tau, vx, vy, vz, qx, qy, qz, qw, wx, wy, wz)
            b0, b1, b2, b3, b4, b5, b6, b7, b8, b9, b10, b11, b12 = self._rates(
                aT, G, tau, vx + h2 * a3, vy + h2 * a4, vz + h2 * a5,
                qx + h2 * a6, qy + h2 * a7, qz + h2 * a8, qw + h2 * a9,
                wx + h2 * a10, wy + h2 * a11, wz + h2 * a12)
            c0, c1, c2, c3, c4, c5, c6, c7, c8, c9, c10, c11, c12 = self._rates(
                aT, G, tau, vx + h2 * b3, vy + h2 * b4, vz + h2 * b5,
                qx + h2 * b6, qy + h2 * b7, qz + h2 * b8, qw + h2 * b9,
                wx + h2 * b10, wy + h2 * b11, wz + h2 * b12)
            d0, d1, d2, d3, d4, d5, d6, d7, d8, d9, d10, d11, d12 = self._rates(
                aT, G, tau, vx + hs * c3, vy + hs * c4, vz + hs * c5,
                qx + hs * c6, qy + hs * c7, qz + hs * c8, qw + hs * c9,
                wx + hs * c10, wy + hs * c11, wz + hs * c12)
            px += h6 * (a0 + 2.0 * (b0 + c0) + d0)
            py += h6 * (a1 + 2.0 * (b1 + c1) + d1)
            pz += h6 * (a2 + 2.0 * (b2 + c2) + d2)
            vx += h6 * (a3 + 2.0 * (b3 + c3) + d3)
            vy += h6 * (a4 + 2.0 * (b4 + c4) + d4)
            vz += h6 * (a5 + 2.0 * (b5 + c5) + d5)
            qx += h6 * (a6 + 2.0 * (b6 + c6) + d6)
            qy += h6 * (a7 + 2.0 * (b7 + c7) + d7)
            qz += h6 * (a8 + 2.0 * (b8 + c8) + d8)
            qw += h6 * (a9 + 2.0 * (b9 + c9) + d9)
            wx += h6 * (a10 + 2.0 * (b10 + c10) + d10)
            wy += h6 * (a11 + 2.0 * (b11 + c11) + d11)
            wz += h6 * (a12 + 2.0 * (b12 + c12) + d12)
            k = 1.0 / math.sqrt(qx * qx + qy * qy + qz * qz + qw * qw)
            qx *= k; qy *= k; qz *= k; qw *= k
        self.q = (qx, qy, qz, qw)
        if self.ground and pz >= 0.0:                   # inelastic touchdown
            self.p = (px, py, 0.0)
            self.v = ZERO3
            self.w = ZERO3
            self.landed = True
        else:
            self.p = (px, py, pz)
            self.v = (vx, vy, vz)
            self.w = (wx, wy, wz)


    def _set_bias(self, b: Vec3) -> Vec3:
        """``G`` of :meth:`_rates` for the bias ``b``: ``g e3 + b`` for an inertial bias; ``g e3``
        for a body-frame one, which is kept for :meth:`_rates` in ``self._bb``."""
        if self._body_bias:
            self._bb = (b[0], b[1], b[2])
            return (0.0, 0.0, self.g)
        return (b[0], b[1], self.g + b[2])


def _clip(x: float, lim: float) -> float:
    """x clipped to [-lim, lim] when lim > 0 (0: no limit)."""
    return x if not 0.0 < lim < abs(x) else math.copysign(lim, x)


def _vec3(name: str, value: object) -> Vec3:
    v = _vector(name, value)
    return (v[0], v[1], v[2])


def _floats(values: object) -> list[float]:
    return [float(x) for x in values]  # type: ignore[attr-defined]
