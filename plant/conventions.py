"""Conventions of other tools' quadrotor models, converted to and from quadfmu's.

quadfmu's conventions (docs/ERRATA.md): the world frame is NED (x north, y east, z down,
gravity ``+g e3``); the body frame is FRD (x forward, y right, z down; the thrust acts
along ``-e3``); quaternions are scalar last, ``q = (q1, q2, q3, q4) = [q_v; q4]``, and map
body to world (``R(q)``); the linear velocity is in the body frame; the actuation is the
total thrust ``T`` (N) and the body torques ``tau`` (N m).

Other tools often write a vehicle another way: a Modelica or Simulink model has an ENU world
(x east, y north, z up) and an FLU body (x forward, y left, z up), scalar-first quaternions
(``(q0, q1, q2, q3)``, as Simulink's Aerospace Blockset), Euler angles or a rotation matrix
in place of a quaternion, the velocity in the world frame, and rotor speeds as inputs.
This module converts each of these, both ways.

Frames. ``M`` maps NED to ENU coordinates and ``C`` maps FLU to FRD coordinates::

    M = [[0, 1, 0], [1, 0, 0], [0, 0, -1]]     (x_ENU = y_NED, y_ENU = x_NED, z_ENU = -z_NED)
    C = diag(1, -1, -1)                        (x_FRD = x_FLU, y_FRD = -y_FLU, z_FRD = -z_FLU)

Both are proper rotations by pi and their own inverses (``M M = C C = I``). A vector in the
world frame converts by ``M``, one in the body frame by ``C``; a rotation matrix body to
world converts as ``R_ENU,FLU = M R_NED,FRD C`` (every combination of the two world and the
two body frames likewise, with the identity for quadfmu's own). In quaternions
(scalar last) ``M = R(q_M)``, ``q_M = (1/sqrt2, 1/sqrt2, 0, 0)``, and ``C = R(q_C)``,
``q_C = (1, 0, 0, 0)``, so ``q_foreign = q_M (x) q (x) q_C``: a bilinear map, continuous in
``q`` (a quaternion that moves continuously stays continuous, with no sign flip).

Euler angles are Z-Y-X (yaw, pitch, roll) of the rotation matrix in the frames at hand:
``R = Rz(psi) Ry(theta) Rx(phi)``, ``theta`` in [-pi/2, pi/2], ``phi`` and ``psi`` in
(-pi, pi]. In ENU/FLU the yaw is counted from east, anticlockwise seen from above; in
NED/FRD from north, clockwise.

From a rotation matrix or Euler angles a quaternion is defined up to its sign. The
conversion takes the sign that puts it in the hemisphere of a previous quaternion
(``q . hint >= 0``) when given one, else the one with a scalar part >= 0; the attitude
controller's sign latch (65) needs a measured quaternion without jumps, so a stream of
conversions passes each result as the next one's hint (:class:`ConventionsAdapter` does).

Actuation. The rotors are QuadRotors' (quadfmu.plant.rotors): ``config`` "x" or "plus",
rotor 1 front-left ("x") or front ("plus"), rotors 1 and 3 clockwise seen from above, with
its mixer ``(T, tau) = M_mix f`` for the rotor thrusts ``f`` (N) and its inverse. With rotor
speeds ``omega`` (rad/s) each rotor gives the thrust ``k_f omega^2`` and the drag torque
``k_m omega^2``, so ``kappa = k_m / k_f`` is the mixer's yaw torque per unit thrust. A rotor
cannot pull: a command that asks one for a negative thrust gives it speed 0 (and is
counted as clipped). The torques convert between the body frames like any body vector; the
thrust is a magnitude along the body's upward axis (``-z`` in FRD, ``+z`` in FLU), the same
number in both.

Plain Python floats and tuples only (this module runs inside an FMU: no numpy).
"""
from __future__ import annotations

import math

from .kinematics import Mat3, Quat, Vec3, matTvec, matvec, qconj, qmul, rotation
from .rotors import CONFIGS, invert4, mixer
from .validation import one_of, positive

WORLD_FRAMES = ("NED", "ENU")
BODY_FRAMES = ("FRD", "FLU")
QUATERNION_ORDERS = ("scalar_last", "scalar_first")
ATTITUDES = ("quaternion", "euler", "matrix")
VELOCITIES = ("body", "inertial")
ACTUATIONS = ("thrust_torque", "rotor_thrust", "rotor_speed")
#: which side of a conversion path holds quadfmu's conventions: "to_quadfmu" converts the
#: inputs from the foreign conventions to quadfmu's outputs, "from_quadfmu" the other way
DIRECTIONS = ("to_quadfmu", "from_quadfmu")

_S = math.sqrt(0.5)
#: quaternions (scalar last) of M (NED -> ENU) and C (FLU -> FRD), see the module docstring
Q_NED_ENU: Quat = (_S, _S, 0.0, 0.0)
Q_FRD_FLU: Quat = (1.0, 0.0, 0.0, 0.0)
Q_ONE: Quat = (0.0, 0.0, 0.0, 1.0)


# ---------------------------------------------------------------------------- vectors


def ned_enu(v: Vec3) -> Vec3:
    """A world vector from NED to ENU coordinates or back (``M v``; ``M`` is its own inverse)."""
    return (v[1], v[0], -v[2])


def frd_flu(v: Vec3) -> Vec3:
    """A body vector from FRD to FLU coordinates or back (``C v``; ``C`` is its own inverse)."""
    return (v[0], -v[1], -v[2])


def world_vector(v: Vec3, world: str) -> Vec3:
    """A world vector between NED and ``world`` coordinates (either way: the map is an involution)."""
    return ned_enu(v) if world == "ENU" else (v[0], v[1], v[2])


def body_vector(v: Vec3, body: str) -> Vec3:
    """A body vector between FRD and ``body`` coordinates (either way)."""
    return frd_flu(v) if body == "FLU" else (v[0], v[1], v[2])


# ---------------------------------------------------------------------------- attitude


def scalar_first(q: Quat) -> Quat:
    """``(q1, q2, q3, q4)`` scalar last -> ``(q4, q1, q2, q3)`` scalar first."""
    return (q[3], q[0], q[1], q[2])


def scalar_last(q: Quat) -> Quat:
    """``(q0, q1, q2, q3)`` scalar first -> ``(q1, q2, q3, q0)`` scalar last."""
    return (q[1], q[2], q[3], q[0])


def order_quaternion(q: Quat, order: str) -> Quat:
    """A scalar-last quaternion written in ``order``."""
    return scalar_first(q) if order == "scalar_first" else (q[0], q[1], q[2], q[3])


def read_quaternion(q: Quat, order: str) -> Quat:
    """A quaternion written in ``order``, as scalar last."""
    return scalar_last(q) if order == "scalar_first" else (q[0], q[1], q[2], q[3])


def frame_quaternions(world: str, body: str) -> tuple[Quat, Quat]:
    """``(q_W, q_B)``: ``q_foreign = q_W (x) q (x) q_B`` for a quaternion ``q`` of quadfmu's frames."""
    return (Q_NED_ENU if world == "ENU" else Q_ONE), (Q_FRD_FLU if body == "FLU" else Q_ONE)


def quaternion_to_frames(q: Quat, world: str, body: str) -> Quat:
    """quadfmu's attitude quaternion (FRD to NED, scalar last) as the quaternion of the body
    frame ``body`` to the world frame ``world`` (scalar last): ``q_W (x) q (x) q_B``."""
    qw, qb = frame_quaternions(world, body)
    return qmul(qmul(qw, q), qb)


def quaternion_from_frames(q: Quat, world: str, body: str) -> Quat:
    """The inverse of :func:`quaternion_to_frames`: ``q_W^-1 (x) q (x) q_B^-1``."""
    qw, qb = frame_quaternions(world, body)
    return qmul(qmul(qconj(qw), q), qconj(qb))


def matrix_to_frames(R: Mat3, world: str, body: str) -> Mat3:
    """A rotation matrix body to world from quadfmu's frames to ``world``/``body`` (or back):
    ``M_W R C_B``, with ``M_W`` = M for ENU and ``C_B`` = C for FLU, else the identity."""
    r = [list(R[0]), list(R[1]), list(R[2])]
    if world == "ENU":           # M R: swap the first two rows, negate the third
        r = [r[1], r[0], [-x for x in r[2]]]
    if body == "FLU":            # R C: negate the second and third columns
        r = [[row[0], -row[1], -row[2]] for row in r]
    return ((r[0][0], r[0][1], r[0][2]), (r[1][0], r[1][1], r[1][2]), (r[2][0], r[2][1], r[2][2]))


def _hemisphere(q: Quat, hint: Quat | None) -> Quat:
    if hint is not None:
        s = q[0] * hint[0] + q[1] * hint[1] + q[2] * hint[2] + q[3] * hint[3]
        flip = s < 0.0
    else:
        flip = q[3] < 0.0
    return (-q[0], -q[1], -q[2], -q[3]) if flip else q


def quaternion_from_matrix(R: Mat3, hint: Quat | None = None) -> Quat:
    """The unit quaternion (scalar last) with ``rotation(q) = R`` for a rotation matrix ``R``
    (Shepperd's method: the largest of the four squared components first), in the hemisphere
    of ``hint`` (``q . hint >= 0``) or, without one, with ``q4 >= 0``."""
    (r11, r12, r13), (r21, r22, r23), (r31, r32, r33) = R
    tr = r11 + r22 + r33
    big = max(tr, r11, r22, r33)
    if big == tr:
        s = 2.0 * math.sqrt(max(1.0 + tr, 0.0))           # 4 q4
        q = ((r32 - r23) / s, (r13 - r31) / s, (r21 - r12) / s, 0.25 * s)
    elif big == r11:
        s = 2.0 * math.sqrt(max(1.0 + r11 - r22 - r33, 0.0))  # 4 q1
        q = (0.25 * s, (r12 + r21) / s, (r13 + r31) / s, (r32 - r23) / s)
    elif big == r22:
        s = 2.0 * math.sqrt(max(1.0 - r11 + r22 - r33, 0.0))  # 4 q2
        q = ((r12 + r21) / s, 0.25 * s, (r23 + r32) / s, (r13 - r31) / s)
    else:
        s = 2.0 * math.sqrt(max(1.0 - r11 - r22 + r33, 0.0))  # 4 q3
        q = ((r13 + r31) / s, (r23 + r32) / s, 0.25 * s, (r21 - r12) / s)
    n = math.sqrt(q[0] * q[0] + q[1] * q[1] + q[2] * q[2] + q[3] * q[3])
    return _hemisphere((q[0] / n, q[1] / n, q[2] / n, q[3] / n), hint)


def euler_from_matrix(R: Mat3) -> Vec3:
    """``(phi, theta, psi)``, the Z-Y-X Euler angles of ``R = Rz(psi) Ry(theta) Rx(phi)``, rad."""
    theta = math.asin(max(-1.0, min(1.0, -R[2][0])))
    return (math.atan2(R[2][1], R[2][2]), theta, math.atan2(R[1][0], R[0][0]))


def matrix_from_euler(phi: float, theta: float, psi: float) -> Mat3:
    """``Rz(psi) Ry(theta) Rx(phi)``."""
    cf, sf = math.cos(phi), math.sin(phi)
    ct, st = math.cos(theta), math.sin(theta)
    cp, sp = math.cos(psi), math.sin(psi)
    return ((cp * ct, cp * st * sf - sp * cf, cp * st * cf + sp * sf),
            (sp * ct, sp * st * sf + cp * cf, sp * st * cf - cp * sf),
            (-st, ct * sf, ct * cf))


def quaternion_from_euler(phi: float, theta: float, psi: float, hint: Quat | None = None) -> Quat:
    """The quaternion (scalar last) of ``Rz(psi) Ry(theta) Rx(phi)``, ``q_z(psi) (x) q_y(theta)
    (x) q_x(phi)``, in the hemisphere of ``hint`` (or with ``q4 >= 0``)."""
    cf, sf = math.cos(0.5 * phi), math.sin(0.5 * phi)
    ct, st = math.cos(0.5 * theta), math.sin(0.5 * theta)
    cp, sp = math.cos(0.5 * psi), math.sin(0.5 * psi)
    q = (sf * ct * cp - cf * st * sp,
         cf * st * cp + sf * ct * sp,
         cf * ct * sp - sf * st * cp,
         cf * ct * cp + sf * st * sp)
    return _hemisphere(q, hint)


def flat(R: Mat3) -> tuple[float, ...]:
    """The nine entries of ``R`` row by row (R_11, R_12, ..., R_33)."""
    return (R[0][0], R[0][1], R[0][2], R[1][0], R[1][1], R[1][2], R[2][0], R[2][1], R[2][2])


def unflat(r) -> Mat3:
    """A 3x3 matrix from its nine entries row by row."""
    return ((r[0], r[1], r[2]), (r[3], r[4], r[5]), (r[6], r[7], r[8]))


# ---------------------------------------------------------------------------- velocity


def velocity_to_body(v_world: Vec3, q: Quat) -> Vec3:
    """The body-frame velocity ``R(q)^T v`` of a world-frame velocity (quadfmu's frames)."""
    return matTvec(rotation(q), v_world)


def velocity_to_world(v_body: Vec3, q: Quat) -> Vec3:
    """The world-frame velocity ``R(q) v`` of a body-frame velocity (quadfmu's frames)."""
    return matvec(rotation(q), v_body)


# ---------------------------------------------------------------------------- actuation


class Rotors:
    """QuadRotors' mixer (quadfmu.plant.rotors) and the rotor-speed law ``k_f omega^2``,
    ``k_m omega^2``: total thrust and torques (quadfmu's FRD body) to and from the four
    rotor thrusts or speeds."""

    def __init__(self, config: str = "x", arm: float = 0.18, kappa: float = 0.013,
                 k_f: float = 1.0e-5, k_m: float = 1.3e-7, actuation: str = "rotor_thrust") -> None:
        one_of("config", config, CONFIGS)
        self.config = config
        self.arm = positive("arm", arm)
        self.k_f = positive("k_f", k_f)
        self.k_m = positive("k_m", k_m)
        # the yaw torque per unit thrust: k_m / k_f for rotor speeds, else the parameter
        self.kappa = self.k_m / self.k_f if actuation == "rotor_speed" else positive("kappa", kappa)
        self.M = mixer(config, self.arm, self.kappa)
        self.Minv = invert4(self.M)

    def thrusts(self, T: float, tau: Vec3) -> tuple[float, float, float, float]:
        """Rotor thrusts ``M_mix^-1 (T, tau)`` (N; any sign: the exact inverse)."""
        u = (T, tau[0], tau[1], tau[2])
        return tuple(r[0] * u[0] + r[1] * u[1] + r[2] * u[2] + r[3] * u[3] for r in self.Minv)  # type: ignore[return-value]

    def mix(self, f) -> tuple[float, Vec3]:
        """``(T, tau) = M_mix f`` for the rotor thrusts ``f`` (N)."""
        m = self.M
        out = [r[0] * f[0] + r[1] * f[1] + r[2] * f[2] + r[3] * f[3] for r in m]
        return out[0], (out[1], out[2], out[3])

    def speeds(self, f) -> tuple[tuple[float, float, float, float], int]:
        """Rotor speeds ``sqrt(f / k_f)`` (rad/s) for the rotor thrusts ``f``; a negative
        thrust gives 0. Returns the speeds and the number of rotors clipped so."""
        clipped = sum(1 for x in f if x < 0.0)
        k = self.k_f
        return tuple(math.sqrt(x / k) if x > 0.0 else 0.0 for x in f), clipped  # type: ignore[return-value]

    def thrusts_of_speeds(self, omega) -> tuple[float, float, float, float]:
        """Rotor thrusts ``k_f omega^2`` (N) of the rotor speeds ``omega`` (rad/s)."""
        k = self.k_f
        return tuple(k * w * w for w in omega)  # type: ignore[return-value]

    def hover_speed(self, m: float, g: float) -> float:
        """The rotor speed at which four rotors carry ``m g``: ``sqrt(m g / (4 k_f))``, rad/s."""
        return math.sqrt(m * g / (4.0 * self.k_f))


# ---------------------------------------------------------------------------- the adapter


def _unit(q: Quat) -> Quat:
    """``q / |q|``; the identity for a zero quaternion (inputs a host has not set yet: a master
    that initializes the adapter before the model that feeds it)."""
    n = math.sqrt(q[0] * q[0] + q[1] * q[1] + q[2] * q[2] + q[3] * q[3])
    if not n > 0.0:
        return Q_ONE
    return (q[0] / n, q[1] / n, q[2] / n, q[3] / n)


class ConventionOutputs:
    """One sample of :class:`ConventionsAdapter`: every output, by port name."""
    __slots__ = ("out_p", "out_v", "out_q", "out_euler", "out_R", "out_w",
                 "out_T", "out_tau", "out_f", "out_omega", "clipped")

    def __init__(self, **kw) -> None:
        for k, v in kw.items():
            setattr(self, k, v)


class ConventionsAdapter:
    """Converts a vehicle's state and its actuation between quadfmu's conventions and a
    foreign model's, in two independent paths, each with its direction:

    * the state path (``state``): position ``p``, velocity ``v``, attitude (quaternion
      ``q``, Euler angles, rotation matrix ``R``) and body rates ``w``. With
      ``"to_quadfmu"`` its inputs are the foreign model's, in the conventions ``world``,
      ``body``, ``quaternion``, ``velocity``, the attitude read from the representation
      ``attitude``; its outputs are quadfmu's (and the Euler angles and matrix in
      quadfmu's frames). With ``"from_quadfmu"`` its inputs are quadfmu's (``p``, ``v``,
      ``q``, ``w``) and its outputs the foreign model's, every attitude representation.
    * the command path (``command``): total thrust ``T`` and torques ``tau``, or the
      four rotor thrusts ``f`` or speeds ``omega``. With ``"from_quadfmu"`` its inputs are
      quadfmu's ``T``, ``tau`` (FRD) and its outputs ``T``, ``tau`` in the foreign body
      frame, the rotor thrusts and the rotor speeds; with ``"to_quadfmu"`` its inputs are
      the foreign model's, read in the representation ``actuation``, and its outputs
      quadfmu's ``T``, ``tau`` (and the rotor thrusts and speeds).

    No lag: every output is a function of the inputs at the same instant, apart from the
    sign of a quaternion made from Euler angles or a matrix, which follows the previous
    sample's (:meth:`advance` commits it).
    """

    def __init__(self, state: str = "to_quadfmu", command: str = "from_quadfmu", world: str = "NED",
                 body: str = "FRD", quaternion: str = "scalar_last", attitude: str = "quaternion",
                 velocity: str = "body", actuation: str = "thrust_torque", config: str = "x",
                 arm: float = 0.18, kappa: float = 0.013, k_f: float = 1.0e-5, k_m: float = 1.3e-7) -> None:
        self.state_direction = one_of("state", state, DIRECTIONS)
        self.command_direction = one_of("command", command, DIRECTIONS)
        self.world = one_of("world", world, WORLD_FRAMES)
        self.body = one_of("body", body, BODY_FRAMES)
        self.quaternion = one_of("quaternion", quaternion, QUATERNION_ORDERS)
        self.attitude = one_of("attitude", attitude, ATTITUDES)
        self.velocity = one_of("velocity", velocity, VELOCITIES)
        self.actuation = one_of("actuation", actuation, ACTUATIONS)
        self.rotors = Rotors(config, arm, kappa, k_f, k_m, actuation)
        self.reset()

    def reset(self) -> None:
        self._hint: Quat | None = None      # the last committed quaternion from Euler angles or R
        self._next: Quat | None = None

    def state(self) -> list[float]:
        h = self._hint
        n = self._next
        return [0.0 if h is None else 1.0, *(h or Q_ONE), 0.0 if n is None else 1.0, *(n or Q_ONE)]

    def set_state(self, s) -> None:
        s = [float(x) for x in s]
        self._hint = (s[1], s[2], s[3], s[4]) if s[0] else None
        self._next = (s[6], s[7], s[8], s[9]) if s[5] else None

    # ------------------------------------------------------------------ one sample
    def _state_to_quadfmu(self, p, v, q, euler, R, w):
        world, body = self.world, self.body
        if self.attitude == "quaternion":
            q_ours = _unit(quaternion_from_frames(read_quaternion(q, self.quaternion), world, body))
        else:
            Rf = matrix_from_euler(*euler) if self.attitude == "euler" else unflat(R)
            q_ours = quaternion_from_matrix(matrix_to_frames(Rf, world, body), self._hint)
            self._next = q_ours
        v_in = world_vector(v, world) if self.velocity == "inertial" else body_vector(v, body)
        v_ours = velocity_to_body(v_in, q_ours) if self.velocity == "inertial" else v_in
        R_ours = rotation(q_ours)
        return dict(out_p=world_vector(p, world), out_v=v_ours, out_q=q_ours,
                    out_euler=euler_from_matrix(R_ours), out_R=flat(R_ours), out_w=body_vector(w, body))

    def _state_from_quadfmu(self, p, v, q, w):
        world, body = self.world, self.body
        q = _unit(q)
        q_f = quaternion_to_frames(q, world, body)
        R_f = rotation(q_f)
        v_out = world_vector(velocity_to_world(v, q), world) if self.velocity == "inertial" \
            else body_vector(v, body)
        return dict(out_p=world_vector(p, world), out_v=v_out, out_q=order_quaternion(q_f, self.quaternion),
                    out_euler=euler_from_matrix(R_f), out_R=flat(R_f), out_w=body_vector(w, body))

    def _command_from_quadfmu(self, T, tau):
        r = self.rotors
        f = r.thrusts(T, tau)
        omega, clipped = r.speeds(f)
        return dict(out_T=T, out_tau=body_vector(tau, self.body), out_f=f, out_omega=omega, clipped=clipped)

    def _command_to_quadfmu(self, T, tau, f, omega):
        r = self.rotors
        if self.actuation == "thrust_torque":
            T_ours, tau_ours = T, body_vector(tau, self.body)
            f_out = r.thrusts(T_ours, tau_ours)
            omega_out, clipped = r.speeds(f_out)
        else:
            f_out = tuple(f) if self.actuation == "rotor_thrust" else r.thrusts_of_speeds(omega)
            T_ours, tau_ours = r.mix(f_out)
            omega_out, clipped = r.speeds(f_out)
            if self.actuation == "rotor_speed":
                omega_out = tuple(omega)
        return dict(out_T=T_ours, out_tau=tau_ours, out_f=f_out, out_omega=omega_out, clipped=clipped)

    def compute(self, in_p: Vec3 = (0.0, 0.0, 0.0), in_v: Vec3 = (0.0, 0.0, 0.0),
                in_q: Quat = (0.0, 0.0, 0.0, 1.0), in_euler: Vec3 = (0.0, 0.0, 0.0),
                in_R: tuple = (1.0, 0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 1.0), in_w: Vec3 = (0.0, 0.0, 0.0),
                in_T: float = 0.0, in_tau: Vec3 = (0.0, 0.0, 0.0), in_f=(0.0, 0.0, 0.0, 0.0),
                in_omega=(0.0, 0.0, 0.0, 0.0)) -> ConventionOutputs:
        """Both paths for the inputs at one instant (the state is not changed)."""
        self._next = None
        if self.state_direction == "to_quadfmu":
            s = self._state_to_quadfmu(in_p, in_v, in_q, in_euler, in_R, in_w)
        else:
            s = self._state_from_quadfmu(in_p, in_v, in_q, in_w)
        if self.command_direction == "from_quadfmu":
            c = self._command_from_quadfmu(in_T, in_tau)
        else:
            c = self._command_to_quadfmu(in_T, in_tau, in_f, in_omega)
        return ConventionOutputs(**s, **c)

    def advance(self, h: float) -> None:
        """Commit the last computed sample: its quaternion is the next one's sign reference."""
        if self._next is not None:
            self._hint = self._next
        self._next = None

