"""The conventions adapter (quadfmu.plant.conventions, the QuadConventions FMU): identities of the
frame, quaternion, attitude, velocity and actuation conversions for random admissible inputs,
and the same through the FMU."""
from __future__ import annotations

import itertools
import math
import random

import pytest

from quadfmu.plant import conventions as cv
from quadfmu.plant.kinematics import cross, qmul, qnormalize, rotation
from quadfmu.plant.rotors import RotorSet

RNG = random.Random(2028)
N = 300


def rand_q(rng=RNG):
    return qnormalize(tuple(rng.gauss(0.0, 1.0) for _ in range(4)))


def rand_v(rng=RNG, scale=3.0):
    return tuple(rng.uniform(-scale, scale) for _ in range(3))


def close(a, b, tol=1e-13):
    return max(abs(x - y) for x, y in zip(a, b)) <= tol


def mat_close(A, B, tol=1e-13):
    return close(cv.flat(A), cv.flat(B), tol)


def det(A):
    return (A[0][0] * (A[1][1] * A[2][2] - A[1][2] * A[2][1]) - A[0][1] * (A[1][0] * A[2][2] - A[1][2] * A[2][0])
            + A[0][2] * (A[1][0] * A[2][1] - A[1][1] * A[2][0]))


def transpose(A):
    return tuple(tuple(A[j][i] for j in range(3)) for i in range(3))


def matmul(A, B):
    return tuple(tuple(sum(A[i][k] * B[k][j] for k in range(3)) for j in range(3)) for i in range(3))


I3 = ((1.0, 0.0, 0.0), (0.0, 1.0, 0.0), (0.0, 0.0, 1.0))
FRAMES = list(itertools.product(cv.WORLD_FRAMES, cv.BODY_FRAMES))


# ------------------------------------------------------------------------------- frames


def test_ned_enu_and_frd_flu_twice_are_the_identity_and_keep_lengths():
    for _ in range(N):
        v = rand_v()
        assert cv.ned_enu(cv.ned_enu(v)) == v and cv.frd_flu(cv.frd_flu(v)) == v
        assert math.isclose(sum(x * x for x in cv.ned_enu(v)), sum(x * x for x in v), rel_tol=1e-15)


def test_the_frames_as_the_physics_defines_them():
    """North (NED x) is ENU y, down is -up; the nose (x) is the same in FRD and FLU, right is -left."""
    assert cv.ned_enu((1.0, 0.0, 0.0)) == (0.0, 1.0, 0.0)
    assert cv.ned_enu((0.0, 1.0, 0.0)) == (1.0, 0.0, 0.0)
    assert cv.ned_enu((0.0, 0.0, 1.0)) == (0.0, 0.0, -1.0)
    assert cv.frd_flu((0.0, 1.0, 0.0)) == (0.0, -1.0, 0.0)
    # a handedness check: M and C are rotations (right-handed frames stay right-handed)
    for _ in range(N):
        a, b = rand_v(), rand_v()
        assert close(cv.ned_enu(cross(a, b)), cross(cv.ned_enu(a), cv.ned_enu(b)), 1e-12)
        assert close(cv.frd_flu(cross(a, b)), cross(cv.frd_flu(a), cv.frd_flu(b)), 1e-12)


@pytest.mark.parametrize("world, body", FRAMES)
def test_rotation_matrices_in_every_frame_pair_are_orthogonal_and_agree_with_the_quaternions(world, body):
    """R_f = M_W R C_B is a rotation (R_f^T R_f = I, det +1), it is R(q_W (x) q (x) q_B), it maps a
    body vector in the foreign body frame to the same world vector in the foreign world frame,
    and the quaternion map inverts exactly."""
    for _ in range(N):
        q = rand_q()
        R = rotation(q)
        Rf = cv.matrix_to_frames(R, world, body)
        assert mat_close(matmul(transpose(Rf), Rf), I3, 1e-14) and abs(det(Rf) - 1.0) < 1e-14
        qf = cv.quaternion_to_frames(q, world, body)
        assert mat_close(rotation(qf), Rf, 1e-14)
        u = rand_v()
        lhs = cv.world_vector(tuple(sum(R[i][k] * u[k] for k in range(3)) for i in range(3)), world)
        ub = cv.body_vector(u, body)
        assert close(lhs, tuple(sum(Rf[i][k] * ub[k] for k in range(3)) for i in range(3)), 1e-13)
        assert close(cv.quaternion_from_frames(qf, world, body), q, 1e-15)
        assert mat_close(cv.matrix_to_frames(Rf, world, body), R, 0.0)      # an involution


def test_level_heading_north_is_yaw_pi_over_2_in_enu():
    """A level vehicle nosing north has NED yaw 0; in ENU/FLU its nose points along y (north),
    yaw +pi/2 from east; a yaw psi (clockwise from north) is pi/2 - psi anticlockwise from east."""
    for psi in (0.0, 0.3, -1.2, 2.9):
        q = (0.0, 0.0, math.sin(psi / 2), math.cos(psi / 2))
        phi, theta, yaw = cv.euler_from_matrix(rotation(cv.quaternion_to_frames(q, "ENU", "FLU")))
        assert abs(phi) < 1e-15 and abs(theta) < 1e-15
        assert abs(math.remainder(yaw - (math.pi / 2 - psi), 2 * math.pi)) < 1e-14


# ------------------------------------------------------------------------------- attitude


def test_quaternion_orders_round_trip():
    for _ in range(N):
        q = rand_q()
        assert cv.scalar_last(cv.scalar_first(q)) == q
        assert cv.scalar_first(q)[0] == q[3]
        for order in cv.QUATERNION_ORDERS:
            assert cv.read_quaternion(cv.order_quaternion(q, order), order) == q


def test_matrix_and_euler_round_trips_and_the_hemisphere():
    for _ in range(N):
        q = rand_q()
        R = rotation(q)
        # matrix -> quaternion gives q or -q: with q as the hint exactly q, without it q4 >= 0
        assert close(cv.quaternion_from_matrix(R, hint=q), q, 1e-14)
        q0 = cv.quaternion_from_matrix(R)
        assert q0[3] >= 0.0 and mat_close(rotation(q0), R, 1e-14)
        # Euler angles: R = Rz Ry Rx, in range, and back
        phi, theta, psi = e = cv.euler_from_matrix(R)
        assert -math.pi <= phi <= math.pi and -math.pi / 2 <= theta <= math.pi / 2 and -math.pi <= psi <= math.pi
        assert mat_close(cv.matrix_from_euler(*e), R, 1e-14)
        assert close(cv.quaternion_from_euler(*e, hint=q), q, 1e-14)
        # the Euler quaternion is the product of the three elementary rotations
        qz = (0.0, 0.0, math.sin(psi / 2), math.cos(psi / 2))
        qy = (0.0, math.sin(theta / 2), 0.0, math.cos(theta / 2))
        qx = (math.sin(phi / 2), 0.0, 0.0, math.cos(phi / 2))
        prod = qmul(qmul(qz, qy), qx)
        assert close(cv.quaternion_from_euler(*e, hint=prod), prod, 1e-15)


def test_a_stream_of_euler_angles_gives_a_continuous_quaternion_through_a_yaw_wrap():
    """Yaw ramps through +-pi (the Euler angle jumps by 2 pi, the half-angle quaternion would flip
    sign): the adapter's quaternions stay within one step's rotation of each other."""
    a = cv.ConventionsAdapter(attitude="euler", world="ENU", body="FLU")
    prev = None
    for k in range(400):
        psi = math.remainder(0.05 * k, 2 * math.pi)
        out = a.compute(in_euler=(0.1 * math.sin(0.1 * k), 0.05, psi))
        if prev is not None:
            assert max(abs(x - y) for x, y in zip(out.out_q, prev)) < 0.05
        prev = out.out_q
        a.advance(0.01)


# ------------------------------------------------------------------------------- velocity


@pytest.mark.parametrize("world, body", FRAMES)
def test_body_and_world_velocity_round_trip_and_keep_the_speed(world, body):
    for _ in range(N):
        q, v = rand_q(), rand_v()
        vw = cv.velocity_to_world(v, q)
        assert close(cv.velocity_to_body(vw, q), v, 1e-14)
        assert math.isclose(math.dist(vw, (0, 0, 0)), math.dist(v, (0, 0, 0)), rel_tol=1e-14)


# ------------------------------------------------------------------------------- actuation


@pytest.mark.parametrize("config", ["x", "plus"])
def test_the_mixer_inverse_and_rotor_speeds(config):
    r = cv.Rotors(config=config, arm=0.2, kappa=0.015, k_f=2e-6, k_m=3e-8, actuation="rotor_speed")
    assert math.isclose(r.kappa, 3e-8 / 2e-6)
    for _ in range(N):
        T, tau = RNG.uniform(0.0, 10.0), rand_v(scale=0.1)
        f = r.thrusts(T, tau)
        T2, tau2 = r.mix(f)
        assert abs(T2 - T) < 1e-13 and close(tau2, tau, 1e-14)
        omega, clipped = r.speeds(f)
        assert clipped == sum(x < 0 for x in f)
        if not clipped:
            assert close(r.thrusts_of_speeds(omega), f, 1e-12)


def test_the_mixer_is_quadrotors():
    """The adapter's rotor thrusts are QuadRotors' for the same layout (an ideal RotorSet passes
    the command through its own inverse mixer)."""
    for config in ("x", "plus"):
        r = cv.Rotors(config=config, arm=0.18, kappa=0.013)
        rs = RotorSet(config=config, arm=0.18, kappa=0.013, t_motor=0.0, pwm_levels=0, f_max=0.0)
        for _ in range(50):
            T, tau = RNG.uniform(2.0, 8.0), rand_v(scale=0.02)
            assert close(r.thrusts(T, tau), rs.unmix(T, tau), 1e-12)


def test_hover_rotor_speeds_carry_m_g():
    """T = m g, tau = 0: four equal rotor speeds sqrt(m g / (4 k_f)), whose thrusts sum to m g and
    whose drag torques cancel."""
    m, g, k_f, k_m = 0.55, 9.81, 1.0e-5, 1.3e-7
    for config in ("x", "plus"):
        a = cv.ConventionsAdapter(command="from_quadfmu", actuation="rotor_speed", config=config, k_f=k_f, k_m=k_m)
        out = a.compute(in_T=m * g, in_tau=(0.0, 0.0, 0.0))
        w_h = math.sqrt(m * g / (4 * k_f))
        assert close(out.out_omega, (w_h,) * 4, 1e-10) and out.clipped == 0
        assert math.isclose(sum(k_f * w * w for w in out.out_omega), m * g, rel_tol=1e-14)
        assert abs(sum(s * k_m * w * w for s, w in zip((1, -1, 1, -1), out.out_omega))) < 1e-15


def test_a_rotor_asked_to_pull_gets_speed_zero_and_is_counted():
    a = cv.ConventionsAdapter(actuation="rotor_speed")
    out = a.compute(in_T=0.1, in_tau=(0.2, 0.0, 0.0))
    assert out.clipped == 2 and sum(w == 0.0 for w in out.out_omega) == 2


# ------------------------------------------------------------------------------- the adapter


SETTINGS = [dict(world=w, body=b, quaternion=o, attitude=a, velocity=v)
            for w, b, o, a, v in itertools.product(cv.WORLD_FRAMES, cv.BODY_FRAMES, cv.QUATERNION_ORDERS,
                                                   cv.ATTITUDES, cv.VELOCITIES)]


def _foreign_input(out, attitude):
    """The to_quadfmu inputs from a from_quadfmu sample (the foreign side it produced)."""
    kw = dict(in_p=out.out_p, in_v=out.out_v, in_w=out.out_w)
    kw[{"quaternion": "in_q", "euler": "in_euler", "matrix": "in_R"}[attitude]] = \
        {"quaternion": out.out_q, "euler": out.out_euler, "matrix": out.out_R}[attitude]
    return kw


@pytest.mark.parametrize("settings", SETTINGS, ids=lambda s: "-".join(s.values()))
def test_state_from_quadfmu_and_back_is_the_identity(settings):
    """quadfmu's state -> the foreign conventions -> quadfmu's: the same p, v, w and attitude for
    random states. From a quaternion the same q; from Euler angles or a matrix the sign of q is
    not in the data: the first sample has q4 >= 0, and every later one keeps that sample's sign."""
    there = cv.ConventionsAdapter(state="from_quadfmu", **settings)
    back = cv.ConventionsAdapter(state="to_quadfmu", **settings)
    rng = random.Random(7)
    q = rand_q(rng)
    sign = None
    for _ in range(60):
        # a random walk of the attitude, so that the hint of the last sample is close
        q = qnormalize(tuple(x + 0.05 * rng.gauss(0.0, 1.0) for x in q))
        p, v, w = rand_v(rng, 10.0), rand_v(rng), rand_v(rng, 5.0)
        out = there.compute(in_p=p, in_v=v, in_q=q, in_w=w)
        res = back.compute(**_foreign_input(out, settings["attitude"]))
        back.advance(0.01)
        tol = 1e-12
        assert close(res.out_p, p, tol) and close(res.out_v, v, tol) and close(res.out_w, w, tol)
        if sign is None:
            sign = 1.0 if settings["attitude"] == "quaternion" or q[3] >= 0.0 else -1.0
        assert close(res.out_q, tuple(sign * x for x in q), tol)
        assert mat_close(cv.unflat(res.out_R), rotation(q), tol)


@pytest.mark.parametrize("body", cv.BODY_FRAMES)
@pytest.mark.parametrize("actuation", cv.ACTUATIONS)
def test_command_from_quadfmu_and_back_is_the_identity(actuation, body):
    kw = dict(config="x", arm=0.17, kappa=0.012, k_f=1.0e-5, k_m=1.3e-7, body=body, actuation=actuation)
    there = cv.ConventionsAdapter(command="from_quadfmu", **kw)
    back = cv.ConventionsAdapter(command="to_quadfmu", **kw)
    rng = random.Random(11)
    for _ in range(N):
        # admissible: every rotor thrust >= 0 (around hover, torques of a few centi-N m)
        T, tau = rng.uniform(3.0, 8.0), (rng.uniform(-0.05, 0.05), rng.uniform(-0.05, 0.05),
                                         rng.uniform(-0.005, 0.005))
        out = there.compute(in_T=T, in_tau=tau)
        assert out.clipped == 0
        res = back.compute(in_T=out.out_T, in_tau=out.out_tau, in_f=out.out_f, in_omega=out.out_omega)
        assert abs(res.out_T - T) < 1e-12 and close(res.out_tau, tau, 1e-13)


def test_the_adapter_state_restores_the_sign_reference():
    a = cv.ConventionsAdapter(attitude="matrix")
    R = cv.flat(rotation(rand_q()))
    a.compute(in_R=R)
    a.advance(0.01)
    s = a.state()
    b = cv.ConventionsAdapter(attitude="matrix")
    b.set_state(s)
    q = rand_q()
    assert b.compute(in_R=cv.flat(rotation(q))).out_q == a.compute(in_R=cv.flat(rotation(q))).out_q


def test_invalid_settings_name_the_parameter():
    from quadfmu.plant.validation import ParameterError
    for key, bad in (("world", "NWU"), ("body", "RFU"), ("quaternion", "wxyz"), ("attitude", "rodrigues"),
                     ("velocity", "wind"), ("actuation", "pwm"), ("state", "both"), ("k_f", -1.0)):
        with pytest.raises(ParameterError) as e:
            cv.ConventionsAdapter(**{key: bad})
        assert e.value.name == key


# ------------------------------------------------------------------------------- through the FMU


class _Slave:
    """One instance of an FMU through fmpy, variables by name."""

    def __init__(self, path, name, real=None, strings=None):
        from fmpy import extract, read_model_description
        from fmpy.fmi2 import FMU2Slave
        self.md = read_model_description(str(path))
        self.vr = {v.name: v.valueReference for v in self.md.modelVariables}
        self.dir = extract(str(path))
        self.s = FMU2Slave(guid=self.md.guid, unzipDirectory=self.dir,
                           modelIdentifier=self.md.coSimulation.modelIdentifier, instanceName=name)
        self.s.instantiate()
        self.s.setupExperiment(startTime=0.0)
        if strings:
            self.s.setString([self.vr[k] for k in strings], list(strings.values()))
        if real:
            self.set(real)
        self.s.enterInitializationMode()
        self.s.exitInitializationMode()

    def set(self, values):
        self.s.setReal([self.vr[k] for k in values], [float(x) for x in values.values()])

    def get(self, names):
        return self.s.getReal([self.vr[k] for k in names])

    def close(self):
        import shutil
        self.s.terminate()
        self.s.freeInstance()
        shutil.rmtree(self.dir, ignore_errors=True)


def _names(prefix, port):
    from quadfmu.fmus.quadfmu_conventions import QuadConventions
    table = {p.name: p for p in QuadConventions.INPUTS + QuadConventions.OUTPUTS}
    return list(table[prefix + port].names)


FOREIGN = {"world": "ENU", "body": "FLU", "quaternion": "scalar_first", "velocity": "inertial",
           "actuation": "rotor_speed", "config": "plus"}


def test_through_the_fmu_a_state_and_a_command_go_there_and_back(quad_fmus):
    """Two QuadConventions instances, quadfmu's -> ENU/FLU, scalar first, world velocity, rotor
    speeds ('from_quadfmu' on the state path, as a foreign controller would read it) and back
    ('to_quadfmu'): the state and the command come back, through fmi2DoStep, for random samples."""
    fmu = quad_fmus["QuadConventions"]
    there = _Slave(fmu, "there", strings=dict(FOREIGN, state="from_quadfmu", command="from_quadfmu"))
    back = _Slave(fmu, "back", strings=dict(FOREIGN, state="to_quadfmu", command="to_quadfmu"))
    rng = random.Random(5)
    ours_state = _names("in_", "p") + _names("in_", "v") + _names("in_", "q") + _names("in_", "w")
    try:
        for k in range(40):
            q, p, v, w = rand_q(rng), rand_v(rng, 5.0), rand_v(rng), rand_v(rng)
            T = rng.uniform(3.0, 8.0)
            tau = (rng.uniform(-0.05, 0.05), rng.uniform(-0.05, 0.05), rng.uniform(-0.005, 0.005))
            there.set(dict(zip(ours_state, (*p, *v, *q, *w))))
            there.set(dict(zip(["in_T"] + _names("in_", "tau"), (T, *tau))))
            there.s.doStep(k * 0.01, 0.01)
            for port in ("p", "v", "q", "w", "omega"):
                back.set(dict(zip(_names("in_", port), there.get(_names("out_", port)))))
            back.s.doStep(k * 0.01, 0.01)
            got = back.get(_names("out_", "p") + _names("out_", "v") + _names("out_", "q") + _names("out_", "w"))
            assert close(got, (*p, *v, *q, *w), 1e-12)
            Tb, *taub = back.get(["out_T"] + _names("out_", "tau"))
            assert abs(Tb - T) < 1e-12 and close(taub, tau, 1e-13)
    finally:
        there.close()
        back.close()


def test_through_the_fmu_hover_speeds(quad_fmus):
    m, g, k_f = 0.55, 9.81, 1.0e-5
    a = _Slave(quad_fmus["QuadConventions"], "hover", strings={"actuation": "rotor_speed"}, real={"k_f": k_f})
    try:
        a.set({"in_T": m * g})
        a.s.doStep(0.0, 0.01)
        assert close(a.get(_names("out_", "omega")), (math.sqrt(m * g / (4 * k_f)),) * 4, 1e-10)
    finally:
        a.close()


def test_the_model_description_lists_each_path_s_dependencies(quad_fmus):
    """The state outputs depend on the state inputs only, the command outputs on the command inputs
    only (FMI 2.0 ModelStructure/Outputs), so that one adapter in both paths of a loop is no
    algebraic loop."""
    from fmpy import read_model_description
    md = read_model_description(str(quad_fmus["QuadConventions"]))
    state_in = set(_names("in_", "p") + _names("in_", "v") + _names("in_", "q") + _names("in_", "euler")
                   + _names("in_", "R") + _names("in_", "w"))
    command_in = set(["in_T"] + _names("in_", "tau") + _names("in_", "f") + _names("in_", "omega"))
    for u in md.outputs:
        deps = {d.name for d in u.dependencies}
        if u.variable.name[len("out_"):].split("_")[0] in ("p", "v", "q", "phi", "theta", "psi", "R", "w"):
            assert deps == state_in, u.variable.name
        else:
            assert deps == command_in, u.variable.name


def test_euler_angles_in_enu_flu_are_roll_minus_pitch_and_pi_over_2_minus_yaw():
    """M = Rz(pi/2) C, so M Rz(psi) Ry(theta) Rx(phi) C = Rz(pi/2 - psi) Ry(-theta) Rx(phi): the map
    `quadfmu slot` writes for a yaw in ENU (psi_ENU = pi/2 - psi_NED, its rates negated)."""
    for _ in range(N):
        R = rotation(rand_q())
        phi, theta, psi = cv.euler_from_matrix(R)
        if abs(abs(theta) - math.pi / 2) < 1e-3:
            continue                              # gimbal lock: roll and yaw are not separate there
        f_phi, f_theta, f_psi = cv.euler_from_matrix(cv.matrix_to_frames(R, "ENU", "FLU"))
        assert abs(f_phi - phi) < 1e-12 and abs(f_theta + theta) < 1e-12
        assert abs(math.remainder(f_psi - (math.pi / 2 - psi), 2 * math.pi)) < 1e-12


@pytest.mark.slow
def test_the_lemniscate_through_adapters_there_and_back_is_the_lemniscate(quad_classes):
    """scenarios/lemniscate-conventions.toml: the plant's state to ENU/FLU, scalar first, world velocity
    and back, the command to rotor speeds and back, under Gauss-Seidel: every criterion passes, and
    the flight is lemniscate-split's to the rounding of the conversions (1e-12 m)."""
    import numpy as np
    from pathlib import Path
    from quadfmu.orchestrator import run_scenario
    root = Path(__file__).resolve().parent.parent / "scenarios"
    a = run_scenario(root / "lemniscate-conventions.toml", resolver=quad_classes, in_process=True, plots=False)
    b = run_scenario(root / "lemniscate-split.toml", resolver=quad_classes, in_process=True, plots=False)
    assert a.passed, [(c.name, c.value) for c in a.criteria if not c.passed]
    d = max(np.abs(a.signal(f"plant.p_{c}") - b.signal(f"plant.p_{c}")).max() for c in "xyz")
    print(f"lemniscate through the adapters against the lemniscate: largest |p - p_lemniscate| {d:.3g} m")
    assert d < 1e-12


def test_inputs_not_set_yet_give_the_identity_attitude_not_an_error():
    """A master may initialize the adapter before the model that feeds it (the FMU Container does):
    all-zero inputs give level, at rest, in either direction."""
    for state in cv.DIRECTIONS:
        for attitude in cv.ATTITUDES:
            out = cv.ConventionsAdapter(state=state, attitude=attitude, world="ENU", body="FLU",
                                        quaternion="scalar_first").compute(
                in_q=(0.0, 0.0, 0.0, 0.0), in_R=(0.0,) * 9)
            assert abs(sum(x * x for x in out.out_q) - 1.0) < 1e-15
