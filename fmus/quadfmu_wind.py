"""FMU adapter of the wind and bias disturbance for the plant's input b (quadfmu.plant.wind)."""
from quadfmu.fmus.ports import real, scalar, vector
from quadfmu.fmus.slave import QuadfmuSlave
from quadfmu.plant.wind import DEFAULTS, Wind, parse_steps


class QuadWind(QuadfmuSlave):
    DESCRIPTION = ("Time-varying acceleration disturbance for the plant's bias input b: a constant, steps, "
                   "and a mean wind with first-order Dryden gusts (MIL-F-8785C form) through linear drag. "
                   "Pseudo-random with a seed; the generator is part of the FMU state.")

    def make_model(self, P):
        times, values = parse_steps(P.pop("steps"), "steps")
        return Wind(**P, step_times=times, step_values=values, t0=self.time)
    FEEDTHROUGH = False
    PARAMETERS = (
        vector("b0", "constant acceleration bias before the first step, inertial NED frame [m/s2]",
               DEFAULTS["b0"]),
        scalar("steps", "String", "", "steps of the bias 't bx by bz; ...', from time t on [s], [m/s2], "
                                      "inertial NED frame; empty: none [-]"),
        vector("u_mean", "mean wind, inertial NED frame [m/s]", DEFAULTS["u_mean"]),
        vector("sigma_gust", "gust intensity per inertial axis, >= 0; 0: no gusts [m/s]",
               DEFAULTS["sigma_gust"]),
        vector("L_gust", "gust length scale per inertial axis, > 0 [m]", DEFAULTS["L_gust"]),
        real("airspeed", DEFAULTS["airspeed"], "speed through the turbulence for the gusts' correlation "
                                               "time L/V, >= 0; 0: |u_mean| [m/s]"),
        vector("k_drag", "linear drag per unit mass that turns the wind into acceleration, >= 0 [1/s], "
                         "inertial NED frame", DEFAULTS["k_drag"]),
        real("seed", float(DEFAULTS["seed"]), "seed of the pseudo-random generator, a whole number >= 0 [-]"),
    )
    OUTPUTS = (
        vector("b", "acceleration disturbance for the plant, inertial NED frame [m/s2]"),
        vector("u", "wind velocity, mean plus gust, inertial NED frame [m/s]"),
    )
