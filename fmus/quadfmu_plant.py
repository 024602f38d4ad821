"""FMU adapter of the quadrotor plant, eqs. (2) and (5) (quadfmu.plant.dynamics)."""
from pythonfmu.enums import Fmi2Status

from quadfmu import paper
from quadfmu.fmus.ports import Port, inertia, quaternion, real, scalar, vector
from quadfmu.fmus.slave import QuadfmuSlave
from quadfmu.plant.dynamics import BIAS_FRAMES, QuadrotorPlant


class QuadPlant(QuadfmuSlave):
    DESCRIPTION = ("Quadrotor rigid body in the body frame, eqs. (2) and (5) of Madeiras et al., "
                   "Drones 2024, 8, 163; RK4 with substeps, flat ground at z = 0 (NED, z down).")

    def make_model(self, P):
        return QuadrotorPlant(**P)
    FEEDTHROUGH = False
    PARAMETERS = (
        real("m", paper.M, "vehicle mass [kg]"),
        inertia("J"),
        real("g", paper.G, "gravitational acceleration, along +z of the inertial NED frame [m/s2]"),
        vector("p0", "initial position, inertial NED frame [m]"),
        vector("v0", "initial linear velocity, body frame [m/s]"),
        quaternion("q0", "initial attitude quaternion body to inertial, scalar last [1]"),
        vector("w0", "initial angular velocity, body frame [rad/s]"),
        scalar("ground", "Boolean", True, "flat ground at z = 0 with contact (vehicle rests while T < m g) [-]"),
        scalar("substeps", "Integer", 4, "RK4 substeps per communication step [-]"),
        real("T_max", 0.0, "largest thrust the rotors give, commands above are clipped; 0: no limit [N]"),
        vector("tau_max", "largest |torque| per body axis, commands beyond are clipped; 0: no limit "
                          "[N m], body frame"),
        vector("drag", "linear aerodynamic drag per unit mass on the body velocity, >= 0; 0: none (the "
                       "paper's model) [1/s], body frame"),
        scalar("bias_frame", "String", "inertial", "frame of the bias input b: "
               + ", ".join(f"'{k}'" for k in BIAS_FRAMES) + " (constant in the body-frame dynamics (2), "
               "Remark 2) [-]"),
    )
    INPUTS = (
        real("T", 0.0, "total thrust command along body -z, clipped to [0, T_max] [N]"),
        vector("tau", "torque command, clipped to [-tau_max, tau_max] per axis [N m], body frame"),
        vector("b", "constant acceleration bias [m/s2], inertial NED frame (bias_frame = 'inertial') "
                    "or body frame (bias_frame = 'body')"),
    )
    OUTPUTS = (
        vector("p", "position, inertial NED frame (z down) [m]"),
        vector("v", "linear velocity, body frame [m/s]"),
        quaternion("q", "attitude quaternion body to inertial, scalar last [1]"),
        vector("w", "angular velocity, body frame [rad/s]"),
        Port("roll_pitch_yaw", "Real", (
            ("phi", 0.0, "roll angle, Z-Y-X Euler angles of R(q) [rad]"),
            ("theta", 0.0, "pitch angle, Z-Y-X Euler angles of R(q) [rad]"),
            ("psi", 0.0, "yaw angle, Z-Y-X Euler angles of R(q) [rad]")), "vector"),
        real("on_ground", 0.0, "1 while the vehicle rests on the ground, else 0 [-]"),
        real("clipped_T", 0.0, "number of steps so far whose thrust command was clipped to [0, T_max] [-]"),
        real("clipped_tau", 0.0, "number of steps so far whose torque command was clipped to tau_max [-]"),
    )

    def step(self, t, h):
        m = self.model
        clipped_T, clipped_tau = m.clipped_T, m.clipped_tau
        self._call(t, h)
        self._publish(m)
        if m.clipped_T != clipped_T or m.clipped_tau != clipped_tau:
            self._report_clipping(t, (clipped_T, clipped_tau))

    def _report_clipping(self, t, counts):
        """One fmi2Warning for the first clipped thrust command and one for the first
        clipped torque command (the outputs clipped_T and clipped_tau count every one)."""
        m = self.model
        T = self.value("T")
        tau = tuple(self.value(f"tau_{a}") for a in "xyz")
        if counts[0] == 0 and m.clipped_T:
            limit = f"[0, {m.T_max:g}] N" if m.T_max > 0.0 else "T >= 0 (no upper limit)"
            self.log(f"{self.instance_name}: thrust command T = {T:.6g} N clipped to {limit} at "
                     f"t = {t:.6g} s (first clipped step; the output 'clipped_T' counts them)",
                     Fmi2Status.warning)
        if counts[1] == 0 and m.clipped_tau:
            applied = m.applied(T, tau)[1]
            axes = ", ".join(f"tau_{a} = {x:.4g}" for a, x, y in zip("xyz", tau, applied) if x != y)
            self.log(f"{self.instance_name}: torque command {axes} N m clipped to tau_max = "
                     f"({', '.join(f'{x:g}' for x in m.tau_max)}) N m at t = {t:.6g} s (first "
                     "clipped step; the output 'clipped_tau' counts them)", Fmi2Status.warning)
