"""A time-varying disturbance for the plant's inertial acceleration bias input ``b``.

The plant (:mod:`quadfmu.plant.dynamics`, eq. (2)) takes an inertial acceleration bias
``b`` (m/s^2, NED, held over each step). This model makes ``b(t)`` from three parts,
which add up::

    b(t) = b_steps(t) + k_drag * (u_mean + u_gust(t))          (per inertial axis)

* constant and steps: ``b_steps(t) = b0`` before the first of ``step_times`` and
  ``step_values[i]`` from ``step_times[i]`` on (piecewise constant; no steps: the
  constant ``b0``). A step time counts as reached when the model's time is within
  1e-9 s of it, so steps fall on the sample grid they were meant for;
* wind: a mean wind ``u_mean`` (m/s, inertial NED, constant) and gusts ``u_gust`` (m/s),
  turned into an acceleration by the linear drag per unit mass ``k_drag`` (1/s, per
  inertial axis): with linear aerodynamic drag ``-D (v - u)`` the wind's share is
  ``+D u``. (This takes the drag as the same in every horizontal direction and the
  vehicle as nearly level; the plant's own drag option acts on its velocity, so use the
  same coefficients in both to model drag and wind together.)

Gusts (Dryden, first-order form). The longitudinal Dryden spectrum of MIL-F-8785C
(Military Specification, Flying Qualities of Piloted Airplanes, 1980; also MIL-HDBK-1797
and, for the formulas as implemented in a common tool, the MathWorks Aerospace Blockset's
"Dryden Wind Turbulence Model" pages) for a vehicle moving at speed ``V`` through a frozen turbulence field
of intensity ``sigma`` and length scale ``L`` is::

    Phi(omega) = sigma^2 (2 L / (pi V)) / (1 + (L omega / V)^2),

the output of the shaping filter ``H(s) = sigma sqrt(2 L / (pi V)) / (1 + (L/V) s)``
driven by unit white noise: a first-order Gauss-Markov process with variance
``sigma^2`` and autocorrelation ``sigma^2 exp(-V |tau| / L)``, i.e. correlation time
``L / V``. Here that first-order form is used on each inertial axis with its own
``sigma_i`` and ``L_i`` (the specification gives the lateral and vertical components a
second-order filter; using the first-order form for them too is a simplification). It
is discretised exactly, with no integration error::

    u_(k+1) = a u_k + sigma sqrt(1 - a^2) n_k,   a = exp(-V h / L),   n_k ~ N(0, 1),

and started from its stationary distribution, ``u_0 = sigma n``. ``V`` is the airspeed:
the argument of :meth:`Wind.step` when given (wire the vehicle's airspeed there), else
the parameter ``airspeed``, else the mean wind speed ``|u_mean|``.
:func:`low_altitude_dryden` gives the specification's intensities and length scales
near the ground.

Random numbers: three normal variates per step from ``random.Random(seed)``, drawn
whether or not the gusts are on; the generator's state (with the normal variate
``random.gauss`` keeps in hand) is part of :meth:`Wind.state`.

Default values (:data:`DEFAULTS`; the experiment was flown indoors, so no wind):

=================  ================  ==========================================================
parameter          default           source
=================  ================  ==========================================================
``b0``             (0, 0, 0) m/s^2   indoor flight (Section 6): no steady disturbance
``sigma_gust``     (0, 0, 0) m/s     indoor flight: no turbulence
``L_gust``         (23.1, 23.1,      MIL-F-8785C low-altitude scales at its lowest altitude,
                   3.05) m           10 ft: ``L_u = L_v = h / (0.177 + 0.000823 h)^1.2``,
                                     ``L_w = h`` (h in ft); see :func:`low_altitude_dryden`
``u_mean``         (0, 0, 0) m/s     indoor flight
``airspeed``       0 m/s             0: use ``|u_mean|`` (or the argument of ``step``)
``k_drag``         (0.3, 0.3, 0.1)   assumption: the order of the linear (rotor) drag
                   1/s               coefficients per unit mass identified for small
                                     quadrotors; none was found for the AR.Drone
``seed``           0
=================  ================  ==========================================================

Plain Python floats and tuples only (this module runs inside an FMU: no numpy).
"""
from __future__ import annotations

import math
import random

from .sensors import RNG_STATE_LEN, rng_state, seed_value, set_rng_state
from .validation import ParameterError, finite, nonnegative, positive, vector

FT = 0.3048          # m per foot
KNOT = 0.514444      # m/s per knot
#: Tolerance on reaching a step time, s.
STEP_TIME_TOL = 1e-9


def low_altitude_dryden(altitude: float, w20: float):
    """MIL-F-8785C low-altitude turbulence (altitude below 1000 ft) for an altitude (m)
    above the ground and the wind speed ``w20`` (m/s) at 20 ft: returns
    ``((sigma_u, sigma_v, sigma_w), (L_u, L_v, L_w))`` in m/s and m, with::

        L_w = h,  L_u = L_v = h / (0.177 + 0.000823 h)^1.2,           (h in ft)
        sigma_w = 0.1 w20,  sigma_u = sigma_v = sigma_w / (0.177 + 0.000823 h)^0.4.

    The altitude is clamped to [10, 1000] ft (below 10 ft the 10 ft values are used:
    this model's choice for a vehicle flying a metre above the floor). The
    specification's light, moderate and severe turbulence take ``w20`` = 15, 30 and 45
    knots (``KNOT`` m/s each)."""
    finite("altitude", altitude)
    nonnegative("w20", w20)
    h = min(max(altitude / FT, 10.0), 1000.0)
    c = 0.177 + 0.000823 * h
    L_uv = h / c ** 1.2 * FT
    sigma_w = 0.1 * w20
    sigma_uv = sigma_w / c ** 0.4
    return (sigma_uv, sigma_uv, sigma_w), (L_uv, L_uv, h * FT)


#: Default parameters (see the module docstring for where each value comes from).
DEFAULTS = {
    "b0": (0.0, 0.0, 0.0),                             # m/s^2, inertial
    "sigma_gust": (0.0, 0.0, 0.0),                     # m/s
    "L_gust": low_altitude_dryden(10 * FT, 0.0)[1],    # m
    "u_mean": (0.0, 0.0, 0.0),                         # m/s, inertial
    "airspeed": 0.0,                                   # m/s
    "k_drag": (0.3, 0.3, 0.1),                         # 1/s
    "seed": 0,
}


def parse_steps(text: str, name: str = "steps"):
    """``"t bx by bz; t bx by bz; ..."`` (numbers separated by spaces or commas) ->
    ``(times, values)``."""
    times, values = [], []
    for k, part in enumerate(p for p in text.split(";") if p.strip()):
        nums = part.replace(",", " ").split()
        if len(nums) != 4:
            raise ParameterError(name, f"step {k + 1} must be 't bx by bz', got {part.strip()!r}")
        x = [finite(name, v) for v in nums]
        times.append(x[0])
        values.append(tuple(x[1:]))
    return times, values


class Wind:
    """Constant and step biases and Dryden gusts for the plant's input ``b``.

    Parameters (defaults in :data:`DEFAULTS`): ``b0`` (m/s^2, inertial), ``step_times``
    (s, strictly increasing) and ``step_values`` (one 3-vector, m/s^2, per time),
    ``u_mean`` (m/s, inertial), ``sigma_gust`` (m/s, per axis, >= 0), ``L_gust`` (m, per
    axis, > 0), ``airspeed`` (m/s, >= 0), ``k_drag`` (1/s, per axis, >= 0), ``seed``
    (integer >= 0) and the start time ``t0`` (s). Gusts need a speed to set their
    correlation time: ``airspeed > 0`` or a mean wind, unless every :meth:`step` passes
    one. Invalid values raise :class:`ParameterError`.

    Attributes ``t`` (s), ``u`` (the wind, m/s, inertial: mean plus gust) and ``b``
    (m/s^2, inertial) are the values at the present time.
    """

    def __init__(self, b0=DEFAULTS["b0"], step_times=(), step_values=(),
                 u_mean=DEFAULTS["u_mean"], sigma_gust=DEFAULTS["sigma_gust"],
                 L_gust=DEFAULTS["L_gust"], airspeed=DEFAULTS["airspeed"],
                 k_drag=DEFAULTS["k_drag"], seed=DEFAULTS["seed"], t0=0.0):
        self.b0 = vector("b0", b0)
        self.step_times = tuple(finite("step_times", t) for t in step_times)
        if any(b <= a for a, b in zip(self.step_times, self.step_times[1:])):
            raise ParameterError("step_times", f"must be strictly increasing, got {self.step_times}")
        values = list(step_values)
        if len(values) != len(self.step_times):
            raise ParameterError("step_values", f"needs one value per step time "
                                                f"({len(self.step_times)}), got {len(values)}")
        self.step_values = tuple(vector("step_values", v) for v in values)
        self.u_mean = vector("u_mean", u_mean)
        self.sigma_gust = tuple(nonnegative("sigma_gust", x) for x in vector("sigma_gust", sigma_gust))
        self.L_gust = tuple(positive("L_gust", x) for x in vector("L_gust", L_gust))
        self.airspeed = nonnegative("airspeed", airspeed)
        self.k_drag = tuple(nonnegative("k_drag", x) for x in vector("k_drag", k_drag))
        self.seed = seed_value("seed", seed)
        self.t0 = finite("t0", t0)
        self._V = self.airspeed if self.airspeed > 0.0 else math.sqrt(sum(x * x for x in self.u_mean))
        if any(self.sigma_gust) and self._V == 0.0:
            raise ParameterError("airspeed", "gusts need a speed for their correlation time L/V: "
                                             "airspeed > 0 or a mean wind u_mean")
        self._rng = random.Random(self.seed)
        self.reset()

    # ------------------------------------------------------------------ state
    def reset(self):
        """Back to ``t0`` with a fresh generator and a stationary gust draw."""
        self._rng.seed(self.seed)
        self.t = self.t0
        n = self._draw()
        s = self.sigma_gust
        self.gust = (s[0] * n[0], s[1] * n[1], s[2] * n[2])
        self._publish()

    def _draw(self):
        g = self._rng.gauss
        return g(0.0, 1.0), g(0.0, 1.0), g(0.0, 1.0)

    def state(self) -> list:
        """``[t, gust (3), rng (628)]``: 632 floats."""
        return [self.t, *self.gust, *rng_state(self._rng)]

    def set_state(self, s):
        """Restore a list from :meth:`state` exactly."""
        s = [float(x) for x in s]
        if len(s) != 4 + RNG_STATE_LEN:
            raise ValueError(f"state must have {4 + RNG_STATE_LEN} entries, got {len(s)}")
        self.t = s[0]
        self.gust = (s[1], s[2], s[3])
        set_rng_state(self._rng, s, 4)
        self._publish()

    # -------------------------------------------------------------- equations
    def steps_at(self, t: float):
        """``b_steps(t)``: ``b0`` before the first step time, then the last step's value."""
        value = self.b0
        for ti, vi in zip(self.step_times, self.step_values):
            if t < ti - STEP_TIME_TOL:
                break
            value = vi
        return value

    def _publish(self):
        m, g, k = self.u_mean, self.gust, self.k_drag
        self.u = (m[0] + g[0], m[1] + g[1], m[2] + g[2])
        bs = self.steps_at(self.t)
        self.b = (bs[0] + k[0] * self.u[0], bs[1] + k[1] * self.u[1], bs[2] + k[2] * self.u[2])

    def step(self, h: float, V=None):
        """Advance from ``t`` to ``t + h`` (s): the gusts by one exact transition at the
        airspeed ``V`` (m/s; default as in the module docstring). Returns ``b`` at ``t + h``."""
        if not 0.0 <= h < math.inf:
            raise ValueError(f"step size h must be finite and >= 0, got {h}")
        if V is None:
            V = self._V
        elif not 0.0 <= V < math.inf:
            raise ValueError(f"airspeed V must be finite and >= 0, got {V}")
        n = self._draw()
        s, L, g = self.sigma_gust, self.L_gust, self.gust
        new = []
        for i in range(3):
            if s[i] == 0.0:
                new.append(0.0)
                continue
            a = math.exp(-V * h / L[i])
            new.append(a * g[i] + s[i] * math.sqrt(-math.expm1(-2.0 * V * h / L[i])) * n[i])
        self.gust = tuple(new)
        self.t += h
        self._publish()
        return self.b
