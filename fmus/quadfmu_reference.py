"""FMU adapter of the reference generator (quadfmu.controllers.reference)."""
from pythonfmu.enums import Fmi2Status

from quadfmu import paper
from quadfmu.controllers.reference import KINDS, OUTPUT_NAMES, ReferenceGenerator
from quadfmu.fmus.ports import real, scalar, vector
from quadfmu.fmus.slave import QuadfmuSlave


class QuadReference(QuadfmuSlave):
    DESCRIPTION = ("Reference p_d (C4) and yaw psi_d (C2): hover, position or yaw step, yaw ramp, the "
                   "lemniscate of Gerono (81), circle, helix, waypoints or a CSV table, smoothed by an "
                   "order-5 low-pass filter with all poles at 2 Hz; optional governor that slows a "
                   "curve to keep the thrust feasible.")

    def make_model(self, P):
        return ReferenceGenerator(**P)
    FEEDTHROUGH = False
    PARAMETERS = (
        scalar("kind", "String", "lemniscate", "trajectory: " + ", ".join(f"'{k}'" for k in KINDS) + " [-]"),
        vector("p0", "initial point, where every kind starts and the filter starts at rest, "
                     "inertial NED frame [m]", paper.P0_LEMNISCATE),
        real("psi0", 0.0, "initial yaw, about inertial z [rad]"),
        vector("p1", "step target, inertial NED frame [m]"),
        real("t_step", 0.0, "time of the step or yaw step [s]"),
        real("psi1", 0.0, "yaw after a yaw step, end of a yaw ramp [rad]"),
        real("yaw_rate", 0.5, "yaw rate of a yaw ramp and of waypoint legs without times, > 0 [rad/s]"),
        real("t_start", 12.0, "start time of the lemniscate (81), circle, helix, yaw ramp or "
                                  "waypoints [s]"),
        real("laps", 2.0, "number of lemniscate laps of 64/3 s each [-]"),
        vector("centre", "centre of the circle or helix at its start, inertial NED frame [m]",
               (0.0, 0.0, -1.0)),
        real("radius", 1.0, "radius of the circle or helix [m]"),
        real("omega", 0.5, "angular rate of the circle or helix, positive from x towards y "
                               "(clockwise seen from above) [rad/s]"),
        real("climb_rate", 0.0, "upward speed of the helix (-z), 0 for a circle [m/s]"),
        real("turns", 1.0, "number of turns of the circle or helix [-]"),
        real("phase0", 0.0, "angle of the start point seen from the centre, about inertial z [rad]"),
        scalar("yaw_mode", "String", "fixed", "yaw on a circle or helix: 'fixed' (psi0) or 'heading' "
                                        "(along the horizontal velocity) [-]"),
        scalar("waypoints", "String", "", "waypoints 'x y z [psi]; ...' in the inertial NED frame [m], [rad]"),
        scalar("waypoint_times", "String", "", "times the waypoints are reached 't1 t2 ...'; empty: from "
                                         "speed and yaw_rate [s]"),
        real("speed", 1.0, "speed along waypoint legs without times [m/s]"),
        scalar("table_file", "String", "", "CSV file of a table trajectory, columns t, x, y, z [, psi]; "
                                     "a path or file: URI [-]"),
        scalar("governor", "Boolean", False, "slow a lemniscate, circle or helix so that "
                                       "||g e3 - p_d''|| <= T_max/m - k_margin [-]"),
        real("m", paper.M, "vehicle mass the governor assumes [kg]"),
        real("T_max", paper.T_MAX, "maximum thrust the governor assumes [N]"),
        real("g", paper.G, "gravitational acceleration the governor assumes [m/s2]"),
        real("k_margin", 1.0, "k_min (48) the governor leaves for the feedback [m/s2]"),
        real("governor_ramp", 3.0, "time over which the governor starts and stops the curve [s]"),
        real("f_n", paper.F_N, "natural frequency of the reference filter [Hz]"),
        scalar("order", "Integer", 5, "order of the reference filter, >= 5 [-]"),
        scalar("filtered", "Boolean", True, "apply the filter (false: raw analytic reference) [-]"),
        scalar("substeps", "Integer", 4, "RK4 substeps of the filter per communication step [-]"),
        scalar("lemniscate_yaw", "String", "ramp", "yaw along the lemniscate: 'ramp' (psi of (81)) or "
                                                   "'fixed' (psi0) [-]"),
    )
    OUTPUTS = (
        vector("p_d", "desired position p_d, inertial NED frame [m]"),
        vector("v_d", "desired velocity dp_d/dt, inertial NED frame [m/s]"),
        vector("a_d", "desired acceleration d2p_d/dt2, inertial NED frame [m/s2]"),
        vector("j_d", "desired jerk d3p_d/dt3, inertial NED frame [m/s3]"),
        vector("s_d", "desired snap d4p_d/dt4, inertial NED frame [m/s4]"),
        real("psi_d", 0.0, "desired yaw, about inertial z, not wrapped [rad]"),
        real("psi_d_dot", 0.0, "desired yaw rate [rad/s]"),
        real("psi_d_ddot", 0.0, "desired yaw acceleration [rad/s2]"),
    )
    assert tuple(n for port in OUTPUTS for n in port.names) == OUTPUT_NAMES

    def exit_initialization_mode(self):
        super().exit_initialization_mode()
        if self.model is not None:
            for w in self.model.warnings:
                self.log(f"{self.instance_name}: {w}", Fmi2Status.warning)

    def start(self):
        self.model.reset(self.time)
        self._publish(self.model.sample)

    def step(self, t, h):
        self._call(t, h)
        self._publish(self.model.sample)
