"""The contract of every slot of quadfmu's loop, as data: what an FMU must offer to take the
place of quadfmu's plant, position controller, attitude controller, combined controller,
reference or flight sequencer.

A slot is a place in the loop: the FMUs around it send it some signals and read others. Its
contract lists every input and output with quadfmu's variable names, type, unit, frame and
convention (read from the port tables of quadfmu's own FMUs in this folder, so the contract
and the FMUs cannot drift apart; they are imported when the contracts are first asked for, so
that importing this module loads no model), whether it is required, the other names a foreign model
commonly gives it (the matcher of ``quadfmu slot`` uses them), the conversion of the
conventions adapter (QuadConventions) that can supply it in another representation, and
the step the slot expects: whether its outputs have direct feedthrough and how they are
sampled.

Required means: the loop cannot fly without it. An input is required when a controller of
that slot cannot do its job without the signal (a position controller must read the
position); an output is required when the FMUs downstream read it and have no use for
its start value (the plant needs a torque). An optional input may be left out by a
counterpart (its controller does not use it); an optional output may be missing (the FMUs
that read it keep their input's start value, and a criterion that reads it has nothing to
evaluate).

``python -m quadfmu.report.slots`` writes one page per slot (docs/slots/); a test keeps
them current. This module is a tool of the project (like the builder): no FMU carries it.
"""
from __future__ import annotations

import re
from dataclasses import dataclass, field, replace

from .ports import Port

#: quadfmu's conventions, the defaults of every frame and order below
WORLD = "world NED (x north, y east, z down)"
BODY = "body FRD (x forward, y right, z down)"
QUAT = "scalar last (q_1, q_2, q_3 vector part, q_4 scalar), body FRD to world NED, Hamilton product"
EULER = "Z-Y-X Euler angles of R(q), NED/FRD: R = Rz(psi) Ry(theta) Rx(phi)"


@dataclass(frozen=True)
class SlotPort:
    """One signal of a slot: a port of quadfmu's FMUs (a model argument or result) and the
    scalar FMI variables that carry it."""
    name: str                          # the port, as in the slaves' tables (p, q_d, T, mode)
    causality: str                     # input | output, of the FMU in the slot
    type: str                          # Real | Integer | Boolean
    variables: tuple[str, ...]         # quadfmu's FMI variable names (p_x, p_y, p_z)
    unit: str
    frame: str                         # "" where no frame applies
    convention: str                    # signs, order, range: what a counterpart must match
    required: bool
    description: str                   # quadfmu's description of the port
    aliases: tuple[str, ...] = ()      # other names of the whole signal: r, pos, position
    components: tuple[tuple[str, ...], ...] = ()   # names of its scalars: ("x", "y", "z")
    #: other representations the conventions adapter converts: (representation, QuadConventions
    #: parameter value, names of the signal in that representation, number of scalars)
    adapter: tuple[tuple[str, str, tuple[str, ...], tuple[tuple[str, ...], ...], int], ...] = ()
    note: str = ""
    #: the conventions adapter's bundle that converts it ("state": p, v, attitude, w; "command":
    #: T, tau; "desired": a desired attitude q_d, w_d, on an adapter of its own), and the adapter's
    #: port for it (QuadConventions' in_<port> / out_<port>); "" when no adapter converts it
    bundle: str = ""
    adapter_port: str = ""

    @property
    def size(self) -> int:
        return len(self.variables)


@dataclass(frozen=True)
class Slot:
    name: str
    title: str
    role: str
    ours: tuple[str, ...]              # quadfmu's FMUs that fill the slot
    feedthrough: bool                  # whether its outputs depend directly on its inputs
    step: str                          # the step semantics the slot expects
    sampling: str                      # the step size and what the law assumes of it
    ports: tuple[SlotPort, ...]
    notes: tuple[str, ...] = field(default=())
    #: start values of the FMU's state (causality parameter): quadfmu's and the names a foreign model
    #: gives them; a scenario's values carry over to the foreign ones, in its conventions
    initial: tuple[SlotPort, ...] = field(default=())

    @property
    def inputs(self) -> tuple[SlotPort, ...]:
        return tuple(p for p in self.ports if p.causality == "input")

    @property
    def outputs(self) -> tuple[SlotPort, ...]:
        return tuple(p for p in self.ports if p.causality == "output")

    def port(self, name: str) -> SlotPort:
        for p in self.ports:
            if p.name == name:
                return p
        raise KeyError(f"slot {self.name!r} has no port {name!r}")


def unit_of(description: str) -> str:
    """The unit of a description: the last text in square brackets ("" when there is none; an
    earlier bracket is a range, such as "clipped to [0, T_max] [N]")."""
    found = re.findall(r"\[([^\[\]]*)\]", description)
    return found[-1] if found else ""


def _plain(description: str) -> str:
    """A port's description without its unit (the frame and the rest stay)."""
    i = description.rfind("[")
    return (description[:i].rstrip() + description[description.index("]", i) + 1:]).strip().rstrip(",") \
        if i >= 0 else description


#: the adapter bundle and port of quadfmu's signals (see SlotPort.bundle)
BUNDLES = {"p": ("state", "p"), "v": ("state", "v"), "q": ("state", "q"), "w": ("state", "w"),
           "roll_pitch_yaw": ("state", "euler"), "T": ("command", "T"), "tau": ("command", "tau"),
           "q_d": ("desired", "q"), "w_d": ("desired", "w")}


def _port(port: Port, causality: str, required: bool, frame: str = "", convention: str = "",
          aliases=(), components=(), adapter=(), note: str = "", description: str | None = None) -> SlotPort:
    desc = port.variables[0][2]
    if len(port.variables) > 1:        # the first scalar's description names its component
        desc = re.sub(r" \((?:[xyz] component|vector part 1|rotor 1)\)", "", desc, count=1)
    bundle, adapter_port = BUNDLES.get(port.name, ("", ""))
    return SlotPort(port.name, causality, port.type, port.names, unit_of(desc), frame, convention, required,
                    description or _plain(desc), tuple(aliases), tuple(components), tuple(adapter), note,
                    bundle, adapter_port)


def _table(ports) -> dict[str, Port]:
    return {p.name: p for p in ports}


# the other names of quadfmu's signals that foreign models commonly use (case matters: R is a
# rotation matrix, r a position)
ALIASES = {
    "p": (("r", "pos", "position", "xyz", "r_e", "p_e", "Xe", "x_e"), (("x", "y", "z"),)),
    "v": (("vel", "velocity", "v_b", "V_b", "v_body", "v_e", "V_e", "v_world", "v_inertial"), ()),
    "q": (("quat", "quaternion", "att", "attitude", "q_b2w", "q_bw"), ()),
    "w": (("omega", "rates", "pqr", "w_b", "omega_b", "body_rates", "gyro", "angular_velocity"),
          (("p", "q", "r"),)),
    "T": (("thrust", "F", "T_total", "F_z", "thrust_cmd", "Thrust", "T_cmd", "F_thrust"), ()),
    "tau": (("torque", "torques", "moment", "moments", "M", "tau_b", "M_b", "tau_cmd", "torque_cmd"),
            (("L", "M", "N"),)),
    "b": (("bias", "disturbance", "a_bias", "f_ext"), ()),
    "roll_pitch_yaw": (("euler", "eul", "rpy", "angles", "Euler", "euler_angles"),
                       (("phi", "theta", "psi"), ("roll", "pitch", "yaw"))),
    "p_d": (("p_ref", "pos_ref", "r_d", "r_ref", "p_des", "pos_d", "position_ref", "x_d"), ()),
    "v_d": (("v_ref", "vel_d", "vel_ref", "v_des"), ()),
    "a_d": (("a_ref", "acc_d", "acc_ref", "a_des"), ()),
    "j_d": (("j_ref", "jerk_d", "jerk_ref", "j_des"), ()),
    "s_d": (("s_ref", "snap_d", "snap_ref", "s_des"), ()),
    "psi_d": (("yaw_d", "psi_ref", "yaw_ref", "psi_des", "yaw_des"), ()),
    "psi_d_dot": (("yaw_rate_d", "psi_dot_d", "psi_ref_dot", "yaw_rate_ref"), ()),
    "psi_d_ddot": (("yaw_acc_d", "psi_ddot_d", "psi_ref_ddot"), ()),
    "q_d": (("q_ref", "q_des", "quat_d", "q_cmd", "quat_ref", "att_d", "att_ref"), ()),
    "w_d": (("w_ref", "omega_d", "omega_ref", "w_des", "rates_d", "rates_ref"), ()),
    "w_d_dot": (("omega_d_dot", "w_dot_d", "omega_dot_d", "alpha_d", "w_ref_dot", "dw_d"), ()),
    "K_delta": (("K_Delta", "KDelta", "k_delta"), ()),
    "K_delta_dot": (("K_Delta_dot", "KDelta_dot", "k_delta_dot"), ()),
    "mode": (("flight_mode", "mode_cmd", "phase"), ()),
    "enable": (("arm", "armed", "enabled", "on", "enable_att", "active"), ()),
}

#: the conventions adapter's other representations of quadfmu's attitude and actuation
ATTITUDE_BY_ADAPTER = (
    ("Euler angles", "euler", ("euler", "eul", "rpy", "angles", "Euler", "euler_angles", "att"),
     (("phi", "theta", "psi"), ("roll", "pitch", "yaw")), 3),
    ("rotation matrix", "matrix", ("R", "dcm", "DCM", "C_bn", "C", "rot", "R_b2w", "Rot"), (), 9),
)
ACTUATION_BY_ADAPTER = (
    ("rotor speeds", "rotor_speed", ("omega", "omega_r", "omega_rotor", "w_rotor", "rotor_speed", "n",
                                     "rpm", "Omega", "w_r", "motor_speed", "speed", "omega_cmd"), (), 4),
    ("rotor thrusts", "rotor_thrust", ("f", "f_rotor", "F_rotor", "rotor_thrust", "thrust_rotor",
                                       "motor_thrust", "f_cmd", "F_i"), (), 4),
)


def _with_aliases(port: Port, causality: str, required: bool, frame: str = "", convention: str = "",
                  adapter=(), note: str = "", description: str | None = None) -> SlotPort:
    aliases, components = ALIASES.get(port.name, ((), ()))
    return _port(port, causality, required, frame, convention, aliases, components, adapter, note, description)


def _state_inputs(table: dict[str, Port], required=("p", "v", "q", "w")) -> list[SlotPort]:
    """The vehicle's state as a controller's inputs (from the plant)."""
    spec = (("p", WORLD, "position of the centre of mass", ()),
            ("v", BODY, "velocity of the centre of mass in body coordinates (R(q)^T times the world "
                        "velocity)", ()),
            ("q", "body FRD to world NED", QUAT, ATTITUDE_BY_ADAPTER),
            ("w", BODY, "body angular velocity; q_dot = 1/2 Xi(q) w", ()))
    return [_with_aliases(table[name], "input", name in required, frame, conv, adapter=adapter)
            for name, frame, conv, adapter in spec if name in table]


def _reference_inputs(table: dict[str, Port], required=("p_d",)) -> list[SlotPort]:
    out = []
    for name, conv in (("p_d", "desired position"), ("v_d", "dp_d/dt"), ("a_d", "d2p_d/dt2"),
                       ("j_d", "d3p_d/dt3"), ("s_d", "d4p_d/dt4")):
        out.append(_with_aliases(table[name], "input", name in required, WORLD, conv,
                                 note="" if name in required else "0 when left out (a law without "
                                 "feedforward of this derivative)"))
    out += [
        _with_aliases(table["psi_d"], "input", False, "about world z (down): positive from north to east",
                      "not wrapped", note="0 when left out"),
        _with_aliases(table["psi_d_dot"], "input", False, "", "d psi_d / dt", note="0 when left out"),
        _with_aliases(table["psi_d_ddot"], "input", False, "", "d2 psi_d / dt2", note="0 when left out"),
    ]
    return out


def _mode_input(table: dict[str, Port]) -> SlotPort:
    return _with_aliases(table["mode"], "input", False, "", "0 idle (T = 0), 1 take-off (T = m (g + a_takeoff), "
                         "level), 2 position control", note="the sequencer's; without it the controller must "
                         "be active from the start (a flight from the ground needs it)")


def _enable_input(table: dict[str, Port]) -> SlotPort:
    return _with_aliases(table["enable"], "input", False, "", "false: tau = 0 and the law's state holds",
                         note="the sequencer's; without it the controller must be active from the start")


def _thrust_output(table: dict[str, Port], frame_note: str = "") -> SlotPort:
    return _with_aliases(table["T"], "output", True, "along body -z (FRD's up)", "magnitude, >= 0" + frame_note,
                         adapter=ACTUATION_BY_ADAPTER)


def _plant() -> Slot:
    from .quadfmu_plant import QuadPlant
    ins, outs = _table(QuadPlant.INPUTS), _table(QuadPlant.OUTPUTS)
    ports = [
        _with_aliases(ins["T"], "input", True, "along body -z (FRD's up)", "magnitude, >= 0",
                      adapter=ACTUATION_BY_ADAPTER,
                      note="with rotor speeds or thrusts, T and tau together come through the adapter"),
        _with_aliases(ins["tau"], "input", True, BODY, "torque about the centre of mass", adapter=ACTUATION_BY_ADAPTER),
        _with_aliases(ins["b"], "input", False, "world NED (or body FRD, the plant's bias_frame)",
                      "acceleration added to (2)", note="a disturbance input (QuadWind's); a plant without "
                      "one cannot fly the bias scenarios"),
        _with_aliases(outs["p"], "output", True, WORLD, "position of the centre of mass; altitude is -p_z"),
        _with_aliases(outs["v"], "output", True, BODY, "velocity in body coordinates; a world-frame "
                      "velocity comes through the adapter (velocity = 'inertial')"),
        _with_aliases(outs["q"], "output", True, "body FRD to world NED", QUAT, adapter=ATTITUDE_BY_ADAPTER),
        _with_aliases(outs["w"], "output", True, BODY, "body angular velocity"),
        _with_aliases(outs["roll_pitch_yaw"], "output", False, "", EULER + "; psi in (-pi, pi]",
                      note="the yaw criteria and plots read psi; the adapter gives them from the attitude",
                      description="roll, pitch and yaw angles phi, theta, psi"),
        _with_aliases(outs["on_ground"], "output", False, "", "1 while resting on the ground, else 0",
                      note="the take-off criteria read it"),
        _with_aliases(outs["clipped_T"], "output", False, "", "count of clipped thrust commands",
                      note="the actuator criteria read it"),
        _with_aliases(outs["clipped_tau"], "output", False, "", "count of clipped torque commands",
                      note="the actuator criteria read it"),
    ]
    return Slot(
        "plant", "Plant (the vehicle)",
        "The rigid body of (2) and (5): takes the thrust and torques (or, through the conventions "
        "adapter, rotor speeds or thrusts), gives the state the controllers measure.",
        ("QuadPlant",), False,
        "doStep(t, h) holds the inputs over [t, t+h) (zero-order hold) and integrates; the outputs are "
        "then the state at t+h. No output depends directly on an input (ModelStructure/Outputs "
        "dependencies=\"\"): a master steps the plant before the controllers that read it, or "
        "samples it at t.",
        "any step the master chooses (the paper's loop is 100 Hz); the plant's integrator and its "
        "substeps are its own affair, but it must hold the inputs constant over each step",
        tuple(ports),
        ("Parameters are the plant's own. The shipped scenarios set quadfmu's plant's (m, J_xx, J_yy, "
         "J_zz, g, substeps, ground, p0_*, T_max, tau_max_*) for that model only (`models.QuadPlant`) and "
         "compare some with the controllers' ([[agree]] for quadfmu's models); a counterpart need not "
         "have any of them.",),
        _plant_initial(_table(QuadPlant.PARAMETERS)))


def _plant_initial(params) -> tuple[SlotPort, ...]:
    """The plant's initial position and attitude, as start values a scenario carries over."""
    return (
        _port(params["p0"], "parameter", False, WORLD, "initial position",
              aliases=("r0", "r_start", "p_start", "pos0", "position0", "r_init", "p_init", "pos_init",
                       "r_ini", "initial_position", "x0")),
        _port(params["q0"], "parameter", False, "body FRD to world NED", QUAT,
              aliases=("q_start", "quat0", "q_init", "att0", "q_ini", "quat_init", "initial_attitude")),
    )


def _position(name="position") -> Slot:
    from .quadfmu_position import POSITION_CONTROLLER_INPUTS, POSITION_CONTROLLER_OUTPUTS
    ins, outs = _table(POSITION_CONTROLLER_INPUTS), _table(POSITION_CONTROLLER_OUTPUTS)
    ports = _state_inputs(ins, required=("p", "v")) + _reference_inputs(ins) + [_mode_input(ins)]
    ports += [
        _thrust_output(outs),
        _with_aliases(outs["q_d"], "output", True, "desired body to world NED", QUAT),
        _with_aliases(outs["w_d"], "output", False, "body frame of q_d", "desired body rate (39)",
                      note="0 when left out: the attitude law then has no rate feedforward"),
        _with_aliases(outs["w_d_dot"], "output", False, "body frame of q_d", "desired angular acceleration (39)",
                      note="0 when left out"),
        _with_aliases(outs["K_delta"], "output", False, BODY, "K_Delta^T of (67)-(70)",
                      note="0 for a law without the backstepping coupling"),
        _with_aliases(outs["K_delta_dot"], "output", False, BODY, "d K_delta / dt", note="0 without the coupling"),
    ]
    for diag in ("u_sat", "u_sat_norm", "k_min", "e_p", "eta", "T_demand"):
        port = outs[diag]
        frame = BODY if diag == "u_sat" else (WORLD if diag in ("e_p", "eta") else "")
        ports.append(_with_aliases(port, "output", False, frame, "diagnostic of the paper's law",
                                   note="the bounds criteria and plots read it"))
    return Slot(
        name, "Position controller",
        "The paper's position law (45)-(48) with the extraction (32)-(39): from the measured state and "
        "the reference to the thrust and the desired attitude for the attitude controller.",
        ("QuadPositionController", "QuadPositionNested", "QuadPositionComponentwise",
         "QuadPositionComponentwiseRobust"), True,
        "doStep(t, h) samples the inputs at t and holds the command computed from them over [t, t+h); "
        "the outputs at t depend directly on the inputs at t (direct feedthrough), so a master steps "
        "it after the plant and the reference and before the attitude controller.",
        "the paper's 100 Hz; a counterpart without direct feedthrough (a unit delay, or a Jacobi "
        "master) gives the loop one step of lag, which the paper's gains at 100 Hz do not tolerate "
        "(docs/decisions.md)",
        tuple(ports))


def _attitude() -> Slot:
    from .quadfmu_attitude import QuadAttitudeController as t
    ins, outs = _table(t.INPUTS), _table(t.OUTPUTS)
    ports = _state_inputs(ins, required=("q", "w"))
    ports += [
        _with_aliases(ins["q_d"], "input", True, "desired body to world NED", QUAT),
        _with_aliases(ins["w_d"], "input", False, "body frame of q_d", "desired body rate", note="0 when left out"),
        _with_aliases(ins["w_d_dot"], "input", False, "body frame of q_d", "desired angular acceleration",
                      note="0 when left out"),
        _with_aliases(ins["K_delta"], "input", False, BODY, "K_Delta^T of (67)-(70)",
                      note="the backstepping coupling; a law without it ignores it"),
        _with_aliases(ins["K_delta_dot"], "input", False, BODY, "d K_delta / dt"),
        _with_aliases(ins["a_d"], "input", False, WORLD, "d2p_d/dt2, for theta of (29)"),
        _with_aliases(ins["j_d"], "input", False, WORLD, "d3p_d/dt3, for d theta/dt"),
        _enable_input(ins),
        _with_aliases(outs["tau"], "output", True, BODY, "torque command (61)"),
        _with_aliases(outs["e_q"], "output", False, "", "q_d^-1 (x) q, scalar last (57, docs/ERRATA.md)",
                      note="diagnostic"),
        _with_aliases(outs["e_w"], "output", False, BODY, "w - R~ w_d (58)", note="diagnostic"),
        _with_aliases(outs["q_i"], "output", False, BODY, "integrator (64)", note="diagnostic"),
        _with_aliases(outs["sigma"], "output", False, "", "sgn(q4e(t0)) of (65)", note="diagnostic"),
    ]
    return Slot(
        "attitude", "Attitude controller",
        "The paper's quaternion backstepping law (57)-(73) with integral action: from the measured "
        "attitude and rate and the position controller's desired attitude to the torque.",
        ("QuadAttitudeController",), True,
        "doStep(t, h) samples the inputs at t and holds the torque computed from them over [t, t+h) "
        "(direct feedthrough): a master steps it after the position controller and before the plant.",
        "the paper's 100 Hz; its gains by (80) are stable there, the exact conversion needs 200 Hz "
        "(docs/ERRATA.md); one step of lag at 100 Hz is not tolerated (docs/decisions.md)",
        tuple(ports))


def _reference() -> Slot:
    from .quadfmu_reference import QuadReference
    outs = _table(QuadReference.OUTPUTS)
    ports = [p for p in _reference_inputs(outs)]
    ports = [SlotPort(p.name, "output", p.type, p.variables, p.unit, p.frame, p.convention, p.required,
                      p.description, p.aliases, p.components, p.adapter,
                      p.note.replace("when left out", "when missing")) for p in ports]
    return Slot(
        "reference", "Reference",
        "The desired trajectory: p_d and four derivatives (C4, as (39) needs), psi_d and two.",
        ("QuadReference",), False,
        "no inputs; doStep(t, h) advances to t+h and the outputs are the reference at t+h (no direct "
        "feedthrough). The derivatives must be those of p_d (a controller differentiates nothing).",
        "any step; the reference is sampled at the communication points",
        tuple(ports))


def _sequencer() -> Slot:
    from .quadfmu_sequencer import QuadSequencer
    outs = _table(QuadSequencer.OUTPUTS)
    ports = (
        _with_aliases(outs["mode"], "output", True, "", "0 idle (T = 0), 1 take-off, 2 position control"),
        _with_aliases(outs["enable"], "output", True, "", "attitude controller active"),
    )
    return Slot(
        "sequencer", "Flight sequencer",
        "The timed switches of the flight: motors idle, arming, open-loop take-off, position control.",
        ("QuadSequencer",), False,
        "no inputs; Integer and Boolean outputs (discrete); a switch at t_i shows at the first "
        "communication point >= t_i - h/1000 (the master's rule for events), before the step that "
        "starts there.",
        "any step", ports)


def _controller() -> Slot:
    """The position and attitude laws in one FMU (QuadController): the state and the reference
    in, the thrust and torques out. Its ports are the position controller's inputs, the attitude
    controller's enable, T and tau, and the diagnostics of both laws."""
    from .quadfmu_attitude import QuadAttitudeController
    from .quadfmu_position import POSITION_CONTROLLER_INPUTS, POSITION_CONTROLLER_OUTPUTS
    pos_in, pos_out = _table(POSITION_CONTROLLER_INPUTS), _table(POSITION_CONTROLLER_OUTPUTS)
    att_in, att_out = _table(QuadAttitudeController.INPUTS), _table(QuadAttitudeController.OUTPUTS)
    ports = _state_inputs(pos_in) + _reference_inputs(pos_in) + [_mode_input(pos_in), _enable_input(att_in)]
    ports += [
        _thrust_output(pos_out),
        _with_aliases(att_out["tau"], "output", True, BODY, "torque command (61)",
                      adapter=ACTUATION_BY_ADAPTER),
    ]
    for diag in ("q_d", "w_d", "u_sat", "u_sat_norm", "k_min", "e_p", "eta", "T_demand"):
        ports.append(replace(_with_aliases(pos_out[diag], "output", False, "", "diagnostic of the position law",
                                           note="the bounds criteria and plots read some of them"),
                             bundle="", adapter_port=""))
    for diag in ("e_q", "e_w", "q_i", "sigma"):
        ports.append(_with_aliases(att_out[diag], "output", False, "", "diagnostic of the attitude law"))
    return Slot(
        "controller", "Controller (position and attitude in one FMU)",
        "The cascade of the paper's two laws in one unit: from the measured state and the reference "
        "to the thrust and torques.",
        ("QuadController",), False,
        "no direct feedthrough: the outputs at t_k are the command for t_k, computed in the doStep "
        "that ends at t_k from the inputs at t_(k-1) and a one-step prediction of the vehicle's state; "
        "a master may step it in any order, and the loop has the same timing under Gauss-Seidel and "
        "Jacobi.",
        "the paper's 100 Hz; the prediction assumes the step the master uses",
        tuple(ports))


_SLOTS: dict = {}


def slots() -> dict[str, Slot]:
    """Every slot of the loop, by name, in the loop's order (built once)."""
    if not _SLOTS:
        _SLOTS.update((s.name, s) for s in (_plant(), _position(), _attitude(), _controller(), _reference(),
                                             _sequencer()))
    return dict(_SLOTS)


SLOT_NAMES = ("plant", "position", "attitude", "controller", "reference", "sequencer")
