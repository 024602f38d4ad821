"""FMU adapter of the four rotors between the controllers and the plant (quadfmu.plant.rotors)."""
from pythonfmu.enums import Fmi2Status

from quadfmu.fmus.ports import Port, quad, real, renamed, scalar, vector
from quadfmu.fmus.slave import QuadfmuSlave
from quadfmu.plant.rotors import CONFIGS, DEFAULTS, PWM_LAWS, RotorSet


class QuadRotors(QuadfmuSlave):
    DESCRIPTION = ("Four rotors of a plus or X quadrotor: the commanded thrust T and torques tau through "
                   "the inverse mixer to rotor thrusts, per-rotor limits, optional PWM quantisation, an "
                   "exact first-order motor lag, and the realised T and tau (the mean over the step) "
                   "back through the mixer; the identity with no lag, no quantisation and wide limits.")

    def make_model(self, P):
        return RotorSet(**P)
    FEEDTHROUGH = True
    PARAMETERS = (
        scalar("config", "String", DEFAULTS["config"],
               "rotor layout: " + ", ".join(f"'{c}'" for c in CONFIGS) + " (rotor 1 front-left for 'x', "
               "front for 'plus'; 1 and 3 clockwise seen from above) [-]"),
        real("arm", DEFAULTS["arm"], "arm length, centre of mass to each rotor axis, > 0 [m]"),
        real("kappa", DEFAULTS["kappa"], "yaw torque per unit rotor thrust, > 0 [m]"),
        real("t_motor", DEFAULTS["t_motor"], "motor time constant of the first-order lag, >= 0; 0: no lag [s]"),
        real("f_min", DEFAULTS["f_min"], "smallest rotor thrust, >= 0 [N]"),
        real("f_max", DEFAULTS["f_max"], "largest rotor thrust, > f_min; 0: no upper limit [N]"),
        scalar("pwm_levels", "Integer", DEFAULTS["pwm_levels"],
               "PWM levels per motor between f_min and f_max, >= 2; 0: no quantisation [-]"),
        scalar("pwm_law", "String", DEFAULTS["pwm_law"],
               "thrust of a PWM level: " + ", ".join(f"'{c}'" for c in PWM_LAWS) + " in the duty cycle [-]"),
        real("h", DEFAULTS["h"], "sample period over which a command is held (the loop's step size), > 0 [s]"),
        quad("f0", "initial rotor thrust, within [f_min, f_max] [N]"),
    )
    INPUTS = (
        real("T", 0.0, "commanded total thrust along body -z [N]"),
        vector("tau", "commanded torque [N m], body frame"),
    )
    OUTPUTS = (
        renamed(real("T", 0.0, "realised total thrust along body -z, mean over the step [N]"), "applied_"),
        renamed(vector("tau", "realised torque, mean over the step [N m], body frame"), "applied_"),
        Port("f_mean", "Real", quad("f", "rotor thrust along body -z, mean over the step [N]").variables,
             "vector"),
        real("clipped", 0.0, "number of samples so far in which a rotor command was clipped to "
                             "[f_min, f_max] [-]"),
    )

    def compute(self):
        self._call(self.time, 0.0)
        self._publish(self.model)

    def commit(self, h):
        # the outputs of a sample are computed before the host says how long it is held
        # (a get may precede doStep), so they assume the parameter h; say so once if it differs
        m = self.model
        if abs(h - m.h) > 1e-9 * m.h and not getattr(self, "_h_warned", False):
            self._h_warned = True
            self.log(f"{self.instance_name}: communication step {h:.6g} s differs from the parameter "
                     f"h = {m.h:.6g} s: the realised T and tau are the means over h, the lag advances "
                     "by the step (set h to the step size)", Fmi2Status.warning)
        super().commit(h)

    def _initialize(self, report):
        self._h_warned = False
        super()._initialize(report)
