"""FMU adapter of the quaternion backstepping attitude controller (quadfmu.controllers.attitude)."""
from quadfmu import paper
from quadfmu.controllers.attitude import BacksteppingAttitudeController
from quadfmu.fmus.ports import inertia, quaternion, real, scalar, vector
from quadfmu.fmus.slave import QuadfmuSlave


ATTITUDE_CONTROLLER_PARAMETERS = (
    inertia("J"),
    real("g", paper.G, "gravitational acceleration [m/s2]"),
    vector("Q_q", "LQR weight on the quaternion error, Table 1 [1]", paper.Q_Q),
    vector("Q_w", "LQR weight on the rate error, Table 1 [s2]", paper.Q_W),
    vector("Q_qi", "LQR weight on the quaternion integral, Table 1 [1/s2]", paper.Q_QI),
    vector("R_q", "LQR input weight, Table 1 [s4]", paper.R_Q),
    real("k1", paper.K1, "coupling gain k1 of (66), Table 1 [-]"),
    scalar("conversion", "String", "paper", "LQR to K_w, K_q, K_i: 'paper' = (80) as printed, 'exact' = "
                                            "the loop the law implements, K2 = k_w + k_q/2 (docs/ERRATA.md) [-]"),
    scalar("use_integral", "Boolean", True, "integral action (64) on [-]"),
)

ATTITUDE_CONTROLLER_INPUTS = (
    quaternion("q", "measured attitude quaternion body to inertial, scalar last [1]"),
    vector("w", "measured angular velocity, body frame [rad/s]"),
    quaternion("q_d", "desired attitude quaternion, scalar last [1]"),
    vector("w_d", "desired angular velocity, body frame of q_d [rad/s]"),
    vector("w_d_dot", "desired angular acceleration, body frame of q_d [rad/s2]"),
    vector("K_delta", "backstepping coupling gain K_Delta^T, body frame [m/s]"),
    vector("K_delta_dot", "time derivative of K_delta, body frame [m/s2]"),
    vector("a_d", "desired acceleration, inertial NED frame [m/s2]"),
    vector("j_d", "desired jerk, inertial NED frame [m/s3]"),
    scalar("enable", "Boolean", True, "controller active; when false tau = 0 and the integrator holds [-]"),
)

ATTITUDE_CONTROLLER_OUTPUTS = (
    vector("tau", "torque command (61), body frame [N m]"),
    quaternion("e_q", "attitude error quaternion q_d^-1 (x) q, scalar last [1]"),
    vector("e_w", "angular velocity error w - R~ w_d (58), body frame [rad/s]"),
    vector("q_i", "attitude integrator state (64), body frame [s]"),
    real("sigma", 0.0, "sign sgn(q4e(t0)) of (65) in effect, latched at the first active sample; "
                       "0 while disabled before it [-]"),
)


class QuadAttitudeController(QuadfmuSlave):
    DESCRIPTION = ("Quaternion backstepping attitude controller with integral action, Section 3.3 of "
                   "Madeiras et al. (Drones 2024); gains by LQR on (78) converted by (80) or exactly.")

    def make_model(self, P):
        return BacksteppingAttitudeController(**P)
    FEEDTHROUGH = True
    PARAMETERS = ATTITUDE_CONTROLLER_PARAMETERS
    INPUTS = ATTITUDE_CONTROLLER_INPUTS
    OUTPUTS = ATTITUDE_CONTROLLER_OUTPUTS
