"""FMU adapter of the cascade computed one step ahead (quadfmu.controllers.cascade): the
position law and the attitude law in one unit whose outputs have no direct feedthrough."""
from quadfmu.controllers.attitude import BacksteppingAttitudeController
from quadfmu.controllers.cascade import MAX_HORIZON, PredictiveCascade
from quadfmu.controllers.position import SaturatedPositionController
from quadfmu.fmus.ports import inertia, real, scalar, vector
from quadfmu.fmus.quadfmu_attitude import ATTITUDE_CONTROLLER_PARAMETERS, ATTITUDE_CONTROLLER_OUTPUTS
from quadfmu.fmus.quadfmu_position import (POSITION_CONTROLLER_INPUTS, POSITION_CONTROLLER_OUTPUTS,
                                           POSITION_CONTROLLER_PARAMETERS)
from quadfmu.fmus.slave import QuadfmuSlave
from quadfmu.plant.dynamics import QuadrotorPlant

#: the attitude law's parameters that the position law's do not already give (g; its own
#: integral switch under another name)
_ATTITUDE_ONLY = tuple(p for p in ATTITUDE_CONTROLLER_PARAMETERS if p.name not in ("J", "g", "use_integral"))


class QuadController(QuadfmuSlave):
    DESCRIPTION = ("The position law (32)-(48) and the attitude law (57)-(73) of Madeiras et al. (Drones "
                   "2024) in one unit without direct feedthrough: in the step [t, t+h) it commits the "
                   "command in effect, predicts the vehicle's state at t+h with the nominal model (2), "
                   "(5), previews the reference there, and outputs the command for t+h. The paper's loop "
                   "in hosts that exchange values at communication points (Simulink, OMSimulator, "
                   "libcosim, Ecos, Jacobi masters).")
    FEEDTHROUGH = False
    COMPUTES_AHEAD = True
    PARAMETERS = POSITION_CONTROLLER_PARAMETERS + (inertia("J"),) + _ATTITUDE_ONLY + (
        scalar("use_attitude_integral", "Boolean", True, "integral action (64) of the attitude law on [-]"),
        scalar("horizon", "Integer", 1, f"steps from the measured state (p, v, q, w) given to the instant the "
                                        f"command computed from it applies: 1 in a host that exchanges "
                                        f"values at communication points, 1 + L for measurements L samples "
                                        f"late, 0 when the host gives the state at t+h; 0 .. {MAX_HORIZON} [-]"),
        scalar("preview", "Integer", 1, f"the same count for the reference inputs (p_d ... psi_d_ddot), "
                                        f"previewed by their Taylor series; 0 .. {MAX_HORIZON} [-]"),
        scalar("substeps", "Integer", 4, "RK4 substeps per step of the prediction with the nominal model "
                                         "(2), (5) [-]"),
        scalar("ground", "Boolean", False, "the prediction has the flat ground at z = 0 of QuadPlant: a "
                                           "vehicle at rest on it stays while the thrust does not lift it [-]"),
        vector("tau_max", "largest |torque| per body axis the prediction applies, as the vehicle's "
                          "actuators clip it (QuadPlant's tau_max); 0: no limit [N m], body frame"),
        scalar("predict_bias", "String", "observer", "the acceleration bias b the prediction assumes: "
                                                 "'observer' = the bias its one-step prediction errors show, "
                                                 "'zero' (the nominal model (2)), or 'integral' = s(k_eta eta, "
                                                 "eps2 k_min), the bias the integral action (46) cancels [-]"),
        real("bias_gain", 0.2, "the observer's gain: the share of a one-step prediction error of the "
                               "inertial velocity, over h, added to the bias estimate each step; in (0, 1] [-]"),
    )
    INPUTS = POSITION_CONTROLLER_INPUTS + (
        scalar("enable", "Boolean", True, "attitude law active; when false tau = 0 and its integrator "
                                          "holds [-]"),
    )
    OUTPUTS = (
        real("T", 0.0, "total thrust command along body -z, (32), for this communication point [N]"),
        vector("tau", "torque command (61) for this communication point, body frame [N m]"),
    ) + tuple(p for p in POSITION_CONTROLLER_OUTPUTS if p.name != "T") + ATTITUDE_CONTROLLER_OUTPUTS[1:]

    def make_model(self, P):
        position = SaturatedPositionController(
            **{k: P[k] for k in ("m", "g", "T_max", "q1", "q2", "q3", "eps1", "p", "use_integral",
                                 "a_takeoff", "k_p", "k_v", "k_eta", "coupling", "w_dot_estimate",
                                 "bias_estimate")})
        attitude = BacksteppingAttitudeController(
            J=P["J"], g=P["g"], Q_q=P["Q_q"], Q_w=P["Q_w"], Q_qi=P["Q_qi"], R_q=P["R_q"], k1=P["k1"],
            conversion=P["conversion"], use_integral=P["use_attitude_integral"])
        predictor = QuadrotorPlant(m=P["m"], J=P["J"], g=P["g"], ground=P["ground"], substeps=P["substeps"],
                                   T_max=P["T_max"], tau_max=P["tau_max"])
        return PredictiveCascade(position, attitude, predictor, horizon=P["horizon"], preview=P["preview"],
                                 predict_bias=P["predict_bias"], bias_gain=P["bias_gain"])

