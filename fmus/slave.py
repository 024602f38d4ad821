"""The shared FMI 2.0 co-simulation adapter of the quadfmu FMUs (pythonfmu).

A slave declares its ports in three tables of :mod:`quadfmu.fmus.ports` entries, each
named after what it carries in the model, and builds the model it adapts (a plain model
from ``quadfmu.plant`` or ``quadfmu.controllers``) in ``make_model``:

* ``PARAMETERS``: the model is built as ``Model(**parameters)``, by name; Real
  parameters and Integer/Boolean/String parameters are ``fixed`` (set before
  initialization ends);
* ``INPUTS``: passed by name to the model's ``compute`` (a slave with feedthrough) or
  ``step`` method (a plant or source, whose ``t`` and ``h`` arguments, when it has them,
  get the communication point and step); Real inputs are continuous, Integer/Boolean
  inputs discrete (set by events);
* ``OUTPUTS``: read by name from what ``compute`` returns, or from the model's
  attributes after ``step``; Real outputs are continuous, Integer/Boolean outputs
  discrete (a source of the controllers' discrete inputs, such as the flight sequence).

Every description carries the unit in square brackets and the frame. A slave adds no
equation: only ports, parameters, state and status.

Status contract (no Python exception ever escapes to the host, because pythonfmu maps
one to fmi2Fatal):

* an invalid parameter is logged with fmi2Error status at exitInitializationMode,
  naming the parameter; the FMU then refuses every doStep with fmi2Discard, repeating
  the message;
* a NaN or Inf input at doStep is logged and the step returns fmi2Discard; outputs keep
  their last valid values;
* any unexpected error in the model is logged and returns fmi2Discard.

Step semantics: ``doStep(t, h)`` samples the inputs at t. A controller
(``FEEDTHROUGH = True``) computes its command from them and holds it over [t, t+h);
a plant or source (``FEEDTHROUGH = False``) integrates over [t, t+h) and its outputs
are then the values at t+h. Outputs of a slave without feedthrough are declared with
``dependencies=""``; a slave with feedthrough whose outputs depend on some inputs only (an
adapter with two independent paths) names them in ``DEPENDS`` (output port -> input ports),
and ModelStructure lists exactly those.

Initialization and direct feedthrough: every output is ``initial="calculated"``
and listed in ``ModelStructure/InitialUnknowns`` with what it depends on (a
controller's outputs on its inputs and parameters, a plant's or a source's on
its parameters). In initialization mode a controller's outputs answer for the
inputs set so far: a get after a set computes them from those inputs without
changing the controller's state, so a master can propagate consistent initial
values; exitInitializationMode computes them once more from the final inputs.
After initialization FMI 2.0 allows no get between a set and the next doStep
(section 4.2.4): ``doStep(t, h)`` computes the command from the inputs at t,
applies it over [t, t+h) and commits the sample (integrators, latches); the
outputs then hold that command until the next doStep.

fmi2GetFMUstate / fmi2SetFMUstate and their serialized forms save every
variable and the model's internal state (integrators, latches, filters).
"""
from __future__ import annotations

import inspect
import json
import math
import os
import traceback
from operator import itemgetter
from xml.etree.ElementTree import SubElement

from pythonfmu import Fmi2Slave
from pythonfmu.enums import Fmi2Causality, Fmi2Initial, Fmi2Status, Fmi2Variability
from pythonfmu.variables import Boolean, Integer, Real, String

from quadfmu import __version__
from quadfmu.fmus import fastpath
from quadfmu.plant.validation import ParameterError, StepError

_TYPES = {"Real": Real, "Integer": Integer, "Boolean": Boolean, "String": String}
_INF = math.inf
_CAST = {"Real": float, "Integer": int, "Boolean": bool, "String": str}
#: the start values of a configured copy of an FMU, under its resources/ (see
#: QuadfmuSlave._packaged_start_values)
START_FILE = "quadfmu-start.json"


class QuadfmuSlave(Fmi2Slave):
    """Base class: port tables bound to the model by name, a flat value store, and the
    status contract."""

    author = "quadfmu"
    license = "MIT"
    version = __version__
    PARAMETERS: tuple = ()
    INPUTS: tuple = ()
    OUTPUTS: tuple = ()
    FEEDTHROUGH = True
    #: a controller without direct feedthrough whose outputs at t_k are the command for t_k,
    #: computed in the step that ends there (its model's ``step``); at the start time they
    #: follow the inputs (its model's ``initial``), as a controller's do
    COMPUTES_AHEAD = False
    #: output port name -> the input port names it depends on (a slave with feedthrough whose
    #: outputs do not all depend on every input); None: as FEEDTHROUGH says, for every output
    DEPENDS: dict | None = None
    DESCRIPTION = ""

    def __init__(self, **kwargs):
        super().__init__(**kwargs)
        self.description = self.DESCRIPTION
        self._values = []            # value store, indexed by value reference
        self._types = []
        self.vr = {}                 # FMI variable name -> value reference
        for port in self.PARAMETERS:
            self._declare(port, Fmi2Causality.parameter, Fmi2Variability.fixed, None)
        for port in self.INPUTS:
            var = Fmi2Variability.continuous if port.type == "Real" else Fmi2Variability.discrete
            self._declare(port, Fmi2Causality.input, var, None)
        for port in self.OUTPUTS:
            var = Fmi2Variability.continuous if port.type == "Real" else Fmi2Variability.discrete
            self._declare(port, Fmi2Causality.output, var, Fmi2Initial.calculated)
        self._fixed_vrs = frozenset(self.vr[n] for port in self.PARAMETERS for n in port.names)
        self._rebuild = False        # a parameter was set since the model was built
        self._checked = {(op, t): None for op in ("get", "set") for t in _TYPES}
        self._fast = {}              # (op, type) -> the read or write of the checked list
        self._initialized = False
        self._real_in_vrs = [self.vr[n] for port in self.INPUTS if port.type == "Real" for n in port.names]
        self._out0 = self.vr[self.OUTPUTS[0].names[0]] if self.OUTPUTS else len(self._values)
        self._param_readers = [(port.name, self._reader(port)) for port in self.PARAMETERS]
        vrs = self._real_in_vrs
        self._real_inputs = (itemgetter(*vrs) if len(vrs) > 1 else (lambda store, i=vrs[0]: (store[i],))
                             if vrs else None)
        self._rejected = [None]      # outputs _publish did not write (one was not finite)
        self._publish = self._output_writer()
        self._call = None            # the model's compute or step, bound to the inputs by name
        self._ahead = bool(self.COMPUTES_AHEAD) and not self.FEEDTHROUGH
        self._step_call = None       # a unit that computes ahead: its model's step
        self._run = None             # _call and _publish in one function (see _bind_run)
        self.model = None
        self.error = None            # the message that makes this instance refuse to step
        self.time = 0.0
        # A controller's outputs are computed on demand: ``_stale`` when an input (or a
        # tunable value) was set since they were computed, ``_fresh`` while they were
        # computed from the model's present state (a doStep commits the sample and clears it).
        self._lazy = bool(self.FEEDTHROUGH) or self._ahead
        self._stale = self._lazy
        self._fresh = False
        self._start_error = self._packaged_start_values()
        fastpath.announce(self)

    # -- declaration -----------------------------------------------------
    def _declare(self, port, causality, variability, initial):
        cast = _CAST[port.type]
        values = self._values
        output = causality == Fmi2Causality.output
        for name, start, desc in port.variables:
            vr = len(values)
            values.append(cast(0.0 if output else start))     # outputs are calculated
            self._types.append(port.type)
            self.vr[name] = vr

            def getter(vr=vr):
                return values[vr]

            def setter(x, vr=vr, cast=cast):
                values[vr] = cast(x)

            self.register_variable(_TYPES[port.type](name, causality=causality, variability=variability,
                                                     initial=initial, description=desc,
                                                     getter=getter, setter=setter))

    def _reader(self, port):
        return port.reader([self.vr[n] for n in port.names])

    def _packaged_start_values(self):
        """Apply the start values (parameters, inputs) of a configured copy of this FMU: the copy's
        modelDescription gives them as start values and ``resources/START_FILE`` repeats
        them as JSON ({name: value}), so that the FMU starts from its description's values
        in every host (``quadfmu export-ssp`` writes such copies). Returns the message of a
        bad file (reported at initialization) or None."""
        path = os.path.join(self.resources, START_FILE) if self.resources else None
        if path is None or not os.path.isfile(path):
            return None
        try:
            with open(path, encoding="utf-8") as f:
                values = json.load(f)
            for name, value in values.items():
                vr = self.vr.get(name)
                if vr is None or vr >= self._out0:      # outputs are declared last
                    return f"{START_FILE}: {name!r} is not a parameter or input of this FMU"
                self._values[vr] = _CAST[self._types[vr]](value)
        except (OSError, ValueError, TypeError, AttributeError) as exc:
            return f"{START_FILE}: {exc}"
        return None

    def _value_expr(self, port) -> str:
        """Python source that reads a port's model value from the value store ``v``."""
        vrs = [self.vr[n] for n in port.names]
        if port.kind == "scalar":
            return f"v[{vrs[0]}]"
        if port.kind == "vector":
            return "(" + ", ".join(f"v[{i}]" for i in vrs) + ",)"
        xx, yy, zz, xy, xz, yz = (f"v[{i}]" for i in vrs)          # the inertia tensor
        return f"(({xx}, {xy}, {xz}), ({xy}, {yy}, {yz}), ({xz}, {yz}, {zz}))"

    def _output_writer(self):
        """A function that writes the outputs, read by name from an object (what compute
        returns, or the model), into the value store in one slice, when they are all
        finite; otherwise the store keeps the last outputs and ``_rejected[0]`` holds the
        new ones (for the refusal's message). It is generated from the output table once,
        so that the 100 Hz path runs no Python loop over the ports and copies nothing."""
        if not self.OUTPUTS:
            return lambda obj: None
        for port in self.OUTPUTS:
            if not port.name.isidentifier():
                raise ValueError(f"output port name {port.name!r} is not an identifier")
        source = f"def publish(o):\n{self._write_outputs()}"
        scope = {"store": self._values, "isfinite": math.isfinite, "rejected": self._rejected}
        exec(compile(source, f"<{type(self).__name__} outputs>", "exec"), scope)
        return scope["publish"]

    def _write_outputs(self) -> str:
        """The body of ``_publish`` (the outputs read by name from ``o``), as indented source."""
        fields = ", ".join(f"*o.{p.name}" if p.size else f"o.{p.name}" for p in self.OUTPUTS)
        return (f"    x = ({fields},)\n    if isfinite(sum(x)):\n        store[{self._out0}:] = x\n"
                f"    else:\n        rejected[0] = x\n")

    def _bind_model(self, name=None):
        """The model's compute (feedthrough) or step method (or the method ``name``), called
        with the inputs by name: ``call(t, h)``. Its leading arguments ``t`` and ``h`` (if it
        has them) get the communication point and the step; every other argument named like
        an input port gets that input; the rest keep their defaults. The call is generated
        once from the input table and the method's signature (no per-step loop over the ports)."""
        method, args = self._model_arguments(name)
        source = f"def call(t, h):\n    return method({args})\n"
        scope = {"method": method, "v": self._values}
        exec(compile(source, f"<{type(self).__name__} inputs>", "exec"), scope)
        return scope["call"]

    def _bind_run(self):
        """For a slave that keeps the default ``step`` (``compute``, with feedthrough) and
        ``_bind_model``: ``run(t, h)``, what those do (the model's call with the inputs by
        name, then ``_publish``) in one generated function, the 100 Hz path's; else None."""
        cls = type(self)
        lazy = self._lazy and not self._ahead      # a unit that computes ahead: its steps' run
        own = QuadfmuSlave.compute if lazy else QuadfmuSlave.step
        if (getattr(cls, "compute" if lazy else "step") is not own
                or cls._bind_model is not QuadfmuSlave._bind_model or not self.OUTPUTS):
            return None
        method, args = self._model_arguments("step" if self._ahead else None)
        result = f"    o = method({args})\n" if lazy or self._ahead else f"    method({args})\n    o = model\n"
        source = f"def run(t, h):\n{result}{self._write_outputs()}"
        scope = {"method": method, "v": self._values, "model": self.model, "store": self._values,
                 "isfinite": math.isfinite, "rejected": self._rejected}
        exec(compile(source, f"<{type(self).__name__} step>", "exec"), scope)
        return scope["run"]

    def _model_arguments(self, name=None):
        """The model's compute or step method (or the method ``name``) and the source of its
        arguments (see _bind_model)."""
        if name is None:
            name = "initial" if self._ahead else "compute" if self.FEEDTHROUGH else "step"
        method = getattr(self.model, name)
        ports = {port.name: port for port in self.INPUTS}
        params = list(inspect.signature(method).parameters.values())
        lead = []
        while params and params[0].name in ("t", "h") and params[0].name not in ports:
            lead.append(params.pop(0).name)
        args = list(lead)
        bound = set()
        for prm in params:
            port = ports.get(prm.name)
            if port is None:
                if prm.default is inspect.Parameter.empty:
                    raise TypeError(f"{type(self.model).__name__}.{method.__name__}: argument "
                                    f"'{prm.name}' has no input port")
                break
            args.append(self._value_expr(port))
            bound.add(prm.name)
        unbound = set(ports) - bound
        if unbound:
            raise TypeError(f"{type(self.model).__name__}.{method.__name__} takes no argument "
                            f"named {sorted(unbound)}")
        return method, ", ".join(args)

    def to_xml(self, model_options=dict()):
        root = super().to_xml(model_options)
        index = {v.name: i + 1 for i, v in enumerate(self.vars.values())}
        inputs = sorted(index[n] for port in self.INPUTS for n in port.names)
        params = sorted(index[n] for port in self.PARAMETERS for n in port.names)
        structure = root.find("ModelStructure")
        if not self.FEEDTHROUGH:
            for unknown in structure.iter("Unknown"):
                unknown.set("dependencies", "")
        # the inputs each output depends on: all (a controller), none (a plant or a source), or
        # those of the input ports that DEPENDS names for its port
        depends = {n: inputs for port in self.OUTPUTS for n in port.names} if self.FEEDTHROUGH else \
            {n: [] for port in self.OUTPUTS for n in port.names}
        if self.DEPENDS is not None:
            ports = {port.name: port for port in self.INPUTS}
            names = {i: n for n, i in index.items()}
            for port in self.OUTPUTS:
                on = sorted(index[n] for p in self.DEPENDS[port.name] for n in ports[p].names)
                depends.update({n: on for n in port.names})
            for unknown in structure.find("Outputs").iter("Unknown"):
                name = names[int(unknown.get("index"))]
                unknown.set("dependencies", " ".join(map(str, depends[name])))
        # initial values: a controller's outputs follow its inputs and parameters, a plant's
        # or a source's follow its parameters (its initial state)
        # (a controller that computes ahead: its inputs too, as a controller's)
        initial_on = {n: inputs for port in self.OUTPUTS for n in port.names} if self.COMPUTES_AHEAD else depends
        initial = SubElement(structure, "InitialUnknowns")
        for name in sorted((n for port in self.OUTPUTS for n in port.names), key=index.get):
            SubElement(initial, "Unknown", index=str(index[name]),
                       dependencies=" ".join(map(str, sorted(initial_on[name] + params))))
        return root

    # -- value access: fast for the lists a host repeats, safe for the rest --
    def _invalid(self, vrs, typ, writing):
        """The value references of ``vrs`` that a get (or a set) of type ``typ`` must refuse."""
        n = len(self._values)
        bad = []
        for i in vrs:
            if not (isinstance(i, int) and 0 <= i < n) or self._types[i] != typ:
                bad.append(i)
            elif writing and self._initialized and i in self._fixed_vrs:
                bad.append(i)
        return bad

    def _accept(self, key, vrs):
        """Remember a checked value-reference list with a function that reads (``get``) or
        writes (``set``, Real only) exactly those entries of the store: a host repeats the
        same lists every step, so the per-step work is one slice or one generated statement
        instead of a loop over the value references."""
        checked = list(vrs)
        self._checked[key] = checked
        n = len(checked)
        if not n or (key[0] == "set" and key[1] != "Real"):
            self._fast[key] = None
            return
        a = checked[0]
        span = checked == list(range(a, a + n))
        if key[0] == "get":
            if span:
                self._fast[key] = lambda v, a=a, b=a + n: v[a:b]
            elif n == 1:
                self._fast[key] = lambda v, i=a: [v[i]]
            else:
                take = itemgetter(*checked)
                self._fast[key] = lambda v: list(take(v))
            return
        if span:
            source = f"def put(s, x):\n    s[{a}:{a + n}] = x\n"
        else:
            source = "def put(s, x):\n    " + ", ".join(f"s[{i}]" for i in checked) + ", = x\n"
        scope: dict = {}
        exec(compile(source, f"<{type(self).__name__} set>", "exec"), scope)
        self._fast[key] = scope["put"]

    def _get(self, vrs, typ):
        if not self._initialized and self.model is not None:
            if self._rebuild:            # initialization mode: outputs follow the parameters
                self._initialize(report=False)
            if self._stale and self.model is not None:
                self._refresh(None)      # ... and the inputs
        v = self._values
        key = ("get", typ)
        if vrs == self._checked[key]:
            take = self._fast[key]
            return take(v) if take is not None else []
        bad = self._invalid(vrs, typ, False)
        if bad:
            # fmi2Error semantics (the instance is not continued) without an exception:
            # every later doStep is refused until a reset or a restored FMU state
            self.refuse(f"{self.instance_name}: fmi2Get{typ}: value references {bad} are not "
                        f"{typ} variables of this FMU (returned as NaN / 0)")
            blank = float("nan") if typ == "Real" else _CAST[typ]()
            return [v[i] if i not in bad else blank for i in vrs]
        self._accept(key, vrs)
        return [v[i] for i in vrs]

    def _set(self, vrs, values, typ):
        self._stale = self._lazy
        if not self._initialized and self.model is not None and not self._fixed_vrs.isdisjoint(vrs):
            # a parameter set in initialization mode, after the model was built from the
            # parameters set before: the outputs read in initialization mode must follow it
            # (a host may set parameters after fmi2EnterInitializationMode)
            self._rebuild = True
        store = self._values
        key = ("set", typ)
        if vrs == self._checked[key]:
            put = self._fast[key]
            if put is not None and len(values) == len(vrs):
                put(store, values)
                return
        else:
            bad = self._invalid(vrs, typ, True)
            if bad:
                self.refuse(f"{self.instance_name}: fmi2Set{typ}: value references {bad} are not {typ} "
                            "variables that may be set now (fixed parameters only before "
                            "initialization ends); ignored")
                cast = _CAST[typ]
                for i, x in zip(vrs, values):
                    if i not in bad:
                        store[i] = cast(x)
                return
            self._accept(key, vrs)
        if typ == "Real":
            for i, x in zip(vrs, values):
                store[i] = x
        else:
            cast = _CAST[typ]
            for i, x in zip(vrs, values):
                store[i] = cast(x)

    def get_real(self, vrs):
        return self._get(vrs, "Real")

    def get_integer(self, vrs):
        return self._get(vrs, "Integer")

    def get_boolean(self, vrs):
        return self._get(vrs, "Boolean")

    def get_string(self, vrs):
        return self._get(vrs, "String")

    def set_real(self, vrs, values):
        self._set(vrs, values, "Real")

    def set_integer(self, vrs, values):
        self._set(vrs, values, "Integer")

    def set_boolean(self, vrs, values):
        self._set(vrs, values, "Boolean")

    def set_string(self, vrs, values):
        self._set(vrs, values, "String")

    # -- gets and sets served in C by quadfmu's loader (quadfmu.fmus.fastpath) --
    def _fmi2_fast_path(self):
        """What the loader needs to serve fmi2Get/Set of Real, Integer and Boolean values in C:
        ``(values, types, fixed, out0, on_set, ready, quiet, skipped)`` (see
        :mod:`quadfmu.fmus.fastpath`), or None when this class overrides a get or set method."""
        if not fastpath.serves_in_c(type(self), QuadfmuSlave):
            return None
        types = b"".join(fastpath.TYPE_CODES[t] for t in self._types)
        fixed = bytes(i in self._fixed_vrs for i in range(len(self._values)))
        return (self._values, types, fixed, self._out0, self._fmi2_values_set, self._fmi2_ready,
                self._fmi2_quiet, self._fmi2_skipped)

    #: a slave whose outputs stay constant between known times defines ``_fmi2_quiet(h)``
    #: (see :mod:`quadfmu.fmus.fastpath`): the loader then answers the doSteps in between itself
    _fmi2_quiet = None

    def _fmi2_skipped(self, t_end: float) -> None:
        """The loader answered the doSteps up to ``t_end`` itself (they changed nothing else)."""
        self.time = t_end

    def _fmi2_values_set(self):
        """The loader served sets in C since it last called Python: what a set marks."""
        self._stale = self._lazy

    def _fmi2_ready(self) -> bool:
        """Whether a get or set is now a plain read or write of the values: after
        initialization mode (before it, a controller's outputs follow its inputs)."""
        return self._initialized

    # -- helpers for subclasses ------------------------------------------
    def value(self, name):
        """The value of the FMI variable ``name``."""
        return self._values[self.vr[name]]

    def parameters(self) -> dict:
        """The model's constructor arguments: each parameter port's value, by port name."""
        v = self._values
        return {name: read(v) for name, read in self._param_readers}

    def refuse(self, message: str):
        self.error = message
        self.log(message, Fmi2Status.error)

    def _fmu_names(self, model_name: str) -> str:
        """The FMU parameter(s) behind a model parameter name: 'm'; 'J' -> 'J' (J_xx, ...);
        'Q_q[1]' -> 'Q_q_y'."""
        if model_name in self.vr:
            return f"'{model_name}'"
        base, _, index = model_name.partition("[")
        port = next((p for p in self.PARAMETERS if p.name == base), None)
        if port is None:
            return f"'{model_name}'"
        if index and index.rstrip("]").isdigit() and int(index.rstrip("]")) < len(port.names):
            return f"'{port.names[int(index.rstrip(']'))]}'"
        return f"'{base}' ({', '.join(port.names)})" if len(port.names) > 1 else f"'{base}'"

    # -- what a slave may refine ---------------------------------------------
    def make_model(self, params: dict):
        """The model, from the parameter ports by name: ``Model(**params)``. (A slave names
        its model class in this method, not in a class attribute: pythonfmu's class lookup
        breaks on a slave class attribute that holds a class when an FMU is instantiated a
        second time in a process.)"""
        raise NotImplementedError

    def start(self):
        """After the model is built: a plant or source publishes its outputs at the start
        time; a slave with feedthrough computes its outputs on demand instead."""
        if not self._lazy:
            self._publish(self.model)

    def step(self, t: float, h: float):
        """A slave without feedthrough: integrate over [t, t+h) and publish the outputs at t+h
        (a unit that computes ahead: the command its model's step returns for t+h)."""
        if self._ahead:
            self._publish(self._step_call(t, h))
            return
        self._call(t, h)
        self._publish(self.model)

    def compute(self):
        """A slave with feedthrough: publish the outputs for the present inputs and model
        state, without changing that state."""
        self._publish(self._call(self.time, 0.0))

    def commit(self, h: float):
        """A slave with feedthrough: commit the computed sample and advance over [t, t+h)."""
        self.model.advance(h)

    # -- outputs on demand (slaves with feedthrough) ------------------------
    def _nonfinite_input(self):
        """The name and value of the first Real input that is NaN or infinite, or None."""
        store = self._values
        if self._real_inputs is None or math.isfinite(sum(self._real_inputs(store))):
            return None
        for i in self._real_in_vrs:
            if not math.isfinite(store[i]):
                return self.vars[i].name, store[i]
        return None

    def _rejected_output(self):
        """After a step or compute whose outputs ``_publish`` did not write: the name of the
        first one that is not finite (the store keeps the last outputs), or None when
        they are all finite and only their sum overflowed (they are written then)."""
        x, self._rejected[0] = self._rejected[0], None
        for k, value in enumerate(x):
            if not math.isfinite(value):
                return self.vars[self._out0 + k].name
        self._values[self._out0:] = x
        return None

    def _refresh(self, t):
        """Compute the outputs for the present inputs; False (outputs unchanged, logged
        when ``t`` is a doStep time) when an input is not finite or the model fails."""
        take = self._real_inputs
        if take is not None and not math.isfinite(sum(take(self._values))):
            bad = self._nonfinite_input()
            if bad is not None:
                if t is not None:
                    self.log(f"{self.instance_name}: input '{bad[0]}' is {bad[1]} at t = {t:.6g} s; "
                             "step refused", Fmi2Status.error)
                return False
        try:
            if self._run is not None and not self._ahead:
                self._run(self.time, 0.0)
            else:
                self.compute()
        except Exception:
            self._rejected[0] = None
            when = f"at t = {t:.6g} s " if t is not None else ""
            self.log(f"{self.instance_name}: computing the outputs {when}failed: "
                     f"{traceback.format_exc(limit=3)}", Fmi2Status.error)
            return False
        if self._rejected[0] is not None:
            bad = self._rejected_output()
            if bad is not None:
                when = f" at t = {t:.6g} s; step refused" if t is not None else ""
                self.log(f"{self.instance_name}: output '{bad}' became non-finite{when}", Fmi2Status.error)
                return False
        self._stale = False
        self._fresh = True
        return True

    # -- FMI lifecycle ---------------------------------------------------
    def setup_experiment(self, start_time, stop_time=None, tolerance=None):
        self.time = float(start_time)

    def enter_initialization_mode(self):
        # Outputs are available during initialization mode (initial = calculated):
        # build the model from the parameters set so far; errors are reported at exit.
        self._initialize(report=False)

    def exit_initialization_mode(self):
        # Rebuild from the final parameters and inputs, with fresh internal state; a
        # controller's outputs are then those of the inputs set in initialization mode.
        self._initialize(report=True)
        if self._lazy and self.model is not None:
            self._refresh(None)
        if self._ahead:                         # from now on the outputs follow the steps
            self._lazy = self._stale = False
        self._initialized = True                # fixed parameters are frozen from now on
        self._checked = {key: None for key in self._checked}

    def _initialize(self, report: bool):
        self.error = None
        self._rebuild = False
        self._stale = self._lazy
        self._fresh = False
        if self._start_error is not None:
            self._not_initialized(f"{self.instance_name}: {self._start_error}", report)
            return
        try:
            self.model = self.make_model(self.parameters())
            self._call = self._bind_model()
            if self._ahead:
                self._step_call = self._bind_model("step")
            self._run = self._bind_run()
            self.start()
        except ParameterError as exc:
            self._not_initialized(f"{self.instance_name}: invalid parameter "
                                  f"{self._fmu_names(exc.name)}: {exc.reason}", report)
        except Exception as exc:   # never let an exception reach the host
            self._not_initialized(f"{self.instance_name}: initialization failed: {exc!r}", report)

    def _not_initialized(self, message: str, report: bool) -> None:
        """No model: ``message`` is refused now (``report``) or kept for the next doStep."""
        self.model = None
        if report:
            self.refuse(message)
        else:
            self.error = message

    def do_step(self, current_time, step_size):
        # the 100 Hz path: the checks a step needs (the instance may step, the step size, the
        # inputs and outputs finite), the model's call and the outputs' one write
        if self.error is not None or self.model is None or not 0.0 < step_size < _INF:
            return self._cannot_step(step_size)
        if self._lazy:
            # a controller: the command for the inputs at t (computed now unless a get
            # already did for these inputs and this state), then the sample committed
            t, h = float(current_time), float(step_size)
            if (self._stale or not self._fresh) and not self._refresh(t):
                return False
            try:
                self.commit(h)
            except Exception:
                self.log(f"{self.instance_name}: doStep at t = {t:.6g} s failed: "
                         f"{traceback.format_exc(limit=3)}", Fmi2Status.error)
                return False
            self._fresh = False
            self.time = t + h
            return True
        take = self._real_inputs
        if take is not None and not math.isfinite(sum(take(self._values))):
            bad = self._nonfinite_input()
            if bad is not None:
                self.log(f"{self.instance_name}: input '{bad[0]}' is {bad[1]} at "
                         f"t = {current_time:.6g} s; step refused", Fmi2Status.error)
                return False
        try:
            (self._run or self.step)(float(current_time), float(step_size))
        except StepError as exc:
            self._rejected[0] = None
            self.log(f"{self.instance_name}: doStep at t = {current_time:.6g} s refused: {exc}", Fmi2Status.error)
            return False
        except Exception:
            self._rejected[0] = None
            self.log(f"{self.instance_name}: doStep at t = {current_time:.6g} s failed: "
                     f"{traceback.format_exc(limit=3)}", Fmi2Status.error)
            return False
        if self._rejected[0] is not None:
            bad = self._rejected_output()
            if bad is not None:
                self.log(f"{self.instance_name}: output '{bad}' became non-finite at t = "
                         f"{current_time:.6g} s; step refused", Fmi2Status.error)
                return False
        self.time = current_time + step_size
        return True

    def _cannot_step(self, step_size):
        """Refuse a doStep of an instance that may not step, or with a bad step size."""
        if self.error is not None:
            self.log(self.error, Fmi2Status.error)
        elif self.model is None:
            self.log(f"{self.instance_name}: doStep called before initialization", Fmi2Status.error)
        else:
            self.log(f"{self.instance_name}: step size must be positive, got {step_size}", Fmi2Status.error)
        return False

    # -- FMU state ---------------------------------------------------------
    def _get_fmu_state(self):
        return {"values": list(self._values), "time": self.time, "error": self.error,
                "outputs": (self._stale, self._fresh, self._lazy),
                "model": None if self.model is None else list(self.model_state())}

    def _set_fmu_state(self, state):
        try:
            self._values[:] = state["values"]
            self.time = state["time"]
            self.error = state["error"]
            self._stale, self._fresh, self._lazy = state["outputs"]
            if state["model"] is not None:
                if self.model is None:
                    self.model = self.make_model(self.parameters())
                    self._call = self._bind_model()
                    if self._ahead:
                        self._step_call = self._bind_model("step")
                    self._run = self._bind_run()
                self.set_model_state(state["model"])
        except Exception as exc:   # a state this FMU cannot take: refuse to step, never fmi2Fatal
            self.model = None
            self.refuse(f"{self.instance_name}: fmi2SetFMUstate failed: {exc}")

    def model_state(self):
        return self.model.state()

    def set_model_state(self, state):
        self.model.set_state(state)
