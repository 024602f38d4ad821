"""Reference generator: desired position ``p_d`` (C^4) and yaw ``psi_d`` (C^2).

Raw references ``r(t)`` (inertial NED-like frame, z down, metres and radians). Every
kind starts at the initial point ``p0`` with yaw ``psi0`` and holds its last point
and yaw when it ends:

* ``"hover"``: the constant point ``p0`` with yaw ``psi0``;
* ``"step"``: ``p0`` before ``t_step`` and ``p1`` from ``t_step`` on (yaw ``psi0``);
* ``"yaw_step"``: position held at ``p0``; yaw ``psi0`` before ``t_step``, ``psi1``
  from ``t_step`` on;
* ``"yaw_ramp"``: position held at ``p0``; from ``t_start`` the yaw turns from
  ``psi0`` to ``psi1`` at the constant rate ``yaw_rate`` (> 0, the sign follows
  ``psi1 - psi0``), then holds ``psi1``;
* ``"lemniscate"``: ``p0``/``psi0`` before ``t_start``, then the lemniscate of
  Gerono of eq. (81) in ``tau = t - t_start``::

      p_d(tau) = 2 [cos(psi), sin(2 psi)/2, cos(psi)/3] - [2.7, 1.2, 1.75],
      psi(tau) = (3 pi / 32) tau,                                     (81)

  with the same ``psi`` as the yaw reference. It runs for ``laps`` laps of
  ``2 pi / (3 pi / 32) = 64/3`` s each and then holds its final point and yaw. The
  yaw is not wrapped: after two laps it holds ``4 pi`` (the same heading as 0),
  because wrapping would put a jump into the signal that the filter would turn
  into a spurious full turn. The raw reference jumps from ``p0`` to the curve at
  ``t_start``; the filter smooths that jump. With ``lemniscate_yaw = "fixed"``
  (default ``"ramp"``, (81)) the yaw holds ``psi0`` along the path instead;
* ``"circle"`` and ``"helix"``: ``p0``/``psi0`` before ``t_start``, then, with
  ``theta = phase0 + omega tau``::

      p_d(tau) = centre + [radius cos(theta), radius sin(theta), -climb_rate tau]

  for ``turns`` turns (``2 pi turns / |omega|`` s), then the final point. ``omega``
  (rad/s, nonzero) turns from x towards y (clockwise seen from above in NED);
  ``climb_rate`` (m/s) is the upward speed, 0 for a circle (a circle refuses any
  other). Yaw (``yaw_mode``): ``"fixed"`` holds ``psi0``; ``"heading"`` points along
  the horizontal velocity, ``psi = theta + sgn(omega) pi/2 + 2 pi k`` with the
  ``k`` that puts the start within pi of ``psi0`` (not wrapped);
* ``"waypoints"``: from ``p0``/``psi0`` at ``t_start``, straight legs at constant
  velocity through the points of the String ``waypoints``, then the last point. A
  point is ``x y z`` or ``x y z psi`` (all points alike; without ``psi`` the yaw
  stays ``psi0``, with it the yaw moves linearly along each leg), points are
  separated by ``;`` and numbers by spaces or commas: ``"0 0 -1; 2 0 -1; 2 2 -1.5"``.
  ``waypoint_times`` (same format, one time per point, increasing, the first after
  ``t_start``) gives the time each point is reached; when it is empty each leg lasts
  ``max(distance / speed, |yaw change| / yaw_rate)``;
* ``"table"``: a trajectory read from the CSV file ``table_file``: a header line
  naming the columns ``t, x, y, z`` and optionally ``psi`` (any order; blank lines
  and lines starting with ``#`` are skipped), then one row per sample with the time
  (s, strictly increasing) and the position (m, NED) and yaw (rad, not wrapped).
  Before the first time the reference is ``p0``/``psi0``; between rows it is
  interpolated linearly; after the last row it holds the last row. The file is read
  once, when the generator is made; a missing file, bad columns or values and a time
  that does not increase raise :class:`ParameterError` for ``table_file`` with one
  line naming the file and the line.

A path may also be a ``file:`` URI.

Filter. The paper smooths the reference with "a second-order low-pass filter with
a natural frequency of 2 Hz". The controller, however, needs ``p_d`` of class C^4
(velocity, acceleration, jerk and snap enter (39) and Section 2.2) and ``psi_d``
of class C^2. A second-order filter driven by a reference with jumps only yields
an output of class C^1: its second derivative jumps with the input, and its third
and fourth derivatives do not exist there. So each axis (x, y, z and yaw) is
filtered here by a linear low-pass filter of order ``n = order >= 5`` with all its
poles at ``-w_n``, ``w_n = 2 pi f_n`` (``f_n = 2`` Hz by default), and unity DC
gain, i.e. the transfer function ``w_n^n / (s + w_n)^n``::

    y^(n) = w_n^n (r - y) - sum_{k=1}^{n-1} C(n, k) w_n^(n-k) y^(k).

Its state is ``(y, y', ..., y^(n-1))``, so for ``n >= 5`` every derivative the
controller uses (up to the fourth) is a state, obtained without numerical
differentiation, and ``y^(4)`` is continuous even where ``r`` jumps (``y^(n)``
jumps with ``r``). The price is more lag than the paper's filter: the low-frequency
delay is ``n / w_n`` = 0.40 s for n = 5 at 2 Hz, against ``2 zeta / w_n`` = 0.16 s
for a critically damped second-order filter (0.11 s for zeta = 0.7). Every kind goes
through the same filter, and the corners of waypoint legs and table rows come out
C^4 like the jumps of a step.

Integration. Over each step ``[t, t + h]`` the filter state is advanced by the
classical RK4 method over ``substeps`` equal substeps (more if ``h w_n / substeps``
would exceed 1), with the raw ``r`` evaluated analytically at the substep nodes
(start, midpoint and end of every substep). Where ``r`` or its derivatives are
discontinuous inside the step (``t_start``, the end of the laps, ``t_step``, the
corners of legs and rows) the step is split there, and each piece uses the analytic
expression of the regime it lies in, so a jump is never sampled half way through a
substep and the result does not depend on whether the switching time falls on the
step grid. Because the filter is linear and time invariant, that RK4 update over a
step is an exact linear map of the state and of the input samples; the map is built
once per step size from the literal RK4 recursion and applied in plain Python floats.

Start. The filter starts at rest at the initial point ``p0``, ``psi0`` (the raw
reference before anything moves), whatever the raw reference is at the start time:
a step with ``t_step`` at or before the start, or a curve that has already begun, is
then a filtered transition from ``p0`` that begins at the start time.

Governor (``governor=True``, kinds ``lemniscate``, ``circle``, ``helix``). The paper's
law needs ``k_min > 0`` (48), i.e. ``||g e3 - p_d''|| < T_max/m``; a curve flown too
fast asks for more, k_min is clipped at 0 and nothing keeps the altitude. The
governor retimes the curve instead of changing its shape: the curve ``c`` is followed
in a path time ``sigma(t)``, ``r(t) = c(sigma(t))``, whose rate ``s = dsigma/dt`` rises
smoothly from 0 to ``s_max <= 1`` over ``governor_ramp`` seconds, holds, and falls
smoothly to 0 as the curve ends (``s`` is the septic smoothstep
``35x^4 - 84x^5 + 70x^6 - 20x^7`` on the ramps, so ``s`` is C^3 and ``sigma`` C^4).
``s_max`` is the largest rate (never above 1) for which the raw acceleration
``c'' s^2 + c' s'`` keeps ``||g e3 - r''|| <= T_max/m - k_margin`` all along (checked
on the curve sampled densely). A lateral acceleration asked at ``s = 1`` is scaled by
``s_max^2``: the same curve, flown slower. The raw derivatives follow from the chain
rule (Faa di Bruno) with the analytic ``sigma', ..., sigma''''``. The bound carries
over to the filtered reference: for an input that is C^1 (no jump), the filtered
acceleration is ``g * r''`` with the filter's impulse response ``g >= 0`` of unit
integral, a weighted mean of the raw accelerations, and the set of admissible
accelerations is a ball, so it contains every such mean. That needs ``p0`` at the
start of the curve; otherwise the jump onto the curve is filtered but not governed
(:attr:`ReferenceGenerator.warnings` says so). The governor does not see the vehicle:
``m``, ``T_max`` and ``g`` are its own parameters and must be the controller's.

``filtered=False`` gives the raw analytic reference and its analytic derivatives
instead (zero derivatives on the constant parts).
"""
from __future__ import annotations

import csv
import math
from bisect import bisect_left, bisect_right
from typing import NamedTuple
from urllib.parse import unquote, urlparse

from quadfmu import paper
from quadfmu.plant.validation import ParameterError, finite, integer, nonnegative, positive, vector, one_of


class ReferenceSample(NamedTuple):
    """The reference at one instant: p_d and four derivatives (inertial NED frame, m, m/s,
    m/s^2, m/s^3, m/s^4), psi_d and two derivatives (rad, rad/s, rad/s^2)."""
    p_d: tuple
    v_d: tuple
    a_d: tuple
    j_d: tuple
    s_d: tuple
    psi_d: float
    psi_d_dot: float
    psi_d_ddot: float


OUTPUT_NAMES = (
    "p_d_x", "p_d_y", "p_d_z",
    "v_d_x", "v_d_y", "v_d_z",
    "a_d_x", "a_d_y", "a_d_z",
    "j_d_x", "j_d_y", "j_d_z",
    "s_d_x", "s_d_y", "s_d_z",
    "psi_d", "psi_d_dot", "psi_d_ddot",
)

#: Angular rate of the lemniscate parameter, psi = (3 pi / 32) tau (81), rad/s.
LEMNISCATE_RATE = 3.0 * math.pi / 32.0
#: Duration of one lap of (81), s.
LAP_TIME = 2.0 * math.pi / LEMNISCATE_RATE
KINDS = ("lemniscate", "hover", "step", "circle", "helix", "yaw_step", "yaw_ramp", "waypoints",
         "table")
#: Kinds the governor can retime (smooth curves).
GOVERNED_KINDS = ("lemniscate", "circle", "helix")
YAW_MODES = ("fixed", "heading")
#: Yaw along the lemniscate: the ramp psi of (81), or psi0 held.
LEMNISCATE_YAWS = ("ramp", "fixed")
TABLE_COLUMNS = ("t", "x", "y", "z", "psi")
#: Largest number of RK4 substeps of the filter in one step (bounds the work of a doStep).
MAX_SUBSTEPS = 10000
#: Samples of the curve on which the governor checks the acceleration bound.
GOVERNOR_SAMPLES = 2000
Z3 = (0.0, 0.0, 0.0)

#: (x, y, z, psi) of the raw reference at one time.
Point4 = tuple[float, float, float, float]
#: The rows of the filter's step map and the sample offsets (ReferenceGenerator._map).
StepMap = tuple[tuple[tuple[float, ...], ...], tuple[float, ...]]


class _Regime:
    """A raw reference valid over a time interval: ``r(t)`` is (x, y, z, psi) at t,
    ``derivatives(t)`` the 18 values of :data:`OUTPUT_NAMES`."""

    def __call__(self, t: float) -> Point4:
        return self.value(t)

    def value(self, t: float) -> Point4:
        raise NotImplementedError

    def derivatives(self, t: float) -> tuple[float, ...]:
        raise NotImplementedError


class _Constant(_Regime):
    """A constant raw reference: point ``p`` and yaw ``psi``."""

    def __init__(self, p: tuple[float, ...], psi: float) -> None:
        self.point: Point4 = (p[0], p[1], p[2], psi)
        z = (0.0, 0.0, 0.0)
        self.full: tuple[float, ...] = (p[0], p[1], p[2], *z, *z, *z, *z, psi, 0.0, 0.0)

    def value(self, t: float) -> Point4:
        return self.point

    def derivatives(self, t: float) -> tuple[float, ...]:
        return self.full


class _Lemniscate(_Regime):
    """The lemniscate of Gerono (81), started at ``t0``; its yaw is the curve's parameter psi
    (the ramp of (81)) or, with ``fixed_yaw`` set, that constant."""

    def __init__(self, t0: float, fixed_yaw: float | None = None) -> None:
        self.t0 = t0
        self.fixed_yaw = fixed_yaw

    def value(self, t: float) -> Point4:
        psi = LEMNISCATE_RATE * (t - self.t0)
        c = math.cos(psi)
        s = math.sin(psi)
        yaw = psi if self.fixed_yaw is None else self.fixed_yaw
        return (2.0 * c - 2.7, 2.0 * s * c - 1.2, (2.0 / 3.0) * c - 1.75, yaw)

    def derivatives(self, t: float) -> tuple[float, ...]:
        w = LEMNISCATE_RATE
        psi = w * (t - self.t0)
        c, s = math.cos(psi), math.sin(psi)
        c2, s2 = c * c - s * s, 2.0 * s * c          # cos(2 psi), sin(2 psi)
        d = 2.0 * w
        # k-th derivatives (k = 1..4) of 2 cos(psi), sin(2 psi) and (2/3) cos(psi)
        x = (-2.0 * w * s, -2.0 * w**2 * c, 2.0 * w**3 * s, 2.0 * w**4 * c)
        y = (d * c2, -d**2 * s2, -d**3 * c2, d**4 * s2)
        out = [2.0 * c - 2.7, s2 - 1.2, (2.0 / 3.0) * c - 1.75]
        for k in range(4):
            out += [x[k], y[k], x[k] / 3.0]
        if self.fixed_yaw is not None:
            return (*out, self.fixed_yaw, 0.0, 0.0)
        return (*out, psi, w, 0.0)


class _Circle(_Regime):
    """A circle or helix started at ``t0``: theta = phase0 + omega (t - t0),
    p = centre + [R cos theta, R sin theta, -climb (t - t0)]; yaw fixed at ``psi`` or, with
    ``heading`` (an offset), theta + heading."""

    def __init__(self, t0: float, centre: tuple[float, ...], radius: float, omega: float, climb: float,
                 phase0: float, psi: float, heading: float | None) -> None:
        self.t0, self.c, self.R, self.w, self.climb = t0, centre, radius, omega, climb
        self.phase0, self.psi, self.heading = phase0, psi, heading

    def value(self, t: float) -> Point4:
        tau = t - self.t0
        th = self.phase0 + self.w * tau
        c = self.c
        yaw = self.psi if self.heading is None else th + self.heading
        return (c[0] + self.R * math.cos(th), c[1] + self.R * math.sin(th),
                c[2] - self.climb * tau, yaw)

    def derivatives(self, t: float) -> tuple[float, ...]:
        tau = t - self.t0
        w, R, c = self.w, self.R, self.c
        th = self.phase0 + w * tau
        co, si = math.cos(th), math.sin(th)
        r1, r2, r3, r4 = R * w, R * w * w, R * w ** 3, R * w ** 4
        if self.heading is None:
            yaw = (self.psi, 0.0, 0.0)
        else:
            yaw = (th + self.heading, w, 0.0)
        return (c[0] + R * co, c[1] + R * si, c[2] - self.climb * tau,
                -r1 * si, r1 * co, -self.climb,
                -r2 * co, -r2 * si, 0.0,
                r3 * si, -r3 * co, 0.0,
                r4 * co, r4 * si, 0.0,
                *yaw)


class _Linear(_Regime):
    """Constant velocity ``v`` and yaw rate from the point ``p``, yaw ``psi`` at ``t0``."""

    def __init__(self, t0: float, p: tuple[float, ...], v: tuple[float, ...], psi: float,
                 psi_rate: float) -> None:
        self.t0, self.p, self.v, self.psi, self.psi_rate = t0, p, v, psi, psi_rate

    def value(self, t: float) -> Point4:
        tau = t - self.t0
        p, v = self.p, self.v
        return (p[0] + v[0] * tau, p[1] + v[1] * tau, p[2] + v[2] * tau, self.psi + self.psi_rate * tau)

    def derivatives(self, t: float) -> tuple[float, ...]:
        x, y, z, psi = self.value(t)
        return (x, y, z, *self.v, *Z3, *Z3, *Z3, psi, self.psi_rate, 0.0)


def _smoothstep(x: float) -> tuple[float, float, float, float, float]:
    """phi(x) = 35x^4 - 84x^5 + 70x^6 - 20x^7 on [0, 1] (phi', phi'', phi''' vanish at
    both ends), its integral Phi(x) (Phi(1) = 1/2) and phi', phi'', phi'''."""
    x2 = x * x
    x3 = x2 * x
    u = 1.0 - x
    Phi = x3 * x2 * (7.0 - 14.0 * x + 10.0 * x2 - 2.5 * x3)
    phi = x3 * x * (35.0 - 84.0 * x + 70.0 * x2 - 20.0 * x3)
    d1 = 140.0 * x3 * u * u * u
    d2 = 420.0 * x2 * u * u * (1.0 - 2.0 * x)
    d3 = 840.0 * x * u * (1.0 - 5.0 * x + 5.0 * x2)
    return Phi, phi, d1, d2, d3


class TimeLaw:
    """Path time sigma(t), t >= 0, of the governor: its rate s = dsigma/dt rises from 0 to
    ``s_max`` over ``ramp`` seconds, holds, and falls back to 0 so that sigma reaches
    ``sigma_end``; the ramps are the septic smoothstep, so s is C^3. (The ramps are
    shortened when the path is too short for two full ones.)"""

    def __init__(self, s_max: float, ramp: float, sigma_end: float) -> None:
        self.s = s_max
        self.sigma_end = sigma_end
        self.ramp = min(ramp, sigma_end / s_max)
        self.hold = sigma_end / s_max - self.ramp          # >= 0: time at full rate
        self.duration = 2.0 * self.ramp + self.hold

    def jet(self, t: float) -> tuple[float, float, float, float, float]:
        """(sigma, sigma', sigma'', sigma''', sigma'''') at ``t``."""
        s, T = self.s, self.ramp
        if t <= 0.0:
            return 0.0, 0.0, 0.0, 0.0, 0.0
        if t >= self.duration:
            return self.sigma_end, 0.0, 0.0, 0.0, 0.0
        if t < T:
            Phi, phi, d1, d2, d3 = _smoothstep(t / T)
            return s * T * Phi, s * phi, s * d1 / T, s * d2 / (T * T), s * d3 / (T * T * T)
        if t <= T + self.hold:
            return s * (0.5 * T + (t - T)), s, 0.0, 0.0, 0.0
        Phi, phi, d1, d2, d3 = _smoothstep((self.duration - t) / T)
        return (self.sigma_end - s * T * Phi, s * phi, -s * d1 / T, s * d2 / (T * T),
                -s * d3 / (T * T * T))


class _Governed(_Regime):
    """A curve (a regime of path time, started at 0) followed in the path time sigma(t - t0)
    of a :class:`TimeLaw`; derivatives by the chain rule (Faa di Bruno)."""

    def __init__(self, curve: _Regime, t0: float, law: TimeLaw) -> None:
        self.curve, self.t0, self.law = curve, t0, law

    def value(self, t: float) -> Point4:
        return self.curve.value(self.law.jet(t - self.t0)[0])

    def derivatives(self, t: float) -> tuple[float, ...]:
        s0, s1, s2, s3, s4 = self.law.jet(t - self.t0)
        d = self.curve.derivatives(s0)
        s1_2 = s1 * s1
        k3 = (s1_2 * s1, 3.0 * s1 * s2, s3)
        k4 = (s1_2 * s1_2, 6.0 * s1_2 * s2, 3.0 * s2 * s2 + 4.0 * s1 * s3, s4)
        out: list[float] = list(d[0:3])
        out += [d[3 + i] * s1 for i in range(3)]                                   # p'
        out += [d[6 + i] * s1_2 + d[3 + i] * s2 for i in range(3)]                 # p''
        out += [d[9 + i] * k3[0] + d[6 + i] * k3[1] + d[3 + i] * k3[2] for i in range(3)]
        out += [d[12 + i] * k4[0] + d[9 + i] * k4[1] + d[6 + i] * k4[2] + d[3 + i] * k4[3]
                for i in range(3)]
        return (*out, d[15], d[16] * s1, d[17] * s1_2 + d[16] * s2)


# ----------------------------------------------------------------- list inputs
def _numbers(name, text, what):
    out = []
    for item in text.replace(",", " ").split():
        try:
            x = float(item)
        except ValueError:
            raise ParameterError(name, f"{what}: {item!r} is not a number") from None
        if not math.isfinite(x):
            raise ParameterError(name, f"{what}: {item!r} is not finite")
        out.append(x)
    return out


def parse_waypoints(text):
    """The points of the ``waypoints`` String: ``"x y z [psi]; ..."`` (see the module
    docstring); a list of 3- or 4-tuples, all of one length."""
    rows = [r for r in str(text).replace("\n", ";").split(";") if r.strip()]
    if not rows:
        raise ParameterError("waypoints", "kind 'waypoints' needs at least one point, "
                                          "e.g. \"0 0 -1; 2 0 -1\" (x y z [psi] per point)")
    points = [tuple(_numbers("waypoints", r, f"point {i + 1}")) for i, r in enumerate(rows)]
    width = len(points[0])
    for i, p in enumerate(points):
        if len(p) not in (3, 4):
            raise ParameterError("waypoints", f"point {i + 1} has {len(p)} numbers; a point is "
                                              "x y z or x y z psi")
        if len(p) != width:
            raise ParameterError("waypoints", f"point {i + 1} has {len(p)} numbers, point 1 has "
                                              f"{width}: give psi for every point or for none")
    return points


def _local_path(path):
    text = str(path).strip()
    if text.lower().startswith("file:"):
        u = urlparse(text)
        return unquote(u.path) if not u.netloc or u.netloc == "localhost" else text
    return text


def load_table(path):
    """Read a trajectory CSV (see the module docstring): ``(times, points, yaws)``, yaws
    None without a ``psi`` column. Every problem raises :class:`ParameterError` for
    ``table_file`` naming the file and the line."""
    name = "table_file"
    if not str(path).strip():
        raise ParameterError(name, "kind 'table' needs the CSV file of the trajectory")
    path = _local_path(path)
    try:
        with open(path, newline="", encoding="utf-8") as f:
            lines = list(enumerate(csv.reader(f), start=1))
    except FileNotFoundError:
        raise ParameterError(name, f"{path}: file not found") from None
    except IsADirectoryError:
        raise ParameterError(name, f"{path}: is a folder, not a CSV file") from None
    except UnicodeDecodeError as e:
        raise ParameterError(name, f"{path}: not UTF-8 text ({e.reason})") from None
    except (OSError, csv.Error) as e:
        raise ParameterError(name, f"{path}: cannot read: {getattr(e, 'strerror', None) or e}") from None
    rows = [(n, [c.strip() for c in r]) for n, r in lines
            if r and any(c.strip() for c in r) and not r[0].lstrip().startswith("#")]
    expected = "the columns are t, x, y, z and optionally psi"
    if not rows:
        raise ParameterError(name, f"{path}: no header line ({expected})")
    head_line, header = rows[0]
    names = [c.lower() for c in header]
    for c in names:
        if c not in TABLE_COLUMNS:
            raise ParameterError(name, f"{path}: line {head_line}: unknown column {c!r} ({expected})")
        if names.count(c) > 1:
            raise ParameterError(name, f"{path}: line {head_line}: column {c!r} appears twice")
    for c in TABLE_COLUMNS[:4]:
        if c not in names:
            raise ParameterError(name, f"{path}: line {head_line}: no column {c!r} ({expected})")
    col = {c: names.index(c) for c in names}
    times, points, yaws = [], [], []
    prev = None
    for n, r in rows[1:]:
        if len(r) != len(names):
            raise ParameterError(name, f"{path}: line {n}: {len(r)} values for the {len(names)} "
                                       f"columns {', '.join(names)}")
        vals = {}
        for c in names:
            text = r[col[c]]
            try:
                x = float(text)
            except ValueError:
                raise ParameterError(name, f"{path}: line {n}: {c} = {text!r} is not a number") from None
            if not math.isfinite(x):
                raise ParameterError(name, f"{path}: line {n}: {c} = {text!r} is not finite")
            vals[c] = x
        if prev is not None and not vals["t"] > prev[1]:
            raise ParameterError(name, f"{path}: line {n}: time {vals['t']:g} s does not increase "
                                       f"(line {prev[0]} has {prev[1]:g} s)")
        prev = (n, vals["t"])
        times.append(vals["t"])
        points.append((vals["x"], vals["y"], vals["z"]))
        yaws.append(vals.get("psi"))
    if not times:
        raise ParameterError(name, f"{path}: no data rows after the header (line {head_line})")
    return times, points, (yaws if "psi" in names else None)


def _legs(t_first, p_first, psi_first, times, points, yaws):
    """Segments of straight legs through (times[i], points[i], yaws[i]) from the point
    ``p_first``, yaw ``psi_first`` at ``t_first``; holds the last point afterwards."""
    segs = []
    t_a, p_a, y_a = t_first, p_first, psi_first
    for t_b, p_b, y_b in zip(times, points, yaws):
        dt = t_b - t_a
        if dt > 0.0:
            v = tuple((b - a) / dt for a, b in zip(p_a, p_b))
            segs.append((t_a, t_b, _Linear(t_a, p_a, v, y_a, (y_b - y_a) / dt)))
        t_a, p_a, y_a = t_b, p_b, y_b
    segs.append((t_a, math.inf, _Constant(p_a, y_a)))
    return segs


# ----------------------------------------------------------------- parameters
# The keyword parameters of ReferenceGenerator by what uses them (their names are those of
# the QuadReference FMU's parameters). A group is made from the keywords it names, which it
# takes out of ``given`` (the defaults are here); it checks its numbers whatever the kind
# (an FMU refuses any invalid one); the Strings are read only by the kinds that use them.


class StepParameters:
    """``step``: the point ``p1`` (m, NED) from ``t_step`` (s), which is also the time of a
    ``yaw_step``."""

    def __init__(self, given):
        self.p1 = vector("p1", given.pop("p1", (0.0, 0.0, 0.0)))
        self.t_step = finite("t_step", given.pop("t_step", 0.0))


class YawParameters:
    """``yaw_step`` and ``yaw_ramp``: the yaw ``psi1`` (rad) after the step, at the end of the
    ramp; ``yaw_rate`` (rad/s, > 0): the ramp's rate, and the yaw rate of waypoint legs
    without times."""

    def __init__(self, given):
        self.psi1 = finite("psi1", given.pop("psi1", 0.0))
        self.yaw_rate = positive("yaw_rate", given.pop("yaw_rate", 0.5))


class LemniscateParameters:
    """``lemniscate`` (81): ``laps`` (>= 0, may be fractional) of 64/3 s each;
    ``lemniscate_yaw`` "ramp" (the psi of (81)) or "fixed" (psi0 held)."""

    def __init__(self, given):
        self.laps = nonnegative("laps", given.pop("laps", 2))
        self.lemniscate_yaw = given.pop("lemniscate_yaw", "ramp")
        one_of("lemniscate_yaw", self.lemniscate_yaw, LEMNISCATE_YAWS)


class CircleParameters:
    """``circle`` and ``helix``: ``centre`` (m, NED), ``radius`` (m, > 0), ``omega`` (rad/s,
    nonzero, positive from x towards y), ``climb_rate`` (m/s, upward; 0 for a circle),
    ``turns`` (> 0), ``phase0`` (rad) and ``yaw_mode`` ("fixed" or "heading")."""

    def __init__(self, given):
        self.centre = vector("centre", given.pop("centre", (0.0, 0.0, -1.0)))
        self.radius = positive("radius", given.pop("radius", 1.0))
        self.omega = finite("omega", given.pop("omega", 0.5))
        if self.omega == 0.0:
            raise ParameterError("omega", "must be nonzero (rad/s; its sign sets the direction)")
        self.climb_rate = finite("climb_rate", given.pop("climb_rate", 0.0))
        self.turns = positive("turns", given.pop("turns", 1.0))
        self.phase0 = finite("phase0", given.pop("phase0", 0.0))
        self.yaw_mode = given.pop("yaw_mode", "fixed")
        one_of("yaw_mode", self.yaw_mode, YAW_MODES)


class WaypointParameters:
    """``waypoints``: the points (a String, :func:`parse_waypoints`), the times they are
    reached (``waypoint_times``, a String; empty: from ``speed``, m/s, > 0, and the
    ``yaw_rate`` of :class:`YawParameters`)."""

    def __init__(self, given):
        self.waypoints = given.pop("waypoints", "")
        self.waypoint_times = given.pop("waypoint_times", "")
        self.speed = positive("speed", given.pop("speed", 1.0))


class TableParameters:
    """``table``: the CSV file ``table_file`` (a path or a ``file:`` URI, :func:`load_table`)."""

    def __init__(self, given):
        self.table_file = given.pop("table_file", "")


class GovernorParameters:
    """The governor (module docstring), for kinds :data:`GOVERNED_KINDS`: ``governor`` on or
    off, the vehicle it assumes (``m`` kg, ``T_max`` N, ``g`` m/s^2), the k_min (48) it leaves
    for the feedback (``k_margin``, m/s^2) and the time it takes to start and stop the curve
    (``governor_ramp``, s)."""

    def __init__(self, given):
        self.governor = bool(given.pop("governor", False))
        self.m = positive("m", given.pop("m", paper.M))
        self.T_max = positive("T_max", given.pop("T_max", paper.T_MAX))
        self.g = positive("g", given.pop("g", paper.G))
        self.k_margin = nonnegative("k_margin", given.pop("k_margin", 1.0))
        self.governor_ramp = positive("governor_ramp", given.pop("governor_ramp", 3.0))


class FilterParameters:
    """The filter (module docstring): natural frequency ``f_n`` (Hz), ``order`` (integer, 5 to
    12), ``filtered`` (False: the raw reference) and ``substeps`` (RK4 substeps per step,
    integer, 1 to 1000)."""

    def __init__(self, given):
        self.f_n = positive("f_n", given.pop("f_n", paper.F_N))
        self.order = integer("order", given.pop("order", 5), 5, 12)
        self.filtered = bool(given.pop("filtered", True))
        self.substeps = integer("substeps", given.pop("substeps", 4), 1, 1000)


#: the groups of keyword parameters of ReferenceGenerator, in the order they are checked
PARAMETER_GROUPS = (StepParameters, YawParameters, LemniscateParameters, CircleParameters,
                    WaypointParameters, TableParameters, FilterParameters, GovernorParameters)


class ReferenceGenerator:
    """Desired position and yaw with their derivatives, see the module docstring.

    Parameters: ``kind`` (one of :data:`KINDS`), ``p0`` (m) and ``psi0`` (rad) the
    initial point and yaw, ``t_start`` (s) when a curve, a yaw ramp or the waypoints
    start; the others by keyword, in the groups of :data:`PARAMETER_GROUPS`: ``p1`` and
    ``t_step`` for a step (:class:`StepParameters`); ``psi1`` and ``yaw_rate`` for the yaw
    kinds (:class:`YawParameters`); ``laps`` and ``lemniscate_yaw`` for the lemniscate
    (:class:`LemniscateParameters`); ``centre``, ``radius``, ``omega``, ``climb_rate``,
    ``turns``, ``phase0`` and ``yaw_mode`` for a circle or helix
    (:class:`CircleParameters`); ``waypoints``, ``waypoint_times`` and ``speed``
    (:class:`WaypointParameters`); ``table_file`` (:class:`TableParameters`); ``governor``
    with ``m``, ``T_max``, ``g``, ``k_margin`` and ``governor_ramp``
    (:class:`GovernorParameters`); ``f_n``, ``order``, ``filtered`` and ``substeps`` of the
    filter (:class:`FilterParameters`). Every number is checked whether the kind uses it
    or not; the strings are read only by the kinds that use them.

    :meth:`output` returns the 18 values named in :data:`OUTPUT_NAMES`. With the
    governor, :attr:`time_scale` is its ``s_max``; :attr:`warnings` lists what a user
    should know about the reference (a slowed curve, an ungoverned jump onto it).
    """
    t: float
    order: int
    substeps: int
    filtered: bool
    f_n: float
    w_n: float
    _y: list[list[float]]
    _funs: tuple[_Regime, ...]
    _breaks: tuple[float, ...]
    _a: tuple[float, ...]
    _maps: dict[float, StepMap]

    def __init__(self, kind="lemniscate", p0=paper.P0_LEMNISCATE, psi0=0.0, t_start=12.0,
                 **parameters):
        one_of("kind", kind, KINDS)
        self.kind = kind
        self.p0 = vector("p0", p0)
        self.psi0 = finite("psi0", psi0)
        self.t_start = finite("t_start", t_start)
        given = parameters
        self.step_parameters = StepParameters(given)
        self.yaw_parameters = YawParameters(given)
        self.lemniscate_parameters = LemniscateParameters(given)
        self.circle_parameters = CircleParameters(given)
        self.waypoint_parameters = WaypointParameters(given)
        self.table_parameters = TableParameters(given)
        filt = FilterParameters(given)
        self.governor_parameters = GovernorParameters(given)
        if given:
            raise TypeError(f"ReferenceGenerator() got an unexpected keyword argument "
                            f"{next(iter(given))!r}")
        self.f_n, self.order, self.filtered, self.substeps = filt.f_n, filt.order, filt.filtered, filt.substeps
        self.w_n = 2.0 * math.pi * self.f_n
        self.governor = self.governor_parameters.governor
        self.time_scale = 1.0
        self.warnings = []
        if self.governor and kind not in GOVERNED_KINDS:
            raise ParameterError("governor", f"retimes the smooth curves {GOVERNED_KINDS}, not "
                                             f"kind {kind!r}")

        segs = self._kind_segments(kind, _Constant(self.p0, self.psi0))
        self._funs = tuple(f for _, f in segs)
        self._breaks = tuple(a for a, _ in segs[1:])
        self._segments = [(a, b, f) for (a, f), b in zip(segs, self._breaks + (math.inf,))]

        n = self.order
        wn = self.w_n
        # y^(n) = -sum_{k=0}^{n-1} a_k y^(k) + a_0 r, a_k = C(n, k) w_n^(n-k)
        self._a = tuple(float(math.comb(n, k) * wn ** (n - k)) for k in range(n))
        self._maps = {}
        self.reset(0.0)

    # ----------------------------------------------------------- kinds
    def _kind_segments(self, kind, start):
        """The raw reference of ``kind`` as (time it starts, regime), the first from -inf
        (``start``: p0, psi0 held)."""
        if kind == "hover":
            return [(-math.inf, start)]
        if kind in ("step", "yaw_step"):
            sp = self.step_parameters
            target = (_Constant(sp.p1, self.psi0) if kind == "step"
                      else _Constant(self.p0, self.yaw_parameters.psi1))
            return [(-math.inf, start), (sp.t_step, target)]
        if kind == "yaw_ramp":
            return [(-math.inf, start)] + self._yaw_ramp()
        if kind == "waypoints":
            return [(-math.inf, start)] + self._waypoints()
        if kind == "table":
            return [(-math.inf, start)] + self._table()
        return [(-math.inf, start)] + self._curve(kind)

    def _yaw_ramp(self):
        yp, t0 = self.yaw_parameters, self.t_start
        duration = abs(yp.psi1 - self.psi0) / yp.yaw_rate
        return [(a, f) for a, _, f in _legs(t0, self.p0, self.psi0, [t0 + duration], [self.p0],
                                            [yp.psi1])]

    def _waypoints(self):
        wp, t0 = self.waypoint_parameters, self.t_start
        pts = parse_waypoints(wp.waypoints)
        yaws = [p[3] for p in pts] if len(pts[0]) == 4 else [self.psi0] * len(pts)
        pts = [p[:3] for p in pts]
        if str(wp.waypoint_times).strip():
            times = _numbers("waypoint_times", str(wp.waypoint_times).replace(";", " "), "times")
            if len(times) != len(pts):
                raise ParameterError("waypoint_times", f"has {len(times)} times for "
                                                       f"{len(pts)} waypoints")
            prev = t0
            for i, t in enumerate(times):
                if not t > prev:
                    raise ParameterError("waypoint_times", f"time {i + 1} ({t:g} s) is not after "
                                         + (f"time {i} ({prev:g} s)" if i else f"t_start ({t0:g} s)"))
                prev = t
        else:
            yaw_rate = self.yaw_parameters.yaw_rate
            times, t, a, ya = [], t0, self.p0, self.psi0
            for p, y in zip(pts, yaws):
                t += max(math.dist(a, p) / wp.speed, abs(y - ya) / yaw_rate)
                times.append(t)
                a, ya = p, y
        return [(a, f) for a, _, f in _legs(t0, self.p0, self.psi0, times, pts, yaws)]

    def _table(self):
        table_file = self.table_parameters.table_file
        times, pts, yaws = load_table(table_file)
        self.table_file = str(table_file)
        yaws = yaws if yaws is not None else [self.psi0] * len(pts)
        return [(a, f) for a, _, f in _legs(times[0], pts[0], yaws[0], times[1:], pts[1:], yaws[1:])]

    def _curve(self, kind):
        """A lemniscate, circle or helix from t_start (retimed by the governor when it is
        on), then its final point held."""
        t0 = self.t_start
        if kind == "lemniscate":
            lp = self.lemniscate_parameters
            sigma_end = lp.laps * LAP_TIME
            curve = _Lemniscate(0.0 if self.governor else t0,
                                self.psi0 if lp.lemniscate_yaw == "fixed" else None)
            what = "the lemniscate"
        else:
            curve, sigma_end = self._circle(kind, t0)
            what = f"the {kind}"
        if self.governor:
            law = self._govern(curve, sigma_end, what)
            curve = _Governed(curve, t0, law)
            self.t_end = t0 + law.duration
        else:
            self.t_end = t0 + sigma_end
        v = curve(self.t_end)
        final = _Constant(v[:3], v[3])
        segs = []
        if self.t_end > t0:
            segs.append((t0, curve))
        segs.append((self.t_end, final))
        return segs

    def _circle(self, kind, t0):
        cp = self.circle_parameters
        if kind == "circle" and cp.climb_rate != 0.0:
            raise ParameterError("climb_rate", f"a circle does not climb, got {cp.climb_rate} m/s "
                                               "(kind 'helix' does)")
        w, ph = cp.omega, cp.phase0
        heading = None
        if cp.yaw_mode == "heading":
            off = math.copysign(0.5 * math.pi, w)
            heading = off + 2.0 * math.pi * round((self.psi0 - (ph + off)) / (2.0 * math.pi))
        t_curve = 0.0 if self.governor else t0
        return (_Circle(t_curve, cp.centre, cp.radius, w, cp.climb_rate, ph, self.psi0, heading),
                cp.turns * 2.0 * math.pi / abs(w))

    def _govern(self, curve, sigma_end, what):
        """The time law of the governor (module docstring) for ``curve`` (path time 0 ..
        ``sigma_end``)."""
        gp = self.governor_parameters
        m, T_max, g, k_margin, ramp = gp.m, gp.T_max, gp.g, gp.k_margin, gp.governor_ramp
        A = T_max / m - k_margin                     # largest ||g e3 - p_d''|| allowed
        if not A > g:
            raise ParameterError("k_margin", f"leaves T_max/m - k_margin = {A:.6g} m/s2, not above "
                                             f"g = {g:g}: the vehicle could not even hover")
        self.accel_bound = A
        if sigma_end <= 0.0:
            return TimeLaw(1.0, ramp, 0.0)

        def largest_rate2(a):       # the largest u = s^2 with ||g e3 - u a|| <= A
            aa = a[0] * a[0] + a[1] * a[1] + a[2] * a[2]
            if aa == 0.0:
                return math.inf
            ga = g * a[2]
            return (ga + math.sqrt(ga * ga + aa * (A * A - g * g))) / aa

        def worst(law, times):      # the largest ||g e3 - r''|| / A over the sample times
            gov = _Governed(curve, 0.0, law)
            out = 0.0
            for t in times:
                d = gov.derivatives(t)
                out = max(out, math.sqrt(d[6] ** 2 + d[7] ** 2 + (g - d[8]) ** 2) / A)
            return out

        N = GOVERNOR_SAMPLES
        peak = 0.0
        u = math.inf
        for i in range(N + 1):
            d = curve.derivatives(sigma_end * i / N)
            u = min(u, largest_rate2(d[6:9]))
            peak = max(peak, math.sqrt(d[6] ** 2 + d[7] ** 2 + (g - d[8]) ** 2))
        s = min(1.0, math.sqrt(u))
        for _ in range(400):        # the ramps add c' s': slow down until they fit too
            law = TimeLaw(s, ramp, sigma_end)
            T = law.ramp
            times = [T * k / 200 for k in range(201)] + \
                [law.duration - T * k / 200 for k in range(201)]
            if worst(law, times) <= 1.0:
                break
            s *= 0.99
        else:
            raise ParameterError("governor_ramp", f"no time law keeps {what} within "
                                                  f"T_max/m - k_margin = {A:.6g} m/s2")
        self.time_scale = s
        if s < 1.0:
            self.warnings.append(
                f"governor: {what} at its own speed asks for ||g e3 - p_d''|| up to {peak:.4g} m/s2, "
                f"more than T_max/m - k_margin = {A:.4g} m/s2; it is flown at {s:.4g} of its speed "
                f"(accelerations scaled by {s * s:.4g}), from t_start = {self.t_start:g} s to "
                f"{self.t_start + law.duration:.6g} s")
        gap = math.dist(self.p0, curve(0.0)[:3])
        if gap > 1e-9:
            self.warnings.append(
                f"governor: p0 is {gap:.4g} m from the start of {what}; the filtered jump onto it "
                "is not governed (start p0 on the curve)")
        return law

    # ----------------------------------------------------------- raw reference
    def _regime(self, t: float) -> _Regime:
        """The raw regime (callable) valid at ``t``, right-continuous."""
        return self._funs[bisect_right(self._breaks, t)]

    def raw(self, t: float) -> tuple[float, ...]:
        """The unfiltered reference at ``t`` with its analytic derivatives: 18 floats
        in the order of :data:`OUTPUT_NAMES` (right-continuous at switching times)."""
        return self._regime(t).derivatives(t)


    # ----------------------------------------------------------------- filter
    def _rk4(self, x: list[float], samples: list[float], hs: float) -> list[float]:
        """Reference RK4 recursion for the filter: state ``x`` (n floats), input
        ``samples`` at the substep nodes (2 per substep + 1), substep ``hs``."""
        n = self.order
        a = self._a

        def f(y: list[float], r: float) -> list[float]:
            acc = 0.0                  # sum_k a_k y_k, summed in order from 0
            for k in range(n):
                acc += a[k] * y[k]
            return list(y[1:]) + [a[0] * r - acc]

        x = list(x)
        for i in range(0, len(samples) - 1, 2):
            r0, rm, r1 = samples[i], samples[i + 1], samples[i + 2]
            k1 = f(x, r0)
            k2 = f([xi + 0.5 * hs * ki for xi, ki in zip(x, k1)], rm)
            k3 = f([xi + 0.5 * hs * ki for xi, ki in zip(x, k2)], rm)
            k4 = f([xi + hs * ki for xi, ki in zip(x, k3)], r1)
            x = [xi + hs / 6.0 * (p + 2.0 * q + 2.0 * r + s)
                 for xi, p, q, r, s in zip(x, k1, k2, k3, k4)]
        return x

    def _map(self, h: float) -> StepMap:
        """Rows of the RK4 update over a step of length ``h``, ``x(t + h) = Phi x(t) +
        Gamma r_samples``, built by superposition from :meth:`_rk4`. A constant input
        equal to ``y`` with zero derivatives is an exact equilibrium of every RK4
        stage, so ``Phi_i0 = delta_i0 - sum_j Gamma_ij`` and the update is applied as
        ``x_i(t + h) = delta_i0 y + sum_{k>=1} Phi_ik y^(k) + sum_j Gamma_ij (r_j - y)``:
        a filter at rest on a constant input then stays exactly at rest. Returns the
        rows ``(Phi_i1.., Gamma_i..)`` and the sample offsets from ``t``."""
        m = self._maps.get(h)
        if m is not None:
            return m
        n = self.order
        ns = max(self.substeps, math.ceil(h * self.w_n))
        hs = h / ns
        nodes = 2 * ns + 1
        zero_r = [0.0] * nodes
        cols: list[list[float]] = []
        for j in range(1, n):
            e = [0.0] * n
            e[j] = 1.0
            cols.append(self._rk4(e, zero_r, hs))
        for j in range(nodes):
            r = [0.0] * nodes
            r[j] = 1.0
            cols.append(self._rk4([0.0] * n, r, hs))
        rows = tuple(tuple(col[i] for col in cols) for i in range(n))
        offsets = tuple(0.5 * hs * j for j in range(nodes))
        offsets = offsets[:-1] + (h,)
        m = (rows, offsets)
        if len(self._maps) < 16:
            self._maps[h] = m
        return m

    def _advance(self, t: float, h: float) -> None:
        rows, offsets = self._map(h)
        fun = self._regime(t + 0.5 * h)
        X, Y, Z, P = self._y
        x0, y0, z0, p0 = X[0], Y[0], Z[0], P[0]
        # r_j - y for the four axes at the sample nodes
        dx: list[float] = []
        dy: list[float] = []
        dz: list[float] = []
        dp: list[float] = []
        for dt in offsets:
            rx, ry, rz, rp = fun.value(t + dt)
            dx.append(rx - x0)
            dy.append(ry - y0)
            dz.append(rz - z0)
            dp.append(rp - p0)
        n = self.order
        m = len(offsets)
        nx: list[float] = []
        ny: list[float] = []
        nz: list[float] = []
        np_: list[float] = []
        for row in rows:
            # x_i = sum_k Phi_ik y^(k) (k >= 1) + sum_j Gamma_ij (r_j - y), summed in this
            # order from 0 for each axis
            ax = ay = az = ap = 0.0
            for k in range(1, n):
                c = row[k - 1]
                ax += c * X[k]
                ay += c * Y[k]
                az += c * Z[k]
                ap += c * P[k]
            for j in range(m):
                c = row[n - 1 + j]
                ax += c * dx[j]
                ay += c * dy[j]
                az += c * dz[j]
                ap += c * dp[j]
            nx.append(ax)
            ny.append(ay)
            nz.append(az)
            np_.append(ap)
        nx[0] += x0
        ny[0] += y0
        nz[0] += z0
        np_[0] += p0
        self._y = [nx, ny, nz, np_]

    # -------------------------------------------------------------------- API
    def reset(self, t0=0.0):
        """Set the time to ``t0`` with the filter at rest at the initial point ``p0``,
        ``psi0``: the reference starts where the raw reference starts before anything
        moves, so a step or a curve that begins at or before ``t0`` still goes through
        the filter from ``p0`` (it is not skipped by starting the filter on the target)."""
        t0 = finite("t0", t0)
        self.t = t0
        n = self.order
        start = (*self.p0, self.psi0)
        self._y = [[start[axis]] + [0.0] * (n - 1) for axis in range(4)]

    def step(self, t: float, h: float) -> None:
        """Advance from ``t`` to ``t + h`` (the filter state is taken to be at ``t``)."""
        if not 0.0 <= h < math.inf:
            raise ValueError(f"step size h must be finite and >= 0, got {h}")
        if self.filtered and h * self.w_n > MAX_SUBSTEPS:
            raise ValueError(f"step size h = {h} s is too long for the {self.f_n} Hz filter "
                             f"(at most {MAX_SUBSTEPS / self.w_n:.4g} s per step)")
        if self.filtered and h > 0.0:
            t1 = t + h
            eps = 1e-9 * h
            a = t
            breaks = self._breaks
            for tb in breaks[bisect_right(breaks, t + eps):bisect_left(breaks, t1 - eps)]:
                if a + eps < tb < t1 - eps:
                    self._advance(a, tb - a)
                    a = tb
            self._advance(a, t1 - a)
        self.t = t + h

    @property
    def sample(self) -> "ReferenceSample":
        """The outputs at the current time by name (p_d ... s_d, psi_d and two derivatives)."""
        o = self.output()
        return ReferenceSample(o[0:3], o[3:6], o[6:9], o[9:12], o[12:15], o[15], o[16], o[17])

    def output(self) -> tuple[float, ...]:
        """The 18 values of :data:`OUTPUT_NAMES` at the current time."""
        if not self.filtered:
            return self.raw(self.t)
        X, Y, Z, P = self._y
        return (X[0], Y[0], Z[0], X[1], Y[1], Z[1], X[2], Y[2], Z[2],
                X[3], Y[3], Z[3], X[4], Y[4], Z[4], P[0], P[1], P[2])

    def state(self):
        """``[t, x filter state (order), y ..., z ..., yaw ...]`` as a flat list."""
        return [self.t, *self._y[0], *self._y[1], *self._y[2], *self._y[3]]

    def set_state(self, s):
        """Restore a list from :meth:`state` exactly."""
        n = self.order
        s = [float(x) for x in s]
        if len(s) != 1 + 4 * n:
            raise ValueError(f"state must have {1 + 4 * n} entries, got {len(s)}")
        self.t = s[0]
        self._y = [s[1 + k * n:1 + (k + 1) * n] for k in range(4)]
