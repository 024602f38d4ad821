"""FMU adapter of the conventions adapter (quadfmu.plant.conventions): a foreign model's frames,
quaternion order, attitude representation, velocity frame and actuation to and from quadfmu's."""
from quadfmu.fmus.ports import Port, quad, quaternion, real, scalar, vector
from quadfmu.fmus.slave import QuadfmuSlave
from quadfmu.plant.conventions import (ACTUATIONS, ATTITUDES, BODY_FRAMES, DIRECTIONS, QUATERNION_ORDERS,
                                       VELOCITIES, WORLD_FRAMES, ConventionsAdapter)
from quadfmu.plant.rotors import CONFIGS, DEFAULTS


def _choices(values) -> str:
    return ", ".join(f"'{v}'" for v in values)


#: what each side's values are in: the inputs' and the outputs' description of every port
_STATE_SIDE = "in the foreign conventions when state = 'to_quadfmu', quadfmu's when 'from_quadfmu'"
_STATE_OUT = "quadfmu's when state = 'to_quadfmu', in the foreign conventions when 'from_quadfmu'"
_CMD_SIDE = "quadfmu's when command = 'from_quadfmu', in the foreign conventions when 'to_quadfmu'"
_CMD_OUT = "in the foreign conventions when command = 'from_quadfmu', quadfmu's when 'to_quadfmu'"


def _euler(name: str, side: str) -> Port:
    return Port(name, "Real", tuple(
        (f"{name[:name.index('_') + 1]}{a}", 0.0, f"{what}, Z-Y-X Euler angle of the attitude, {side} [rad]")
        for a, what in (("phi", "roll"), ("theta", "pitch"), ("psi", "yaw"))), "vector")


def _matrix(name: str, side: str, start=(1.0, 0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 1.0)) -> Port:
    return Port(name, "Real", tuple(
        (f"{name}_{i}{j}", s, f"rotation matrix body to world, row {i} column {j}, {side} [1]")
        for (i, j), s in zip(((i, j) for i in (1, 2, 3) for j in (1, 2, 3)), start)), "vector")


class QuadConventions(QuadfmuSlave):
    DESCRIPTION = ("Conventions adapter: NED or ENU world, FRD or FLU body, scalar-last or scalar-first "
                   "quaternion, quaternion, Z-Y-X Euler angles or rotation matrix, body or world velocity, "
                   "total thrust and torques or four rotor thrusts or speeds (QuadRotors' mixer), from a "
                   "foreign model to quadfmu's conventions or back; each path's direction is a parameter. "
                   "Direct feedthrough, no lag.")
    FEEDTHROUGH = True

    def make_model(self, P):
        return ConventionsAdapter(**P)

    PARAMETERS = (
        scalar("state", "String", "to_quadfmu", "direction of the state path (p, v, attitude, w): "
               "'to_quadfmu' (in_* foreign, out_* quadfmu's) or 'from_quadfmu' (in_* quadfmu's, out_* "
               "foreign); one of " + _choices(DIRECTIONS) + " [-]"),
        scalar("command", "String", "from_quadfmu", "direction of the command path (T, tau, rotor "
               "thrusts, rotor speeds): 'from_quadfmu' (in_* quadfmu's, out_* foreign) or 'to_quadfmu'; "
               "one of " + _choices(DIRECTIONS) + " [-]"),
        scalar("world", "String", "NED", "the foreign world frame: " + _choices(WORLD_FRAMES)
               + " (NED: x north, y east, z down; ENU: x east, y north, z up) [-]"),
        scalar("body", "String", "FRD", "the foreign body frame: " + _choices(BODY_FRAMES)
               + " (FRD: x forward, y right, z down; FLU: x forward, y left, z up) [-]"),
        scalar("quaternion", "String", "scalar_last", "the foreign quaternion order: "
               + _choices(QUATERNION_ORDERS) + " [-]"),
        scalar("attitude", "String", "quaternion", "the attitude the foreign side gives when state = "
               "'to_quadfmu': " + _choices(ATTITUDES) + " (in_q_*, in_phi/theta/psi or in_R_*) [-]"),
        scalar("velocity", "String", "body", "the frame of the foreign velocity: " + _choices(VELOCITIES)
               + " (body: the body frame; inertial: the world frame) [-]"),
        scalar("actuation", "String", "thrust_torque", "the foreign actuation when command = 'to_quadfmu': "
               + _choices(ACTUATIONS) + " (in_T/in_tau_*, in_f_* or in_omega_*) [-]"),
        scalar("config", "String", DEFAULTS["config"], "rotor layout of QuadRotors' mixer: "
               + _choices(CONFIGS) + " (rotor 1 front-left for 'x', front for 'plus'; 1 and 3 clockwise "
               "seen from above) [-]"),
        real("arm", DEFAULTS["arm"], "arm length, centre of mass to each rotor axis, > 0 [m]"),
        real("kappa", DEFAULTS["kappa"], "yaw torque per unit rotor thrust, > 0, for rotor thrusts; rotor "
                                         "speeds use k_m / k_f [m]"),
        real("k_f", 1.0e-5, "rotor thrust coefficient, thrust k_f omega^2 per rotor, > 0 [N s2/rad2]"),
        real("k_m", 1.3e-7, "rotor drag torque coefficient, torque k_m omega^2 per rotor, > 0 [N m s2/rad2]"),
    )
    INPUTS = (
        vector("in_p", f"position, world frame, {_STATE_SIDE} [m]"),
        vector("in_v", f"linear velocity, body or world frame (parameter velocity), {_STATE_SIDE} [m/s]"),
        quaternion("in_q", f"attitude quaternion body to world, order of the parameter quaternion, "
                           f"{_STATE_SIDE} [1]"),
        _euler("in_euler", _STATE_SIDE),
        _matrix("in_R", _STATE_SIDE),
        vector("in_w", f"angular velocity, body frame, {_STATE_SIDE} [rad/s]"),
        real("in_T", 0.0, f"total thrust along the body's upward axis, {_CMD_SIDE} [N]"),
        vector("in_tau", f"torque, body frame, {_CMD_SIDE} [N m]"),
        quad("in_f", "rotor thrust, foreign side, when command = 'to_quadfmu' and actuation = "
                     "'rotor_thrust' [N]"),
        quad("in_omega", "rotor speed, foreign side, when command = 'to_quadfmu' and actuation = "
                         "'rotor_speed' [rad/s]"),
    )
    OUTPUTS = (
        vector("out_p", f"position, world frame, {_STATE_OUT} [m]"),
        vector("out_v", f"linear velocity, {_STATE_OUT} (quadfmu's: body frame) [m/s]"),
        quaternion("out_q", f"attitude quaternion body to world, {_STATE_OUT} (quadfmu's: scalar last) [1]"),
        _euler("out_euler", _STATE_OUT),
        _matrix("out_R", _STATE_OUT),
        vector("out_w", f"angular velocity, body frame, {_STATE_OUT} [rad/s]"),
        real("out_T", 0.0, f"total thrust along the body's upward axis, {_CMD_OUT} [N]"),
        vector("out_tau", f"torque, body frame, {_CMD_OUT} [N m]"),
        quad("out_f", "rotor thrust of QuadRotors' mixer for the command [N]"),
        quad("out_omega", "rotor speed sqrt(f / k_f) for the command; 0 for a rotor asked to pull [rad/s]"),
        real("clipped", 0.0, "number of rotors the command asks for a negative thrust (given speed 0) [-]"),
    )
    #: each output depends on its own path's inputs only, so that one adapter can sit in both
    #: paths of a loop (the state to the controllers, their command back) without a feedthrough loop
    DEPENDS = {name: ("in_p", "in_v", "in_q", "in_euler", "in_R", "in_w")
               for name in ("out_p", "out_v", "out_q", "out_euler", "out_R", "out_w")}
    DEPENDS.update({name: ("in_T", "in_tau", "in_f", "in_omega")
                    for name in ("out_T", "out_tau", "out_f", "out_omega", "clipped")})
