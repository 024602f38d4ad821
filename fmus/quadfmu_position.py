"""FMU adapter of the saturated body-frame position controller (quadfmu.controllers.position).

Its port set is the contract that every position controller FMU of quadfmu meets."""
from quadfmu import paper
from quadfmu.controllers.position import MODE_ACTIVE, SaturatedPositionController
from quadfmu.fmus.ports import quaternion, real, scalar, vector
from quadfmu.fmus.slave import QuadfmuSlave

POSITION_CONTROLLER_INPUTS = (
    vector("p", "measured position, inertial NED frame [m]"),
    vector("v", "measured linear velocity, body frame [m/s]"),
    quaternion("q", "measured attitude quaternion body to inertial, scalar last [1]"),
    vector("w", "measured angular velocity, body frame [rad/s]"),
    vector("p_d", "desired position, inertial NED frame [m]"),
    vector("v_d", "desired velocity, inertial NED frame [m/s]"),
    vector("a_d", "desired acceleration, inertial NED frame [m/s2]"),
    vector("j_d", "desired jerk, inertial NED frame [m/s3]"),
    vector("s_d", "desired snap, inertial NED frame [m/s4]"),
    real("psi_d", 0.0, "desired yaw [rad]"),
    real("psi_d_dot", 0.0, "desired yaw rate [rad/s]"),
    real("psi_d_ddot", 0.0, "desired yaw acceleration [rad/s2]"),
    scalar("mode", "Integer", MODE_ACTIVE, "0 idle (T = 0), 1 take-off (T = m (g + a_takeoff), level), "
                                           "2 position control [-]"),
)

POSITION_CONTROLLER_OUTPUTS = (
    real("T", 0.0, "total thrust command along body -z, (32) [N]"),
    quaternion("q_d", "desired attitude quaternion body to inertial, scalar last, (36) [1]"),
    vector("w_d", "desired angular velocity, body frame of q_d, (39) [rad/s]"),
    vector("w_d_dot", "desired angular acceleration, body frame of q_d, (39) [rad/s2]"),
    vector("K_delta", "backstepping coupling gain K_Delta^T of (67)-(70), body frame [m/s]"),
    vector("K_delta_dot", "time derivative of K_delta, body frame [m/s2]"),
    vector("u_sat", "saturated virtual input u_sat of (45), body frame [m/s2]"),
    real("u_sat_norm", 0.0, "norm of u_sat [m/s2]"),
    real("k_min", 0.0, "saturation bound k_min of (48) [m/s2]"),
    vector("e_p", "position error p - p_d, inertial NED frame [m]"),
    vector("eta", "modular integrator state eta_s of (46), inertial NED frame [m/s]"),
    real("T_demand", 0.0, "thrust (32) the law asks for before the clamp at T_max; T = min(T_demand, T_max) [N]"),
)

POSITION_CONTROLLER_PARAMETERS = (
    real("m", paper.M, "vehicle mass [kg]"),
    real("g", paper.G, "gravitational acceleration [m/s2]"),
    real("T_max", paper.T_MAX, "maximum total thrust [N]"),
    real("q1", paper.Q1, "position weight of the LQR cost (56), Table 1 [1/s4]"),
    real("q2", paper.Q2, "velocity weight of the LQR cost (56), Table 1 [1/s2]"),
    real("q3", paper.Q3, "integral weight of the LQR cost (56), Table 1 [1/s2]"),
    real("eps1", paper.EPS1, "share eps1 of k_min for the feedback saturation, eps2 = 1 - eps1 (45) [-]"),
    real("p", paper.P, "exponent p of the saturation (44) [-]"),
    scalar("use_integral", "Boolean", True, "modular integral action (46) on [-]"),
    real("a_takeoff", 0.5, "upward acceleration of the open-loop take-off, mode 1 [m/s2]"),
    real("k_p", 0.0, "position gain; 0 = from q1, q2, q3 by (A18) [1/s2]"),
    real("k_v", 0.0, "velocity gain; 0 = from q1, q2, q3 by (A18) [1/s]"),
    real("k_eta", 0.0, "integral gain; 0 = from q1, q2, q3 by (A18) [1/s]"),
    scalar("coupling", "String", "paper", "K_Delta of the backstepping coupling: 'paper' = (67) as printed, "
                                          "'full' = gradient of V_s1 (A8) in x_v, 'off' = 0; "
                                          "laws without the coupling ignore it [-]"),
    scalar("w_dot_estimate", "String", "previous", "angular acceleration assumed in d2/dt2 R^T for w_d_dot: "
                                                   "'previous' = the last sample's w_d_dot, 'feedforward' = "
                                                   "R~ w_d_dot - e_w x R~ w_d, the (61) torque's with tau_n = 0 [-]"),
    scalar("bias_estimate", "String", "zero", "bias b assumed in x_v_dot for w_d, w_d_dot (39): 'zero', or "
                                              "'integral' = s(k_eta eta, eps2 k_min), the integral's output; "
                                              "laws without the integral take 0 [-]"),
)


class PositionControllerSlave(QuadfmuSlave):
    """Shared adapter of every position controller with the contract's ports: a subclass
    names its DESCRIPTION and builds its model in make_model."""
    FEEDTHROUGH = True
    PARAMETERS = POSITION_CONTROLLER_PARAMETERS
    INPUTS = POSITION_CONTROLLER_INPUTS
    OUTPUTS = POSITION_CONTROLLER_OUTPUTS


class QuadPositionController(PositionControllerSlave):
    DESCRIPTION = ("Saturated body-frame position controller of Madeiras et al. (Drones 2024): LQR gains "
                   "(A18), normed saturation (44)-(45), modular integral (46), thrust and attitude (32)-(39).")

    def make_model(self, P):
        return SaturatedPositionController(**P)
