"""Sensors between the plant and the controllers: motion capture, a gyro, a velocity estimate.

In the paper's experiment (Section 6) the controllers did not see the true state: "a
position tracking system (Qualisys) alongside the onboard IMU of the vehicle" gave
position, velocity, attitude and angular rate at 100 Hz. This model turns the plant's
true state at each sample ``t_k`` (``p`` inertial NED, ``v`` body, ``q`` scalar last,
``w`` body; the conventions of docs/ERRATA.md) into what such a chain delivers:

* motion capture, position and attitude::

      p_m = p + sigma_p n_p,         q_m = q (x) dq(sigma_att n_q)

  with ``n`` independent standard normal 3-vectors per sample, and ``dq(r)`` the unit
  quaternion of the rotation vector ``r`` (angle ``|r|`` about ``r/|r|``), applied on the
  right, i.e. a small rotation of the body frame; ``q_m`` is renormalised, so it stays
  a unit quaternion to rounding. Dropouts (option): with probability ``dropout`` a
  sample is lost and the chain holds the last sample it had (the first sample is never
  lost: there is nothing to hold). Latency: the sample delivered at ``t_k`` is the one
  taken at ``t_(k - latency)`` (whole samples); until ``latency`` samples exist the
  first sample is delivered (held);
* gyro, angular rate: ``w_m = w + b_w + sigma_w n_w`` with a constant bias ``b_w``
  (body frame, rad/s), delayed by ``gyro_latency`` samples in the same way;
* velocity (``velocity="estimate"``), estimated from the delivered motion-capture
  stream the way a real pipeline does it, with no access to the true velocity: the
  finite difference of two successive new positions ``d = (p_m,k - p_m,j) / dt``
  (``dt`` the time between them: a held or dropped sample is not new) through a
  first-order low-pass of cutoff ``v_cutoff`` (Hz), discretised exactly for ``d`` held
  over ``dt``::

      vhat_k = a vhat_j + (1 - a) d,   a = exp(-2 pi v_cutoff dt)    (v_cutoff = 0: a = 0)

  expressed in the body frame the position controller expects (its input ``v`` is the
  body-frame velocity, eq. (2)) with the delivered attitude: ``v_m = R(q_m)^T vhat``.
  The estimate starts at 0 (the vehicle at rest) and holds while no new sample comes.
  ``velocity="true"`` bypasses the estimator: ``v_m`` is the true body velocity at the
  time of the delivered motion-capture sample (delayed with it, not noisy).

With every noise level, latency, bias and the dropout probability at 0 and
``velocity="true"`` (:data:`IDEAL`), the outputs are exactly the inputs.

Random numbers. Every sample draws the same ten numbers from one ``random.Random(seed)``
(in this order: 3 normal for ``n_p``, 3 for ``n_q``, 3 for ``n_w``, 1 uniform for the
dropout), whatever effects are switched on, so each effect sees the same realisation
whether or not the others are on. The same seed gives a bit-identical run; the
generator's state (including the normal variate ``random.gauss`` keeps in hand) is part
of :meth:`QuadSensors.state`. Different seeds give different, uncorrelated Mersenne
Twister streams.

API (the controllers' split, since the outputs feed through): :meth:`QuadSensors.compute`
gives the measurements of the true state at ``t_k`` without changing the model's state
(it may be called any number of times); :meth:`QuadSensors.advance` commits the sample
(buffers, the velocity filter, the next sample's random numbers); :meth:`QuadSensors.step`
does both. :meth:`QuadSensors.state` / :meth:`QuadSensors.set_state` restore a run
bit-identically.

Default values (:data:`DEFAULTS`; the source of each figure):

=================  ==============  ============================================================
parameter          default         source
=================  ==============  ============================================================
``sigma_p``        0.5e-3 m        assumption: optical motion capture (Qualisys and similar)
                                   resolves markers to well below a millimetre; 0.5 mm per axis
                                   for a rigid body on a flying vehicle
``sigma_att``      2.5e-3 rad      derived from ``sigma_p``: the attitude of markers about
                                   0.2 m apart is resolved to about ``sigma_p / 0.2 m``
``latency``        1 sample        Qualisys reports 6-7 ms from exposure to data in the client
                                   (Oqus, 200 Hz, measured at ETH Zurich; qualisys.com); a
                                   sample taken at ``t_k`` is therefore first usable at
                                   ``t_(k+1)`` of a 100 Hz loop. The Wi-Fi link to the
                                   AR.Drone is not included (no figure found)
``dropout``        0               assumption: a tracked rigid body is rarely lost in a lab
``sigma_w``        6.2e-4 rad/s    an MPU-6050-class MEMS gyro: rate noise density
                                   0.005 deg/s/sqrt(Hz) (InvenSense datasheet) over the 50 Hz
                                   Nyquist band of a 100 Hz sample, 0.005 sqrt(50) = 0.035 deg/s
                                   (which gyro the AR.Drone 2.0 carries was not checked)
``gyro_bias``      (3.5e-3,        assumption: the bias left after the start-up calibration
                   -3.5e-3,        (0.2, -0.2, 0.1 deg/s); the raw zero-rate offset of such
                   1.7e-3) rad/s   gyros is up to +-20 deg/s before calibration (datasheet)
``gyro_latency``   0 samples       the IMU is on board, sampled faster than the loop
``velocity``       ``"estimate"``  a real pipeline has no true velocity
``v_cutoff``       10 Hz           assumption: a usual cutoff for differentiated motion capture
``seed``           0
=================  ==============  ============================================================

Plain Python floats and tuples only (this module runs inside an FMU: no numpy).
"""
from __future__ import annotations

import math
import random

from .kinematics import qmul
from .validation import ParameterError, finite, integer, nonnegative, vector, one_of

VELOCITY_SOURCES = ("estimate", "true")
#: Random numbers drawn per sample: n_p (3), n_q (3), n_w (3), the dropout uniform (1).
DRAWS = 10
#: Largest latency in samples (bounds the buffers).
MAX_LATENCY = 100000

#: Default parameters (see the module docstring for where each value comes from).
DEFAULTS = {
    "sigma_p": 0.5e-3,                       # m
    "sigma_att": 2.5e-3,                     # rad
    "latency": 1,                            # samples
    "dropout": 0.0,                          # probability per sample
    "sigma_w": 6.2e-4,                       # rad/s
    "gyro_bias": (3.5e-3, -3.5e-3, 1.7e-3),  # rad/s, body frame
    "gyro_latency": 0,                       # samples
    "velocity": "estimate",
    "v_cutoff": 10.0,                        # Hz
    "seed": 0,
}

#: Keyword arguments that make the sensors the identity.
IDEAL = {"sigma_p": 0.0, "sigma_att": 0.0, "latency": 0, "dropout": 0.0, "sigma_w": 0.0,
         "gyro_bias": (0.0, 0.0, 0.0), "gyro_latency": 0, "velocity": "true"}


def seed_value(name, seed) -> int:
    """A seed: an integer >= 0 (an integral float is accepted; NaN, inf, fractions and
    booleans are not)."""
    return integer(name, seed, 0, 2**64 - 1)


def rng_state(rng: random.Random) -> list:
    """The state of ``rng`` as floats, exactly: ``[version, 625 words, has_gauss, gauss]``."""
    version, words, gauss = rng.getstate()
    return [float(version), *map(float, words), 0.0 if gauss is None else 1.0,
            0.0 if gauss is None else gauss]


def set_rng_state(rng: random.Random, s, i: int = 0) -> int:
    """Restore :func:`rng_state` from ``s[i:]``; returns the index after it."""
    n = 625
    version = int(s[i])
    words = tuple(int(x) for x in s[i + 1:i + 1 + n])
    has_gauss, gauss = s[i + 1 + n], s[i + 2 + n]
    rng.setstate((version, words, float(gauss) if has_gauss else None))
    return i + 3 + n


RNG_STATE_LEN = 628


def small_rotation(r):
    """Unit quaternion (scalar last) of the rotation vector ``r`` (rad)."""
    a = math.sqrt(r[0] * r[0] + r[1] * r[1] + r[2] * r[2])
    if a == 0.0:
        return (0.0, 0.0, 0.0, 1.0)
    k = math.sin(0.5 * a) / a
    return (k * r[0], k * r[1], k * r[2], math.cos(0.5 * a))


class QuadSensors:
    """Motion capture (position, attitude), gyro (rate) and a velocity estimate.

    Parameters (defaults in :data:`DEFAULTS`, units in the module docstring): noise
    levels ``sigma_p`` (m), ``sigma_att`` (rad), ``sigma_w`` (rad/s), all >= 0;
    ``latency`` and ``gyro_latency`` (whole samples, >= 0); ``dropout`` (probability
    in [0, 1)); ``gyro_bias`` (rad/s, body frame); ``velocity`` (``"estimate"`` or
    ``"true"``); ``v_cutoff`` (Hz, >= 0, 0: unfiltered difference); ``seed`` (integer
    >= 0); ``run_samples`` (the number of samples of the run, if known, else 0: a
    latency that long would never deliver a sample and is refused). Invalid values raise
    :class:`ParameterError`.

    After :meth:`compute` the attributes ``p``, ``v``, ``q``, ``w`` hold the
    measurements; ``dropped`` counts the committed samples that were lost.
    """

    def __init__(self, sigma_p=DEFAULTS["sigma_p"], sigma_att=DEFAULTS["sigma_att"],
                 latency=DEFAULTS["latency"], dropout=DEFAULTS["dropout"],
                 sigma_w=DEFAULTS["sigma_w"], gyro_bias=DEFAULTS["gyro_bias"],
                 gyro_latency=DEFAULTS["gyro_latency"], velocity=DEFAULTS["velocity"],
                 v_cutoff=DEFAULTS["v_cutoff"], seed=DEFAULTS["seed"], run_samples=0):
        self.sigma_p = nonnegative("sigma_p", sigma_p)
        self.sigma_att = nonnegative("sigma_att", sigma_att)
        self.sigma_w = nonnegative("sigma_w", sigma_w)
        self.run_samples = integer("run_samples", run_samples, 0)
        self.latency = integer("latency", latency, 0, MAX_LATENCY)
        self.gyro_latency = integer("gyro_latency", gyro_latency, 0, MAX_LATENCY)
        for name in ("latency", "gyro_latency"):
            n = getattr(self, name)
            if 0 < self.run_samples <= n:
                raise ParameterError(name, f"{n} samples is not shorter than the run "
                                           f"(run_samples = {self.run_samples})")
        self.dropout = finite("dropout", dropout)
        if not 0.0 <= self.dropout < 1.0:
            raise ParameterError("dropout", f"must be a probability in [0, 1), got {self.dropout}")
        self.gyro_bias = vector("gyro_bias", gyro_bias)
        one_of("velocity", velocity, VELOCITY_SOURCES)
        self.velocity = velocity
        self.v_cutoff = nonnegative("v_cutoff", v_cutoff)
        self.seed = seed_value("seed", seed)
        self._wc = 2.0 * math.pi * self.v_cutoff
        self._gyro_exact = self.sigma_w == 0.0 and self.gyro_bias == (0.0, 0.0, 0.0)
        self._rng = random.Random(self.seed)
        self.reset()

    # ------------------------------------------------------------------ state
    def reset(self):
        """Restore the initial state (fresh generator from ``seed``, empty buffers)."""
        self._rng.seed(self.seed)
        self._buf = []            # committed motion-capture samples, oldest first (<= latency)
        self._gbuf = []           # committed gyro samples, oldest first (<= gyro_latency)
        self._last = None         # the last motion-capture sample taken (for a dropout)
        self._vhat = (0.0, 0.0, 0.0)   # velocity estimate, inertial
        self._pprev = None        # position of the last new delivered sample
        self._gap = 0.0           # time since that sample, s
        self.dropped = 0
        self._next = None
        self._noise = self._draw()

    def _draw(self):
        g = self._rng.gauss
        return (g(0.0, 1.0), g(0.0, 1.0), g(0.0, 1.0), g(0.0, 1.0), g(0.0, 1.0), g(0.0, 1.0),
                g(0.0, 1.0), g(0.0, 1.0), g(0.0, 1.0), self._rng.random())

    def state(self) -> list:
        """The whole state as a list of floats (variable length: the buffers fill up)."""
        s = [float(len(self._buf)), float(len(self._gbuf)), float(self._last is not None),
             float(self._pprev is not None), float(self._next is not None)]
        s += self._noise
        for e in self._buf:
            s += e
        for e in self._gbuf:
            s += e
        if self._last is not None:
            s += self._last
        s += self._vhat
        if self._pprev is not None:
            s += self._pprev
        s += [self._gap, float(self.dropped)]
        if self._next is not None:
            y, new, vhat, pprev, wm = self._next
            s += [*y, float(new), *vhat, float(pprev is not None), *(pprev or (0.0,) * 3), *wm]
        s += rng_state(self._rng)
        return s

    def set_state(self, s):
        """Restore a list from :meth:`state` exactly."""
        s = [float(x) for x in s]
        nb, ng = int(s[0]), int(s[1])
        has_last, has_pprev, has_next = s[2] != 0.0, s[3] != 0.0, s[4] != 0.0
        if nb > self.latency or ng > self.gyro_latency:
            raise ValueError("state does not match this model's latencies")
        i = 5
        self._noise = tuple(s[i:i + DRAWS]); i += DRAWS
        self._buf = [tuple(s[i + 11 * k:i + 11 * (k + 1)]) for k in range(nb)]; i += 11 * nb
        self._gbuf = [tuple(s[i + 3 * k:i + 3 * (k + 1)]) for k in range(ng)]; i += 3 * ng
        self._last = None
        if has_last:
            self._last = tuple(s[i:i + 11]); i += 11
        self._vhat = tuple(s[i:i + 3]); i += 3
        self._pprev = None
        if has_pprev:
            self._pprev = tuple(s[i:i + 3]); i += 3
        self._gap, self.dropped = s[i], int(s[i + 1]); i += 2
        self._next = None
        if has_next:
            y = tuple(s[i:i + 11]); new = s[i + 11] != 0.0; vhat = tuple(s[i + 12:i + 15])
            pprev = tuple(s[i + 16:i + 19]) if s[i + 15] != 0.0 else None
            wm = tuple(s[i + 19:i + 22]); i += 22
            self._next = (y, new, vhat, pprev, wm)
        i = set_rng_state(self._rng, s, i)
        if i != len(s):
            raise ValueError(f"state has {len(s)} entries, expected {i}")

    # ------------------------------------------------------------ measurement
    def compute(self, p, v, q, w):
        """The measurements at ``t_k`` of the true state ``p`` (m, inertial), ``v`` (m/s,
        body), ``q`` (unit, scalar last), ``w`` (rad/s, body), without changing the
        state. Returns ``(p_m, v_m, q_m, w_m)`` (also the attributes ``p, v, q, w``)."""
        n = self._noise
        last = self._last
        if last is not None and n[9] < self.dropout:
            y = (*last[:10], 0.0)                         # lost: hold the last sample
        else:
            if self.sigma_p == 0.0:
                pm = tuple(p)
            else:
                sp = self.sigma_p
                pm = (p[0] + sp * n[0], p[1] + sp * n[1], p[2] + sp * n[2])
            if self.sigma_att == 0.0:
                qm = tuple(q)
            else:
                sa = self.sigma_att
                x, y_, z, s = qmul(q, small_rotation((sa * n[3], sa * n[4], sa * n[5])))
                k = 1.0 / math.sqrt(x * x + y_ * y_ + z * z + s * s)
                qm = (x * k, y_ * k, z * k, s * k)
            y = (*pm, *qm, *v, 1.0)
        L = self.latency
        buf = self._buf
        if L == 0:
            z, new = y, True
        elif len(buf) == L:
            z, new = buf[0], True
        else:                                             # start-up: hold the first sample
            z, new = (buf[0] if buf else y), False
        new = new and z[10] != 0.0
        vhat, pprev = self._vhat, self._pprev
        if self.velocity == "true":
            v_m = z[7:10]
        else:
            if new:
                gap = self._gap
                if pprev is not None and gap > 0.0:
                    a = math.exp(-self._wc * gap) if self._wc > 0.0 else 0.0
                    b = (1.0 - a) / gap
                    vhat = (a * vhat[0] + b * (z[0] - pprev[0]),
                            a * vhat[1] + b * (z[1] - pprev[1]),
                            a * vhat[2] + b * (z[2] - pprev[2]))
                pprev = z[0:3]
            qx, qy, qz, qw = z[3:7]                      # v_m = R(q_m)^T vhat
            xx = qx * qx; yy = qy * qy; zz = qz * qz; ww = qw * qw
            xy = qx * qy; xz = qx * qz; yz = qy * qz
            wx_ = qw * qx; wy_ = qw * qy; wz_ = qw * qz
            vx, vy, vz = vhat
            v_m = ((ww + xx - yy - zz) * vx + 2.0 * (xy + wz_) * vy + 2.0 * (xz - wy_) * vz,
                   2.0 * (xy - wz_) * vx + (ww - xx + yy - zz) * vy + 2.0 * (yz + wx_) * vz,
                   2.0 * (xz + wy_) * vx + 2.0 * (yz - wx_) * vy + (ww - xx - yy + zz) * vz)
        if self._gyro_exact:
            wm = tuple(w)
        else:
            b, sw = self.gyro_bias, self.sigma_w
            wm = (w[0] + b[0] + sw * n[6], w[1] + b[1] + sw * n[7], w[2] + b[2] + sw * n[8])
        G = self.gyro_latency
        gbuf = self._gbuf
        if G == 0:
            w_out = wm
        else:
            w_out = gbuf[0] if gbuf else wm
        self._next = (y, new, vhat, pprev, wm)
        self.p, self.v, self.q, self.w = z[0:3], v_m, z[3:7], w_out
        return self.p, self.v, self.q, self.w

    def advance(self, h: float):
        """Commit the last computed sample and draw the next one's random numbers; ``h``
        (s) is the time to the next sample."""
        if self._next is None:
            raise RuntimeError("advance() without a computed sample: call compute() first")
        y, new, vhat, pprev, wm = self._next
        if self.latency:
            self._buf.append(y)
            if len(self._buf) > self.latency:
                del self._buf[0]
        if self.gyro_latency:
            self._gbuf.append(wm)
            if len(self._gbuf) > self.gyro_latency:
                del self._gbuf[0]
        if y[10] == 0.0:
            self.dropped += 1
        self._last = y
        self._vhat, self._pprev = vhat, pprev
        self._gap = h if new else self._gap + h
        self._next = None
        self._noise = self._draw()

    def step(self, h, p, v, q, w):
        """:meth:`compute` the measurements of the true state at ``t_k``, then
        :meth:`advance` by ``h``. Returns ``(p_m, v_m, q_m, w_m)``."""
        out = self.compute(p, v, q, w)
        self.advance(h)
        return out
