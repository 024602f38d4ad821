"""Four rotors between the controllers and the plant: mixer, motor lag, limits, PWM steps.

The controllers ask for a total thrust ``T`` (N, along ``-e3`` of the body) and body
torques ``tau`` (N m); a quadrotor can only set four rotor thrusts ``f_i``. This model
maps the command to rotor thrusts through the inverse of the mixer, applies what the
rotors do to them (per-rotor thrust limits, optional PWM quantisation, a first-order
motor lag) and maps the realised rotor thrusts back to the ``T, tau`` that the plant
of eqs. (2) and (5) receives.

Frames and signs (the paper's conventions, docs/ERRATA.md). The body frame is NED-like:
``x`` forward, ``y`` right, ``z`` down; each rotor's thrust acts along ``-e3``. A rotor at
``r_i = (x_i, y_i, 0)`` with thrust ``f_i >= 0`` applies the force ``-f_i e3`` and the
moment ``r_i x (-f_i e3) = (-y_i f_i, x_i f_i, 0)``. It spins about ``s_i e3``
(``s_i = +1``: clockwise seen from above, since ``e3`` points down) and its aerodynamic
drag torque reacts on the body as ``-s_i kappa f_i e3``, with ``kappa`` the rotor's
torque-to-thrust ratio (m). Hence the mixer ``M``::

    T     =  sum_i f_i
    tau_x = -sum_i y_i f_i          (roll: right rotors up -> right side rises, tau_x < 0)
    tau_y =  sum_i x_i f_i          (pitch: front rotors up -> nose up, tau_y > 0)
    tau_z = -kappa sum_i s_i f_i    (yaw: the body turns against its rotors)

and the rotor commands are ``f_cmd = M^-1 (T, tau)``. ``l`` is the arm length, the
distance from the centre of mass to each rotor axis.

* ``config="x"`` (the AR.Drone flies this way, its camera between the two front rotors):
  rotor 1 front-left ``(+l/sqrt2, -l/sqrt2)``, 2 front-right ``(+, +)``, 3 rear-right
  ``(-, +)``, 4 rear-left ``(-, -)``; 1 and 3 spin clockwise seen from above
  (``s = +1``), 2 and 4 anticlockwise (``s = -1``)::

      T = f1 + f2 + f3 + f4,            tau_x = (l/sqrt2) (f1 - f2 - f3 + f4),
      tau_y = (l/sqrt2) (f1 + f2 - f3 - f4),   tau_z = kappa (-f1 + f2 - f3 + f4).

* ``config="plus"``: rotor 1 front ``(l, 0)``, 2 right ``(0, l)``, 3 rear ``(-l, 0)``,
  4 left ``(0, -l)``; 1 and 3 clockwise seen from above, 2 and 4 anticlockwise::

      T = f1 + f2 + f3 + f4,   tau_x = l (f4 - f2),   tau_y = l (f1 - f3),
      tau_z = kappa (-f1 + f2 - f3 + f4).

  (The numbering and which diagonal pair turns clockwise are this model's choice; the
  AR.Drone's own motor order and spins were not checked. Swapping the spins only flips
  the sign of the ``tau_z`` row, not ``T``, ``tau_x`` or ``tau_y``.)

What each rotor does with its command, in this order, per sample:

1. limits: ``f_cmd`` is clipped to ``[f_min, f_max]`` (``f_max = 0``: no upper limit).
   Each rotor is clipped on its own, without priorities (the realised torques then
   differ from the command; a sample with any clipped rotor is counted in
   :attr:`RotorSet.clipped`);
2. PWM quantisation (``pwm_levels = N >= 2``; 0: off): the command is rounded to one of
   ``N`` levels between the limits. ``pwm_law="linear"``: levels evenly spaced in
   thrust, ``f_min + k (f_max - f_min)/(N - 1)``; ``"quadratic"``: evenly spaced in
   duty cycle ``d = k/(N - 1)`` with a thrust ``f_min + (f_max - f_min) d^2`` (thrust
   grows with the square of the rotor speed, and the speed roughly in proportion to
   the duty cycle); the rounding is to the nearest duty-cycle step;
3. first-order motor lag, time constant ``t_motor`` (s): ``t_motor f_dot = c - f`` with
   the command ``c`` held over the step. Discretised exactly, not by Euler::

       f(t + h) = c + (f(t) - c) e^(-h / t_motor),
       mean of f over [t, t + h) = c + (f(t) - c) (1 - e^(-h/t_motor)) / (h/t_motor).

   The output over a step is the mean: the plant holds its input over the step, and
   the mean gives it the exact impulse of the lagging rotor. ``t_motor = 0`` is no lag.

Out: the realised ``T`` and ``tau = M f_mean`` for the plant and the four rotor thrusts
``f_mean``. With ``t_motor = 0``, ``pwm_levels = 0`` and limits that the commands never
reach, the model is the identity ``T, tau -> T, tau`` up to rounding (``M M^-1 = I``).

API (like the plant's, with the controllers' compute/advance split):
:meth:`RotorSet.compute` gives the outputs for a command held over the next ``h``
seconds without changing the state; :meth:`RotorSet.advance` commits that sample;
:meth:`RotorSet.step` does both. :meth:`RotorSet.state` / :meth:`RotorSet.set_state`
restore a run bit-identically.

Default values (:data:`DEFAULTS`; the source of each figure):

=================  ===========  ===============================================================
parameter          default      source
=================  ===========  ===============================================================
``config``         ``"x"``      the AR.Drone 2.0 flies X-wise (camera between the front rotors)
``arm``            0.18 m       estimate: the AR.Drone 2.0 is about 0.45 m across its hull with
                                rotors about 0.2 m in diameter, so adjacent rotor axes are about
                                0.25 m apart (``0.25 / sqrt2``); not a manufacturer figure
``kappa``          0.013 m      assumption: ``kappa = C_Q D / C_T = C_P D / (2 pi C_T)`` with the
                                static coefficients of a typical small propeller
                                (``C_P / C_T`` about 0.4) and ``D`` about 0.2 m
``t_motor``        0.05 s       assumption: the order of the time constants reported for small
                                brushless rotors (20-100 ms); no AR.Drone figure was found
``f_min``          0 N          rotors cannot pull
``f_max``          1.625 N      the paper's ``T_max = 6.5 N`` (Section 5) shared by four rotors
``pwm_levels``     512          the AR.Drone's motor command (AT*PWM) takes a value 0 to 511
                                per motor (e.g. the pyardrone client checks that range)
``pwm_law``        quadratic    assumption (see 2. above)
``h``              0.01 s       the paper's 100 Hz loop (Sections 5 and 6)
=================  ===========  ===============================================================

Plain Python floats and tuples only (this module runs inside an FMU: no numpy).
"""
from __future__ import annotations

import math

from quadfmu import paper

from .validation import ParameterError, integer, nonnegative, positive, vector, one_of

CONFIGS = ("x", "plus")
PWM_LAWS = ("linear", "quadratic")

#: Default parameters (see the module docstring for where each value comes from).
DEFAULTS = {
    "config": "x",
    "arm": 0.18,         # m
    "kappa": 0.013,      # m, yaw torque / thrust of one rotor
    "t_motor": 0.05,     # s
    "f_min": 0.0,        # N
    "f_max": paper.T_MAX / 4.0,  # N
    "pwm_levels": 512,
    "pwm_law": "quadratic",
    "h": 0.01,           # s
}

#: Keyword arguments that make the rotors the identity T, tau -> T, tau (no lag, no
#: quantisation, no upper limit; f_min = 0 still holds, so only commands with every
#: rotor thrust >= 0 pass unchanged).
IDEAL = {"t_motor": 0.0, "pwm_levels": 0, "f_min": 0.0, "f_max": 0.0}


def rotor_layout(config: str, arm: float):
    """Positions ``(x_i, y_i)`` (m, body frame) and spins ``s_i`` (+1: clockwise seen
    from above) of rotors 1..4 of ``config`` (see the module docstring)."""
    if config == "x":
        d = arm / math.sqrt(2.0)
        pos = ((d, -d), (d, d), (-d, d), (-d, -d))
    elif config == "plus":
        pos = ((arm, 0.0), (0.0, arm), (-arm, 0.0), (0.0, -arm))
    else:
        raise ParameterError("config", f"must be one of {CONFIGS}, got {config!r}")
    return pos, (1.0, -1.0, 1.0, -1.0)


def mixer(config: str, arm: float, kappa: float):
    """The 4x4 mixer ``M`` (rows T, tau_x, tau_y, tau_z; columns rotors 1..4)."""
    pos, spin = rotor_layout(config, arm)
    return ((1.0, 1.0, 1.0, 1.0),
            tuple(-y for _, y in pos),
            tuple(x for x, _ in pos),
            tuple(-kappa * s for s in spin))


def invert4(A):
    """Inverse of a 4x4 matrix by Gauss-Jordan elimination with partial pivoting."""
    n = 4
    a = [list(map(float, r)) + [1.0 if i == j else 0.0 for j in range(n)] for i, r in enumerate(A)]
    for col in range(n):
        piv = max(range(col, n), key=lambda r: abs(a[r][col]))
        if a[piv][col] == 0.0:
            raise ValueError("singular matrix")
        a[col], a[piv] = a[piv], a[col]
        p = a[col][col]
        a[col] = [x / p for x in a[col]]
        for r in range(n):
            if r != col and a[r][col] != 0.0:
                k = a[r][col]
                a[r] = [x - k * y for x, y in zip(a[r], a[col])]
    return tuple(tuple(r[n:]) for r in a)


class RotorSet:
    """Mixer, per-rotor limits, PWM quantisation and first-order lag of four rotors.

    Parameters (defaults in :data:`DEFAULTS`): ``config`` (``"x"`` or ``"plus"``), arm
    length ``arm`` (m, > 0), torque-to-thrust ratio ``kappa`` (m, > 0), motor time
    constant ``t_motor`` (s, >= 0, 0: no lag), rotor thrust limits ``f_min`` (N, >= 0)
    and ``f_max`` (N, >= 0, 0: no upper limit, else > ``f_min``), ``pwm_levels`` (0: no
    quantisation, else an integer >= 2; needs ``f_max > 0``), ``pwm_law``
    (``"linear"`` or ``"quadratic"``), the sample period ``h`` (s, > 0) that
    :meth:`compute` assumes when it is not given one, and the initial rotor thrusts
    ``f0`` (N, four values within the limits; default ``f_min``: motors idle). Invalid values
    raise :class:`ParameterError`.

    Attributes: ``f`` (the rotor thrusts at the present time, the lag state), and after
    :meth:`compute` or :meth:`step` the outputs ``T``, ``tau``, ``f_mean`` (the realised
    values over the step) and ``f_cmd`` (the commands after limits and quantisation);
    ``clipped`` counts the committed samples in which a rotor command was clipped.
    """

    def __init__(self, config=DEFAULTS["config"], arm=DEFAULTS["arm"], kappa=DEFAULTS["kappa"],
                 t_motor=DEFAULTS["t_motor"], f_min=DEFAULTS["f_min"], f_max=DEFAULTS["f_max"],
                 pwm_levels=DEFAULTS["pwm_levels"], pwm_law=DEFAULTS["pwm_law"], h=DEFAULTS["h"],
                 f0=None):
        one_of("config", config, CONFIGS)
        self.config = config
        self.arm = positive("arm", arm)
        self.kappa = positive("kappa", kappa)
        self.t_motor = nonnegative("t_motor", t_motor)
        self.f_min = nonnegative("f_min", f_min)
        self.f_max = nonnegative("f_max", f_max)
        if 0.0 < self.f_max <= self.f_min:
            raise ParameterError("f_max", f"must exceed f_min = {self.f_min} (or be 0: no limit), "
                                          f"got {self.f_max}")
        self.pwm_levels = integer("pwm_levels", pwm_levels, 0)
        if self.pwm_levels == 1:
            raise ParameterError("pwm_levels", "must be 0 (no quantisation) or >= 2, got 1")
        if self.pwm_levels and self.f_max == 0.0:
            raise ParameterError("pwm_levels", "PWM quantisation needs an upper limit f_max > 0")
        one_of("pwm_law", pwm_law, PWM_LAWS)
        self.pwm_law = pwm_law
        self.h = positive("h", h)
        f0 = (self.f_min,) * 4 if f0 is None else vector("f0", f0, 4)
        hi = self.f_max if self.f_max > 0.0 else math.inf
        for x in f0:
            if not self.f_min <= x <= hi:
                raise ParameterError("f0", f"every rotor thrust must lie in [f_min, f_max] = "
                                           f"[{self.f_min}, {self.f_max or 'inf'}], got {x}")
        self._f0 = f0
        self.M = mixer(config, self.arm, self.kappa)
        self.Minv = invert4(self.M)
        self._Mflat = tuple(x for r in self.M for x in r)
        self._Minvflat = tuple(x for r in self.Minv for x in r)
        self._span = self.f_max - self.f_min
        self.reset()

    # ------------------------------------------------------------------ state
    def reset(self):
        """Restore the initial rotor thrusts ``f0`` and zero the clipping count."""
        self.f = self._f0
        self.clipped = 0
        self._next = None             # (f_cmd, clipped?, h) of the last computed sample
        f = self.f
        self.f_cmd = self.f_mean = f
        self.T, self.tau = self.mix(f)

    def state(self):
        """``[f (4), clipped, pending, f_cmd (4), clipped_cmd, h_cmd]``: 12 floats.
        ``pending`` is 1.0 when a computed sample (its commands, whether they were clipped,
        its step size) awaits :meth:`advance`."""
        c, cl, h = self._next or (self.f, False, 0.0)
        return [*self.f, float(self.clipped), 1.0 if self._next else 0.0, *c,
                1.0 if cl else 0.0, h]

    def set_state(self, s):
        """Restore a list from :meth:`state` exactly."""
        s = [float(x) for x in s]
        if len(s) != 12:
            raise ValueError(f"state must have 12 entries, got {len(s)}")
        self.f = (s[0], s[1], s[2], s[3])
        self.clipped = int(s[4])
        self._next = ((s[6], s[7], s[8], s[9]), s[10] != 0.0, s[11]) if s[5] != 0.0 else None

    # -------------------------------------------------------------- equations
    def mix(self, f):
        """``(T, tau) = M f`` for the rotor thrusts ``f``."""
        m = self._Mflat
        f1, f2, f3, f4 = f
        return (m[0] * f1 + m[1] * f2 + m[2] * f3 + m[3] * f4,
                (m[4] * f1 + m[5] * f2 + m[6] * f3 + m[7] * f4,
                 m[8] * f1 + m[9] * f2 + m[10] * f3 + m[11] * f4,
                 m[12] * f1 + m[13] * f2 + m[14] * f3 + m[15] * f4))

    def unmix(self, T, tau):
        """The rotor thrusts ``M^-1 (T, tau)`` that realise ``T, tau`` exactly."""
        a = self._Minvflat
        tx, ty, tz = tau
        return (a[0] * T + a[1] * tx + a[2] * ty + a[3] * tz,
                a[4] * T + a[5] * tx + a[6] * ty + a[7] * tz,
                a[8] * T + a[9] * tx + a[10] * ty + a[11] * tz,
                a[12] * T + a[13] * tx + a[14] * ty + a[15] * tz)

    def quantise(self, f):
        """The PWM level nearest to the rotor thrust ``f`` (already within the limits)."""
        n1 = self.pwm_levels - 1
        u = (f - self.f_min) / self._span
        if self.pwm_law == "quadratic":
            d = math.floor(math.sqrt(u) * n1 + 0.5) / n1
            return self.f_min + self._span * (d * d)
        return self.f_min + self._span * (math.floor(u * n1 + 0.5) / n1)

    def command(self, T, tau):
        """The rotor commands for ``T, tau`` after the limits and the quantisation, and
        whether a limit clipped one of them."""
        if T != T or tau[0] != tau[0] or tau[1] != tau[1] or tau[2] != tau[2]:
            raise ValueError(f"command is NaN: T = {T}, tau = {tuple(tau)}")
        c = self.unmix(T, tau)
        lo, hi = self.f_min, self.f_max
        clipped = False
        if min(c) < lo or (hi > 0.0 and max(c) > hi):
            clipped = True
            c = tuple(lo if x < lo else (hi if 0.0 < hi < x else x) for x in c)
        if self.pwm_levels:
            c = tuple(self.quantise(x) for x in c)
        return c, clipped

    # ------------------------------------------------------------ integration
    def _lag(self, h):
        """``(e, phi)``: over a step ``h`` with the command ``c`` held,
        ``f(t + h) = c + (f(t) - c) e`` and ``mean f = c + (f(t) - c) phi``."""
        if self.t_motor == 0.0:
            return 0.0, 0.0
        if h == 0.0:
            return 1.0, 1.0
        x = h / self.t_motor
        return math.exp(-x), -math.expm1(-x) / x      # e^-x, (1 - e^-x) / x

    def compute(self, T, tau, h=None):
        """Outputs for the command ``T`` (N), ``tau`` (N m, body) held over the next ``h``
        seconds (default: the parameter ``h``), without changing the state. Returns
        ``(T, tau, f_mean)``: the realised thrust and torques (the mean over the step)
        and the four mean rotor thrusts; also sets the attributes ``T``, ``tau``,
        ``f_mean`` and ``f_cmd``."""
        h = self.h if h is None else h
        if not 0.0 <= h < math.inf:
            raise ValueError(f"step size h must be finite and >= 0, got {h}")
        c, clipped = self.command(T, tau)
        if self.t_motor == 0.0:
            f_mean = c
        else:
            phi = self._lag(h)[1]
            f_mean = tuple(ci + (fi - ci) * phi for ci, fi in zip(c, self.f))
        self._next = (c, clipped, h)
        self.f_cmd = c
        self.f_mean = f_mean
        self.T, self.tau = self.mix(f_mean)
        return self.T, self.tau, f_mean

    def advance(self, h=None):
        """Commit the last computed sample: the rotor thrusts move to their values at the
        end of the step, ``t + h`` (``h``: the step the sample was computed for, unless
        given here)."""
        if self._next is None:
            raise RuntimeError("advance() without a computed sample: call compute() first")
        c, clipped, h_c = self._next
        h = h_c if h is None else h
        if self.t_motor == 0.0:
            self.f = c
        else:
            e = self._lag(h)[0]
            self.f = tuple(ci + (fi - ci) * e for ci, fi in zip(c, self.f))
        self.clipped += clipped
        self._next = None

    def step(self, h, T, tau):
        """Hold ``T, tau`` over ``[t, t + h)``: :meth:`compute` then :meth:`advance`.
        Returns ``(T, tau, f_mean)`` realised over the step."""
        out = self.compute(T, tau, h)
        self.advance(h)
        return out
