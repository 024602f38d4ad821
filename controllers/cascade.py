"""The paper's cascade in one sampled unit that computes one step ahead (Sections 3.1-3.3).

The position law (32)-(48) gives the thrust T and the desired attitude q_d, its rates w_d,
w_d_dot (39) and the coupling K_Delta (67)-(70); the attitude law (57)-(73) turns them into
the torque tau (61). Evaluated on the state at t_k, both laws together are the paper's
sampled loop: the command holds over [t_k, t_(k+1)).

A co-simulation host that exchanges values at communication points (Simulink's FMU
blocks, OMSimulator, libcosim, Ecos, a Jacobi master) hands a unit, in the step
[t_k, t_(k+1)), only what the others gave at t_k, and passes on its outputs at t_(k+1). A
controller that computed its command from its inputs in that step would apply it one step
late. This unit instead computes, in the step [t_k, t_(k+1)), the command for
t_(k+1):

* it commits the sample in effect (the integrators (46), (64) over [t_k, t_(k+1)), the
  sign latch (65), the w_d_dot remembered for (39));
* it predicts the vehicle's state at t_(k+1) from the measured state at t_k with the
  nominal model (2), (5) and the commands it has issued for the interval (the one in
  effect over [t_k, t_(k+1)) is its own output at t_k);
* it previews the reference at t_(k+1) from the derivatives it is given (Taylor series:
  p_d with four derivatives, psi_d with two; exact for a reference that is a polynomial
  of those degrees over the step);
* it evaluates both laws there, unchanged: that is the command for t_(k+1).

With an exact nominal model the prediction is exact, and the loop is the paper's loop
whatever the host's order of stepping. ``horizon`` is the number of steps between the
measured state the unit is given and the instant its command applies: 1 in a host that
exchanges at communication points; 1 + L when the measurements lag L more samples (a
sensor's latency), the commands of those steps being replayed from the unit's memory; 0
when the host hands it the state at t_(k+1) already (a sequential master that steps the
plant first). ``preview`` is the same count for the reference inputs. Both lie in
0 .. :data:`MAX_HORIZON`.

The nominal model (2) has no acceleration bias. An unknown constant bias b would make every
prediction err by b h^2/2 in position and b h in velocity, and the loop settle off p_d. By
default (``predict_bias = "observer"``) the unit estimates it from its own prediction errors:
each step it compares the inertial velocity it measures with the one its prediction of the
step before gave for that instant, and moves its estimate by ``bias_gain`` of the difference
over h; the prediction applies the estimate as an inertial bias. With an exact model the
difference is 0 and the estimate stays 0; under a constant bias it converges to b.

At the start time (initialization) the command is computed from the inputs there, with
no prediction: the first command of the paper's loop.
"""
from __future__ import annotations

import math

from quadfmu.plant.dynamics import QuadrotorPlant
from quadfmu.plant.kinematics import ZERO3, Quat, Vec3, matvec, rotation
from quadfmu.plant.validation import ParameterError, StepError, finite, integer, one_of
from .attitude import AttitudeCommand, BacksteppingAttitudeController
from .position import PositionCommand, PositionControllerBase

#: the longest horizon and preview, in steps
MAX_HORIZON = 8

#: one command as the vehicle applies it: thrust T (N) and torque tau (N m, body frame)
Actuation = tuple[float, Vec3]
#: what the prediction takes for the vehicle's unknown acceleration bias b (``predict_bias``):
#: "observer", the bias its own one-step prediction errors show (module docstring); "zero",
#: the nominal model (2); "integral", the bias the position law's integral action cancels at
#: its present state, s(k_eta eta, eps2 k_min) (b = s2 at the equilibrium of (49))
PREDICT_BIAS = ("observer", "zero", "integral")


class CascadeCommand:
    """One sample of the cascade: the command (T, tau) and what the two laws computed."""

    def __init__(self, position: PositionCommand, attitude: AttitudeCommand) -> None:
        self.T = position.T                    # (32), N, clamped at T_max
        self.tau = attitude.tau                # (61), body frame, N m
        self.q_d = position.q_d                # (36), scalar last
        self.w_d = position.w_d                # (39), rad/s
        self.w_d_dot = position.w_d_dot        # (39), rad/s^2
        self.K_delta = position.K_delta        # (67)-(70), body frame
        self.K_delta_dot = position.K_delta_dot
        self.u_sat = position.u_sat            # (45), body frame, m/s^2
        self.u_sat_norm = position.u_sat_norm
        self.k_min = position.k_min            # (48), m/s^2
        self.e_p = position.e_p                # (8), inertial, m
        self.eta = position.eta                # (46), inertial
        self.T_demand = position.T_demand      # (32) before the clamp at T_max, N
        self.e_q = attitude.e_q                # (57), scalar last
        self.e_w = attitude.e_w                # (58), body frame, rad/s
        self.q_i = attitude.q_i                # (64)
        self.sigma = attitude.sigma            # (65)

    @property
    def actuation(self) -> Actuation:
        return self.T, self.tau


def preview(tau: float, p_d: Vec3, v_d: Vec3, a_d: Vec3, j_d: Vec3, s_d: Vec3, psi_d: float,
            psi_d_dot: float, psi_d_ddot: float) -> tuple[Vec3, Vec3, Vec3, Vec3, Vec3, float, float, float]:
    """The reference ``tau`` seconds ahead by its Taylor series: p_d to the 4th derivative,
    psi_d to the 2nd (each derivative with the terms the given ones allow)."""
    t2 = tau * tau / 2.0
    t3 = t2 * tau / 3.0
    t4 = t3 * tau / 4.0
    p = (p_d[0] + tau * v_d[0] + t2 * a_d[0] + t3 * j_d[0] + t4 * s_d[0],
         p_d[1] + tau * v_d[1] + t2 * a_d[1] + t3 * j_d[1] + t4 * s_d[1],
         p_d[2] + tau * v_d[2] + t2 * a_d[2] + t3 * j_d[2] + t4 * s_d[2])
    v = (v_d[0] + tau * a_d[0] + t2 * j_d[0] + t3 * s_d[0],
         v_d[1] + tau * a_d[1] + t2 * j_d[1] + t3 * s_d[1],
         v_d[2] + tau * a_d[2] + t2 * j_d[2] + t3 * s_d[2])
    a = (a_d[0] + tau * j_d[0] + t2 * s_d[0], a_d[1] + tau * j_d[1] + t2 * s_d[1],
         a_d[2] + tau * j_d[2] + t2 * s_d[2])
    j = (j_d[0] + tau * s_d[0], j_d[1] + tau * s_d[1], j_d[2] + tau * s_d[2])
    return (p, v, a, j, s_d, psi_d + tau * psi_d_dot + t2 * psi_d_ddot, psi_d_dot + tau * psi_d_ddot,
            psi_d_ddot)


class PredictiveCascade:
    """The position law, then the attitude law, computed one step ahead (module docstring).

    ``position`` and ``attitude`` are the two laws (any position controller of
    :mod:`quadfmu.controllers.position` and the backstepping attitude controller);
    ``predictor`` is the nominal model the state is predicted with (its own state is
    overwritten at every step: only its parameters matter): the vehicle (2), (5), with the
    flat ground and the actuator limits of :class:`~quadfmu.plant.dynamics.QuadrotorPlant`
    when it has them, so that a vehicle resting on the ground or a clipped command is
    predicted as the plant behaves."""

    def __init__(self, position: PositionControllerBase, attitude: BacksteppingAttitudeController,
                 predictor: QuadrotorPlant, horizon: int = 1, preview: int = 1,
                 predict_bias: str = "observer", bias_gain: float = 0.2) -> None:
        self.position = position
        self.attitude = attitude
        self.predictor = predictor
        self.horizon = integer("horizon", horizon, 0, MAX_HORIZON)
        self.preview_steps = integer("preview", preview, 0, MAX_HORIZON)
        self.predict_bias = one_of("predict_bias", predict_bias, PREDICT_BIAS)
        self._bias_from_integral = predict_bias == "integral"
        self._observer = predict_bias == "observer"
        self.bias_gain = finite("bias_gain", bias_gain)
        if not 0.0 < self.bias_gain <= 1.0:
            raise ParameterError("bias_gain", f"must lie in (0, 1], got {bias_gain}")
        self._k_min = 0.0                        # k_min of the sample in effect
        self.reset()

    def reset(self) -> None:
        self.position.reset()
        self.attitude.reset()
        self._issued: list[Actuation] = []      # the commands of the last ``horizon`` steps, oldest first
        self._started = False           # initial() has given the command in effect
        self._b_hat: Vec3 = ZERO3       # the observer's estimate of the bias b, inertial, m/s^2
        self._one_step: Vec3 | None = None   # R v one step after the last measurement, as predicted

    # -- one sample --------------------------------------------------------------
    def _sample(self, p: Vec3, v: Vec3, q: Quat, w: Vec3, p_d: Vec3, v_d: Vec3, a_d: Vec3, j_d: Vec3,
                s_d: Vec3, psi_d: float, psi_d_dot: float, psi_d_ddot: float, mode: int,
                enable: bool) -> CascadeCommand:
        pos = self.position.compute(p, v, q, w, p_d, v_d, a_d, j_d, s_d, psi_d, psi_d_dot, psi_d_ddot, mode)
        att = self.attitude.compute(q, w, pos.q_d, pos.w_d, pos.w_d_dot, pos.K_delta, pos.K_delta_dot,
                                    a_d, j_d, enable)
        return CascadeCommand(pos, att)

    def initial(self, p: Vec3, v: Vec3, q: Quat, w: Vec3, p_d: Vec3, v_d: Vec3, a_d: Vec3, j_d: Vec3,
                s_d: Vec3, psi_d: float, psi_d_dot: float, psi_d_ddot: float, mode: int = 2,
                enable: bool = True) -> CascadeCommand:
        """The command at the start time, from the inputs there (no prediction); it becomes
        the command in effect. May be called again for other inputs before the first step."""
        cmd = self._sample(p, v, q, w, p_d, v_d, a_d, j_d, s_d, psi_d, psi_d_dot, psi_d_ddot, mode, enable)
        self._k_min = cmd.k_min
        self._started = True
        self._issued = [cmd.actuation] * self.horizon
        return cmd

    def step(self, h: float, p: Vec3, v: Vec3, q: Quat, w: Vec3, p_d: Vec3, v_d: Vec3, a_d: Vec3,
             j_d: Vec3, s_d: Vec3, psi_d: float, psi_d_dot: float, psi_d_ddot: float, mode: int = 2,
             enable: bool = True) -> CascadeCommand:
        """The step [t_k, t_k + h): commit the command in effect, predict the state and
        preview the reference at t_k + h, and return the command for t_k + h (which is then
        the command in effect)."""
        if not self._started:
            raise RuntimeError("PredictiveCascade.step before initial")
        self.position.advance(h)
        self.attitude.advance(h)
        if self.horizon:
            model = self.predictor
            if self._observer:
                b = self._observe(h, v, q)
            elif self._bias_from_integral:
                b = self.position.integral_bias(self._k_min)
            else:
                b = ZERO3
            # at rest on the model's ground (if it has one), as the plant starts a step there
            landed = model.ground and p[2] >= 0.0 and v == ZERO3 and w == ZERO3
            model.set_state((*p, *v, *q, *w, 1.0 if landed else 0.0))
            for i, (T, tau) in enumerate(self._issued):
                model.step(h, T, tau, b)
                if i == 0:
                    self._one_step = matvec(rotation(model.q), model.v)
            p, v, q, w = model.p, model.v, model.q, model.w
            if not math.isfinite(p[0] + p[1] + p[2] + v[0] + v[1] + v[2] + q[0] + q[1] + q[2] + q[3]
                                 + w[0] + w[1] + w[2]):
                raise StepError("the state predicted for the next point is not finite: the measured "
                                "state does not follow the commands issued (is a plant in the loop?)")
        if self.preview_steps:
            p_d, v_d, a_d, j_d, s_d, psi_d, psi_d_dot, psi_d_ddot = preview(
                self.preview_steps * h, p_d, v_d, a_d, j_d, s_d, psi_d, psi_d_dot, psi_d_ddot)
        cmd = self._sample(p, v, q, w, p_d, v_d, a_d, j_d, s_d, psi_d, psi_d_dot, psi_d_ddot, mode, enable)
        self._k_min = cmd.k_min
        if self.horizon:
            self._issued = self._issued[1:] + [cmd.actuation]
        return cmd

    def _observe(self, h: float, v: Vec3, q: Quat) -> Vec3:
        """The bias estimate b_hat after this measurement: the inertial velocity measured now
        against the one the last prediction gave one step after the last measurement,
        b_hat += bias_gain (R v - (R v)_predicted) / h. With no bias the prediction is exact and
        b_hat stays 0; a constant bias shows as b h every step, which b_hat then removes."""
        one = self._one_step
        if one is not None:
            Rv = matvec(rotation(q), v)
            k = self.bias_gain / h
            b = self._b_hat
            self._b_hat = (b[0] + k * (Rv[0] - one[0]), b[1] + k * (Rv[1] - one[1]), b[2] + k * (Rv[2] - one[2]))
        return self._b_hat

    # -- state -------------------------------------------------------------------
    def state(self) -> list[float]:
        """Both laws' states and the commands of the prediction's horizon."""
        pos = [*self.position.state(), *self.position.computed_w_d_dot()]
        att = self.attitude.state()
        issued = [x for T, tau in self._issued for x in (T, *tau)]
        one = [1.0, *self._one_step] if self._one_step is not None else [0.0, 0.0, 0.0, 0.0]
        return [float(self._started), self._k_min, *self._b_hat, *one, float(len(pos)), *pos,
                float(len(att)), *att, *issued]

    def set_state(self, state: object) -> None:
        s = [float(x) for x in state]  # type: ignore[attr-defined]
        self._k_min = s[1]
        self._b_hat = (s[2], s[3], s[4])
        self._one_step = (s[6], s[7], s[8]) if s[5] != 0.0 else None
        s = s[:2] + s[9:]
        n = int(s[2])
        self.position.set_state(s[3:3 + n - 3])
        self.position.set_computed_w_d_dot(s[3 + n - 3:3 + n])
        m = int(s[3 + n])
        self.attitude.set_state(s[4 + n:4 + n + m])
        rest = s[4 + n + m:]
        self._issued = [(rest[i], (rest[i + 1], rest[i + 2], rest[i + 3])) for i in range(0, len(rest), 4)]
        self._started = s[0] != 0.0
