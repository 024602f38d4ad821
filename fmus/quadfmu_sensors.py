"""FMU adapter of the sensors between the plant and the controllers (quadfmu.plant.sensors)."""
import math

from quadfmu.fmus.ports import quaternion, real, renamed, scalar, vector
from quadfmu.fmus.slave import QuadfmuSlave
from quadfmu.plant.sensors import DEFAULTS
from quadfmu.plant.sensors import QuadSensors as SensorModel
from quadfmu.plant.validation import ParameterError


class QuadSensors(QuadfmuSlave):
    DESCRIPTION = ("Motion capture and gyro between the plant and the controllers: position and attitude "
                   "with white noise, a latency in samples and optional dropouts; angular rate with noise "
                   "and a constant bias; velocity estimated from the measured position by a filtered "
                   "difference. Pseudo-random with a seed; the generator is part of the FMU state.")

    def make_model(self, P):
        h = P.pop("h")
        if not (math.isfinite(h) and h > 0.0):
            raise ParameterError("h", f"must be a finite number > 0, got {h}")
        span = self._stop - self.time if self._stop is not None else 0.0
        run_samples = int(math.floor(span / h + 1e-9)) + 1 if span > 0.0 else 0
        return SensorModel(**P, run_samples=run_samples)
    FEEDTHROUGH = True
    PARAMETERS = (
        real("sigma_p", DEFAULTS["sigma_p"], "position noise, standard deviation per axis, >= 0 [m]"),
        real("sigma_att", DEFAULTS["sigma_att"], "attitude noise, standard deviation of the rotation "
                                                 "angle per body axis, >= 0 [rad]"),
        scalar("latency", "Integer", DEFAULTS["latency"], "motion-capture latency, whole samples, >= 0 "
                                                          "and shorter than the run [-]"),
        real("dropout", DEFAULTS["dropout"], "probability that a motion-capture sample is lost (the last "
                                             "one is held), in [0, 1) [-]"),
        real("sigma_w", DEFAULTS["sigma_w"], "gyro noise, standard deviation per axis, >= 0 [rad/s]"),
        vector("gyro_bias", "constant gyro bias [rad/s], body frame", DEFAULTS["gyro_bias"]),
        scalar("gyro_latency", "Integer", DEFAULTS["gyro_latency"], "gyro latency, whole samples, >= 0 [-]"),
        scalar("velocity", "String", DEFAULTS["velocity"],
               "velocity source: 'estimate' (filtered difference of the measured position) or 'true' "
               "(the plant's, delayed with the motion capture) [-]"),
        real("v_cutoff", DEFAULTS["v_cutoff"], "cutoff of the velocity estimate's first-order low-pass, "
                                               ">= 0; 0: unfiltered difference [Hz]"),
        real("seed", float(DEFAULTS["seed"]), "seed of the pseudo-random generator, a whole number >= 0 [-]"),
        real("h", 0.01, "sample period of the loop, > 0: with the stop time it bounds the latencies [s]"),
    )
    assert {p.name for p in PARAMETERS} - {"h"} == set(DEFAULTS)
    INPUTS = (
        vector("p", "true position, inertial NED frame [m]"),
        vector("v", "true linear velocity, body frame [m/s]"),
        quaternion("q", "true attitude quaternion body to inertial, scalar last [1]"),
        vector("w", "true angular velocity, body frame [rad/s]"),
    )
    OUTPUTS = (
        renamed(vector("p", "measured position, inertial NED frame [m]"), "meas_"),
        renamed(vector("v", "estimated linear velocity, body frame of the measured attitude [m/s]"), "meas_"),
        renamed(quaternion("q", "measured attitude quaternion body to inertial, scalar last [1]"), "meas_"),
        renamed(vector("w", "measured angular velocity, body frame [rad/s]"), "meas_"),
        real("dropped", 0.0, "number of motion-capture samples lost so far [-]"),
    )

    def __init__(self, **kwargs):
        super().__init__(**kwargs)
        self._stop = None

    def setup_experiment(self, start_time, stop_time=None, tolerance=None):
        super().setup_experiment(start_time, stop_time, tolerance)
        self._stop = None if stop_time is None else float(stop_time)

    def compute(self):
        self._call(self.time, 0.0)
        self._publish(self.model)
