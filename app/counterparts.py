"""``quadfmu counterparts --out DIR [--compare]``: build the native C counterparts
(quadfmu.interop.counterparts) and, with ``--compare``, measure how they agree with quadfmu's own
models, through the FMI 2.0 interface:

* :func:`compare_attitude`: the C attitude law (CounterpartAttitude) against
  quadfmu.controllers.attitude for random admissible inputs, the same gains set in both: the
  largest difference of the torque, the error quaternion, the rate error, the integrator and the
  sign, relative to max(1, |outputs|);
* :func:`compare_plant`: the C plant (CounterpartPlant: ENU, FLU, world velocity, scalar-first
  quaternion, rotor speeds, its own Dormand-Prince integrator), fed rotor speeds by the
  conventions adapter and read back through it, against quadfmu's plant (RK4) for an open-loop
  manoeuvre: the largest difference of position, velocity, attitude quaternion and rates.

docs/swapping.md quotes these figures; tests/test_counterparts.py asserts bounds on them.
"""
from __future__ import annotations

import argparse
import math
import random
import shutil
import sys

from quadfmu import paper
from quadfmu.interop import counterparts as native
from quadfmu.orchestrator.units import fmi_callbacks

H = 0.01


class Native:
    """One instance of an FMU through fmpy, its variables by name; messages the FMU logs are kept."""

    def __init__(self, path, real=None, boolean=None, name="counterpart"):
        from fmpy import extract, read_model_description
        from fmpy.fmi2 import FMU2Slave
        self.md = read_model_description(str(path))
        self.var = {v.name: v for v in self.md.modelVariables}
        self.dir = extract(str(path))
        self.messages: list[str] = []
        self.s = FMU2Slave(guid=self.md.guid, unzipDirectory=self.dir,
                           modelIdentifier=self.md.coSimulation.modelIdentifier, instanceName=name)
        self._callbacks = fmi_callbacks(lambda status, category, message: self.messages.append(message))
        self.s.instantiate(loggingOn=True, callbacks=self._callbacks[0])
        self.s.setupExperiment(startTime=0.0)
        if real:
            self.set(real)
        if boolean:
            self.set_boolean(boolean)
        self.s.enterInitializationMode()
        self.s.exitInitializationMode()

    def set(self, values):
        self.s.setReal([self.var[k].valueReference for k in values], [float(x) for x in values.values()])

    def set_boolean(self, values):
        self.s.setBoolean([self.var[k].valueReference for k in values], [bool(x) for x in values.values()])

    def get(self, names):
        return self.s.getReal([self.var[k].valueReference for k in names])

    def close(self):
        self.s.terminate()
        self.s.freeInstance()
        shutil.rmtree(self.dir, ignore_errors=True)


def vec(name: str, n: int) -> list[str]:
    return [f"{name}[{i}]" for i in range(1, n + 1)]


def _sf(q):
    return (q[3], q[0], q[1], q[2])


ATTITUDE_INPUTS = (vec("state.q", 4) + vec("state.w", 3) + vec("attitude_ref.q_d", 4) + vec("attitude_ref.w_d", 3)
                   + vec("attitude_ref.w_d_dot", 3) + vec("coupling.K_delta", 3) + vec("coupling.K_delta_dot", 3)
                   + vec("coupling.a_d", 3) + vec("coupling.j_d", 3))
ATTITUDE_OUTPUTS = (vec("attitude_cmd.tau", 3) + vec("attitude_cmd.e_q", 4) + vec("attitude_cmd.e_w", 3)
                    + vec("attitude_cmd.q_i", 3) + ["attitude_cmd.sigma"])


def compare_attitude(fmu, conversion: str = "paper", use_integral: bool = True, samples: int = 500,
                     seed: int = 1) -> tuple[float, float]:
    """(torque, all outputs): the largest differences, relative to max(1, |outputs|), between CounterpartAttitude and
    quadfmu's BacksteppingAttitudeController over ``samples`` steps of random admissible inputs:
    q a random walk on the unit sphere, q_d anywhere (so q4e takes both signs), rates up to 3 rad/s,
    accelerations, K_delta and a_d, j_d of the loop's order; disabled for the first 20 samples (the
    sign latch (65) at the first enabled one)."""
    from quadfmu.controllers.attitude import BacksteppingAttitudeController
    from quadfmu.plant.kinematics import qnormalize
    py = BacksteppingAttitudeController(conversion=conversion, use_integral=use_integral)
    gains = {f"{k}[{i + 1}]": float(getattr(py.gains, attr)[i])
             for k, attr in (("K_w", "k_w"), ("K_q", "k_q"), ("K_i", "k_i")) for i in range(3)}
    c = Native(fmu, real=gains, boolean={"use_integral": use_integral})
    rng = random.Random(seed)

    def rv(k):
        return tuple(rng.uniform(-k, k) for _ in range(3))

    q = qnormalize(tuple(rng.gauss(0, 1) for _ in range(4)))
    worst = worst_tau = 0.0
    try:
        for k in range(samples):
            q = qnormalize(tuple(x + 0.05 * rng.gauss(0, 1) for x in q))
            q_d = qnormalize(tuple(rng.gauss(0, 1) for _ in range(4)))
            w, w_d, w_d_dot, K, K_dot, a_d, j_d = rv(3), rv(2), rv(5), rv(1), rv(1), rv(4), rv(4)
            enable = k >= 20
            c.set(dict(zip(ATTITUDE_INPUTS, (*_sf(q), *w, *_sf(q_d), *w_d, *w_d_dot, *K, *K_dot, *a_d, *j_d))))
            c.set_boolean({"enable": enable})
            c.s.doStep(k * H, H)
            got = c.get(ATTITUDE_OUTPUTS)
            ref = py.compute(q, w, q_d, w_d, w_d_dot, K, K_dot, a_d, j_d, enable)
            py.advance(H)
            want = (*ref.tau, *_sf(ref.e_q), *ref.e_w, *ref.q_i, ref.sigma)
            scale = max(1.0, max(abs(x) for x in want))
            worst = max(worst, max(abs(a - b) for a, b in zip(got, want)) / scale)
            worst_tau = max(worst_tau, max(abs(a - b) for a, b in zip(got[:3], want[:3]))
                            / max(1e-300, max(abs(x) for x in want[:3])))
    finally:
        c.close()
    return worst_tau, worst


def foreign_start(p0_ned) -> dict:
    """CounterpartPlant's r_start and q_start for quadfmu's plant at p0 (NED), level, nose north."""
    from quadfmu.plant.conventions import quaternion_to_frames, scalar_first
    q0 = scalar_first(quaternion_to_frames((0.0, 0.0, 0.0, 1.0), "ENU", "FLU"))
    r0 = (p0_ned[1], p0_ned[0], -p0_ned[2])
    return {**dict(zip(vec("r_start", 3), r0)), **dict(zip(vec("q_start", 4), q0))}


def compare_plant(fmu, seconds: float = 3.0) -> tuple[float, float]:
    """(largest state difference, height change of quadfmu's plant) over an open-loop manoeuvre from
    1 m up: T = m g (1 + 0.2 sin 2t), torques of 0.1-0.2 mN m. quadfmu's plant: RK4, 4 substeps;
    CounterpartPlant: Dormand-Prince, rtol 1e-10, fed rotor speeds and read back through the adapter."""
    from quadfmu.plant.conventions import ConventionsAdapter
    from quadfmu.plant.dynamics import QuadrotorPlant
    plant = Native(fmu, real=foreign_start((0.0, 0.0, -1.0)), boolean={"ground": False})
    ours = QuadrotorPlant(ground=False, p0=(0.0, 0.0, -1.0))
    command = ConventionsAdapter(command="from_quadfmu", actuation="rotor_speed", config="x", arm=0.18,
                                 k_f=1.0e-5, k_m=1.3e-7)
    state = ConventionsAdapter(state="to_quadfmu", world="ENU", body="FLU", quaternion="scalar_first",
                               velocity="inertial")
    outs = vec("r", 3) + vec("v", 3) + vec("q", 4) + vec("w", 3)
    m, g = paper.M, paper.G
    worst = 0.0
    try:
        for k in range(round(seconds / H)):
            t = k * H
            T = m * g * (1.0 + 0.2 * math.sin(2.0 * t))
            tau = (2e-4 * math.sin(3.0 * t), 1.5e-4 * math.cos(2.5 * t), 1e-4 * math.sin(1.7 * t))
            cmd = command.compute(in_T=T, in_tau=tau)
            if cmd.clipped:
                raise RuntimeError(f"a rotor was asked to pull at t = {t:.2f} s")
            plant.set(dict(zip(vec("omega", 4), cmd.out_omega)))
            plant.s.doStep(t, H)
            ours.step(H, T, tau)
            y = plant.get(outs)
            o = state.compute(in_p=y[0:3], in_v=y[3:6], in_q=y[6:10], in_w=y[10:13])
            for a, b in ((o.out_p, ours.p), (o.out_v, ours.v), (o.out_q, ours.q), (o.out_w, ours.w)):
                worst = max(worst, max(abs(x - z) for x, z in zip(a, b)))
    finally:
        plant.close()
    return worst, abs(ours.p[2] + 1.0)


def configure(p: argparse.ArgumentParser) -> None:
    native.configure(p)
    p.add_argument("--compare", action="store_true",
                   help="then compare them with quadfmu's attitude law and plant (the figures of "
                        "docs/swapping.md)")


def command(args: argparse.Namespace) -> int:
    rc = native.command(args)
    if rc != 0 or not args.compare:
        return rc
    built = {n: args.out / f"{n}.fmu" for n in native.COUNTERPARTS}
    if "CounterpartAttitude" in (args.names or native.COUNTERPARTS):
        for conversion, integral in (("paper", True), ("exact", True), ("paper", False)):
            d_tau, d = compare_attitude(built["CounterpartAttitude"], conversion, integral)
            print(f"CounterpartAttitude against controllers/attitude.py, 500 random samples, conversion "
                  f"{conversion!r}, integral {'on' if integral else 'off'}: torque {d_tau:.2g} of |tau|, every "
                  f"output {d:.2g} of max(1, |outputs|)")
    if "CounterpartPlant" in (args.names or native.COUNTERPARTS):
        d, dz = compare_plant(built["CounterpartPlant"])
        print(f"CounterpartPlant through QuadConventions against QuadPlant, 3 s open loop ({dz:.2f} m of climb): "
              f"largest difference of p, v, q, w {d:.2g}")
    return 0


if __name__ == "__main__":   # pragma: no cover
    p = argparse.ArgumentParser(prog="python -m quadfmu.counterparts")
    configure(p)
    sys.exit(command(p.parse_args()))
