"""The Python API of quadfmu: load a scenario, change it, run it, sweep it, build the FMUs.

    import quadfmu

    sc = quadfmu.load_scenario("lemniscate", stop_time=20)
    sc.set("plant.m", 0.6)
    result = quadfmu.run(sc, in_process=True)
    result.passed, result.status, result.metrics["rmse_m"], result.signals["controller.e_p_x"]

The command line (``quadfmu run``, ``sweep``, ``build``) calls these same functions, so a
script and the command line give the same results, bit for bit. Bad input (a scenario that
does not exist, an unknown parameter, a value of the wrong type, a bad design) raises
:class:`InputError`, a ``ValueError`` whose message is the one line the command line
prints for it.
"""
from __future__ import annotations

import copy
import importlib
import os
import tempfile
from pathlib import Path
from typing import Any, Callable, Iterable, Mapping, Sequence

from quadfmu.orchestrator import ScenarioError
from quadfmu.orchestrator import command as engine
from quadfmu.orchestrator.command import UsageError, models, resolve_scenario_path
from quadfmu.orchestrator.reader import read_scenario as _read_scenario
from quadfmu.orchestrator.reader import parse_scenario as _parse_scenario

__all__ = ["InputError", "Scenario", "Result", "SweepRows", "load_scenario", "run", "sweep", "build",
           "scenarios", "scenarios_dir", "built_fmus", "slave_classes"]

_SCENARIO_KEYS = ("stop_time", "step_size", "algorithm")


class InputError(ValueError):
    """Bad input: a scenario that does not exist or does not parse, an unknown FMU or
    parameter, a value of the wrong type, a bad sweep design or option. ``str()`` is the one
    line that the command line prints for the same input (before it exits with code 2)."""


# --------------------------------------------------------------------------- the application


def scenarios_dir() -> Path:
    """The folder of the shipped scenarios, whatever folder a script or the command line
    runs in. It is found without importing the data package ``quadfmu.scenarios``: an
    imported subpackage of that name would take the place of :func:`scenarios` as the
    attribute ``quadfmu.scenarios``."""
    import importlib.util
    spec = importlib.util.find_spec("quadfmu.scenarios")
    return Path(next(iter(spec.submodule_search_locations)))


def scenarios() -> list[str]:
    """The names of the shipped scenarios (what ``quadfmu list`` lists), sorted."""
    return [p.name[:-5] for p in engine.find_scenarios(scenarios_dir())]


def _builder():
    """quadfmu.fmus.build, imported when something first needs the FMUs or the slaves."""
    return importlib.import_module("quadfmu.fmus.build")


def built_fmus(standalone: bool = False) -> dict[str, Path]:
    """Model name -> .fmu path of the quadfmu FMUs, built once per content (cached under
    ``QUADFMU_CACHE`` or ``~/.cache/quadfmu/fmus``), with their own Python runtime if
    ``standalone``. The FMUs run the models they carry (under their build's package name,
    compiled where a C compiler was), so this process needs no models of its own for them:
    :func:`slave_classes` compiles those for in-process runs."""
    b = _builder()
    return _standalone_build(lambda: b.ensure_built(standalone=True)) if standalone else b.ensure_built()


def _standalone_build(build):
    """Run a build; a standalone runtime that cannot be built here is a usage error (one line)."""
    from quadfmu.fmus.loader.runtime import RuntimeUnavailable
    try:
        return build()
    except RuntimeUnavailable as e:
        raise UsageError(str(e)) from None


def slave_classes() -> dict[str, type]:
    """Model name -> pythonfmu slave class, for in-process runs (the compiled models when
    present)."""
    b = _builder()
    b.use_compiled_models()
    return b.slave_classes()


class _WithCounterparts(Mapping):
    """Model name -> FMU of the application: quadfmu's (``models``, a mapping asked only when one
    of its names is) and the native C counterparts (quadfmu.interop.counterparts), built with the
    machine's C compiler when one of them is first asked for."""

    def __init__(self, models: Mapping[str, Any]):
        self._models = models

    def __getitem__(self, name: str) -> Any:
        from quadfmu.interop import counterparts
        if name in counterparts.COUNTERPARTS:
            return counterpart_fmus()[name]
        return self._models[name]

    def __iter__(self):
        from quadfmu.interop import counterparts
        yield from self._models
        yield from counterparts.COUNTERPARTS

    def __len__(self) -> int:
        from quadfmu.interop import counterparts
        return len(self._models) + len(counterparts.COUNTERPARTS)


def counterpart_fmus() -> dict[str, Path]:
    """Model name -> .fmu path of the native C counterparts (docs/swapping.md), built once per
    content of their sources into the cache folder, beside quadfmu's FMUs. No C compiler here is
    a usage error (one line)."""
    from quadfmu.interop import counterparts
    try:
        return counterparts.ensure_built(_builder().default_cache_dir() / "counterparts")
    except counterparts.CounterpartUnavailable as e:
        raise UsageError(str(e)) from None


def application_models(standalone: bool = False) -> Mapping[str, Any]:
    """Model name -> .fmu path of every model a scenario can name: quadfmu's FMUs
    (:func:`built_fmus`, built when first needed) and the native counterparts."""
    return _WithCounterparts(engine.LazyModels(lambda: built_fmus(standalone=standalone)))


def _resolver(in_process: bool, fmu_dir) -> Mapping[str, Any]:
    resolved = models(in_process, fmu_dir, built_fmus, slave_classes)
    return resolved if fmu_dir is not None else _WithCounterparts(resolved)


def _one_line(e: BaseException) -> InputError:
    """The InputError of an engine's bad-input exception, with the command line's line."""
    if isinstance(e, UsageError):
        return InputError(f"quadfmu: {e}")
    return InputError(str(e))


# --------------------------------------------------------------------------- scenarios


class Scenario:
    """A scenario read from its file, which a script may change before running it: FMU
    parameters (:meth:`set`), the stop time, the step size, the algorithm and which variants
    run. The file is not touched; the changes are applied as if the file said them, and are
    checked as the file's own values are: every change raises :class:`InputError` with the
    line the command line would print for that value in the file."""

    def __init__(self, spec):
        self._spec = spec
        self._variants: list[str] | None = None

    # the engine's view -------------------------------------------------------------

    @property
    def spec(self):
        """The engine's description of the scenario (``quadfmu.orchestrator.ScenarioSpec``),
        with the changes applied."""
        return self._spec

    @property
    def name(self) -> str:
        """The scenario's name (``[scenario] name``, else the file's stem)."""
        return self._spec.name

    @property
    def file(self) -> str:
        """The file name used in messages."""
        return self._spec.file

    @property
    def path(self) -> Path | None:
        """The scenario file."""
        return self._spec.path

    @property
    def description(self) -> str:
        """The scenario's one-line description."""
        return self._spec.description

    # [scenario] ---------------------------------------------------------------------

    @property
    def stop_time(self) -> float:
        """The stop time [s]; settable (a whole number of steps after the start time)."""
        return self._spec.stop_time

    @stop_time.setter
    def stop_time(self, value: float) -> None:
        self._change(lambda d: d.setdefault("scenario", {}).__setitem__("stop_time", value))

    @property
    def step_size(self) -> float:
        """The communication step size [s]; settable."""
        return self._spec.step_size

    @step_size.setter
    def step_size(self, value: float) -> None:
        self._change(lambda d: d.setdefault("scenario", {}).__setitem__("step_size", value))

    @property
    def algorithm(self) -> str:
        """The co-simulation algorithm, ``"gauss-seidel"`` or ``"jacobi"``; settable."""
        return self._spec.algorithm

    @algorithm.setter
    def algorithm(self, value: str) -> None:
        self._change(lambda d: d.setdefault("scenario", {}).__setitem__("algorithm", value))

    # variants -----------------------------------------------------------------------

    @property
    def variants(self) -> list[str]:
        """The names of the scenario's variants (empty for a single system)."""
        return list(self._spec.variants)

    @property
    def selected(self) -> list[str] | None:
        """The variants a run runs (None: all of them); settable to a list of names."""
        return None if self._variants is None else list(self._variants)

    @selected.setter
    def selected(self, names: Iterable[str] | None) -> None:
        if names is None:
            self._variants = None
            return
        names = [names] if isinstance(names, str) else list(names)
        for v in names:
            if v not in self._spec.variants:
                raise InputError(str(ScenarioError(self.file, "variants", f"unknown variant {v!r}")))
        self._variants = names

    # parameters ---------------------------------------------------------------------

    @property
    def fmus(self) -> dict[str, str]:
        """FMU key -> model name (or .fmu path) of the base system."""
        return {k: s.fmu for k, s in self._spec.fmus.items()}

    def parameters(self, variant: str | None = None) -> dict[str, Any]:
        """``"fmu.parameter"`` -> value of every start value the scenario sets (of the base
        system, or of ``variant`` with its changes), for the FMU's model where it is named by
        its model (``models``) and for the scenario's algorithm (``algorithms``); the FMUs'
        defaults are not listed."""
        if variant is not None and variant not in self._spec.variants:
            raise InputError(str(ScenarioError(self.file, "variants", f"unknown variant {variant!r}")))
        return {f"{k}.{p}": v for k, s in self._spec.fmus_for_variant(variant).items()
                for p, (v, _) in s.parameters_for("" if s.is_path else s.fmu, self._spec.algorithm).items()}

    def get(self, name: str, variant: str | None = None) -> Any:
        """The start value the scenario sets for ``"fmu.parameter"`` (a ``KeyError`` when it
        sets none: the FMU's own default applies)."""
        return self.parameters(variant)[name]

    def set(self, name: str, value: Any) -> "Scenario":
        """Give the FMU parameter (or input) ``name``, ``"fmu.variable"`` such as
        ``"plant.m"``, the start value ``value``, in the base system and in every variant that
        sets it too. A parameter that names a file takes a path (relative paths from the
        current folder). Checked at once against the FMUs' model descriptions: an unknown FMU
        or variable, or a value of the wrong type, raises :class:`InputError`. Returns the
        scenario, so calls chain."""
        return self.update({name: value})

    def update(self, values: Mapping[str, Any]) -> "Scenario":
        """:meth:`set` for several parameters at once (``"fmu.variable"`` -> value), and the
        scenario keys ``stop_time``, ``step_size``, ``algorithm``; checked together."""
        def apply(data: dict) -> None:
            for name, value in values.items():
                if name in _SCENARIO_KEYS:
                    data.setdefault("scenario", {})[name] = value
                else:
                    self._put(data, name, value)
        self._change(apply, check=any(n not in _SCENARIO_KEYS for n in values))
        return self

    def swap(self, slot: str, fmu, adapter: bool | Mapping[str, Mapping[str, Any]] = True,
             parameters: Mapping[str, Any] | None = None, instance: str | None = None) -> "Scenario":
        """Put the FMU ``fmu`` (a path to an FMI 2.0 co-simulation FMU, or the name of a model
        the application has: quadfmu's, or a native counterpart such as ``"CounterpartPlant"``)
        in the slot ``slot`` of the base system (``"plant"``, ``"attitude"``, ...: the FMU whose
        ``slot`` key names it, or ``instance``), as ``quadfmu slot SLOT FILE.fmu --write``
        writes it (docs/swapping.md): its variables are matched to the slot's contract, the
        connections go to the variables they match, through the conventions adapter where the
        FMU's conventions differ (``adapter``: True; a mapping adapter instance -> parameters
        over the match's; False: no adapter, and a port that needs one raises), the metrics
        read the new endpoints (one whose signal the FMU lacks is n/a), and under Jacobi the
        controller is told the adapters' lag. ``parameters`` are the FMU's own start values.
        The scenario's variants are left out. A required port the FMU lacks raises
        :class:`InputError` naming it. Returns the scenario, so calls chain."""
        from quadfmu import slotmatch, swap as swapping
        from quadfmu.fmus.slots import slots
        from quadfmu.orchestrator.reader import _merge

        if isinstance(fmu, os.PathLike) or str(fmu).lower().endswith(".fmu"):
            path, ref = Path(fmu).expanduser().resolve(), None
        else:
            try:
                path, ref = Path(application_models()[str(fmu)]), str(fmu)
            except KeyError:
                raise InputError(f"{self.file}: swap: {fmu!r} is neither an .fmu file nor a model quadfmu "
                                 "has") from None
            except UsageError as e:
                raise _one_line(e) from None
        try:
            m = slotmatch.match(slot, path)
            model = slotmatch.read_fmu(path)
        except slotmatch.BadInput as e:
            raise InputError(f"quadfmu slot: {e}") from None
        if not m.ok:
            raise InputError(f"{path}: the {slot} slot's required port(s) {', '.join(m.missing)} cannot be "
                             "matched (quadfmu slot lists what is missing)")
        ref = ref or known_model_name(path, model.model_name) or str(path)
        try:
            system = _resolved(self._spec)
            plan = swapping.plan_swap(self._spec, system, slots()[slot], m, model, ref, instance, adapter,
                                      parameters)
        except (swapping.SwapError, ScenarioError) as e:
            raise InputError(str(e)) from None
        data = _merge(copy.deepcopy(self._spec.source), copy.deepcopy(plan.overlay), self._spec.file)
        self._variants = None
        self._change(lambda d: (d.clear(), d.update(data)))
        return self

    def copy(self) -> "Scenario":
        """An independent copy (changes to one do not reach the other)."""
        other = Scenario(copy.deepcopy(self._spec))
        other._variants = self.selected
        return other

    def _put(self, data: dict, name: str, value: Any) -> None:
        fmu, dot, var = str(name).partition(".")
        if not dot or not fmu or not var:
            raise InputError(f"{self.file}: {name}: expected FMU.VARIABLE, such as 'plant.m'")
        if fmu not in self._spec.fmus:
            from quadfmu.orchestrator.reader import _suggest
            raise InputError(str(ScenarioError(self.file, f"fmus.{fmu}",
                                               f"unknown FMU {fmu!r} ({_suggest(fmu, self._spec.fmus)})")))
        if isinstance(value, Path) or var in self._spec.fmus[fmu].files:
            if isinstance(value, (str, Path)) and str(value).strip():
                value = str(Path(value).expanduser().resolve())
        base = self._spec.fmus[fmu]
        table = data["fmus"][fmu]
        table.setdefault("files" if var in base.files else "parameters", {})[var] = value
        for vname, vspec in self._spec.variants.items():
            entry = vspec.fmus.get(fmu, {})
            if var in entry.get("parameters", {}):
                vtable = data["variants"][vname]["fmus"][fmu]
                vtable.setdefault("files" if var in entry.get("files", ()) else "parameters", {})[var] = value

    def _change(self, apply: Callable[[dict], None], check: bool = True) -> None:
        data = copy.deepcopy(self._spec.source)
        apply(data)
        try:
            spec = _parse_scenario(data, file=self._spec.file, base_dir=_base_dir(self._spec),
                                   path=self._spec.path)
            if check:
                _check_variables(spec)
        except ScenarioError as e:
            raise InputError(str(e)) from None
        self._spec = spec

    def __repr__(self) -> str:
        return f"<quadfmu.Scenario {self.name!r} from {self.file}>"


def _base_dir(spec) -> Path:
    for s in spec.fmus.values():
        return s.base_dir
    return Path(spec.path).resolve().parent if spec.path else Path.cwd()


def _refs(spec, fmus) -> dict[str, tuple[Any, Any]] | None:
    """(class or path, model info) of each FMU, from the quadfmu slave classes for quadfmu's model
    names, the native counterparts for theirs and the file for .fmu paths; None when one is
    neither (a model a run takes from an FMU folder, ``fmu_dir``)."""
    from quadfmu.interop import counterparts
    from quadfmu.orchestrator.master import resolve_fmus

    classes = engine.LazyModels(slave_classes)
    named = {k: s for k, s in fmus.items() if not s.is_path and s.fmu not in counterparts.COUNTERPARTS}
    native = {k: s for k, s in fmus.items() if not s.is_path and s.fmu in counterparts.COUNTERPARTS}
    files = {k: s for k, s in fmus.items() if s.is_path}
    if any(s.fmu not in classes for s in named.values()) or any(not s.path.is_file() for s in files.values()):
        return None
    refs = {}
    if named:
        refs.update(resolve_fmus(spec, named, classes, in_process=True))
    if native:
        refs.update(resolve_fmus(spec, native, application_models(), in_process=False))
    if files:
        refs.update(resolve_fmus(spec, files, None, in_process=False))
    return refs


def _check_variables(spec) -> None:
    """Every variable reference of every variant against the model descriptions, the checks
    of a run without running (:func:`_refs`), and quadfmu's check of the FMUs in its slots. A
    variant with a model that a run takes from an FMU folder is left to the run to check."""
    from quadfmu.orchestrator.resolve import resolve_system

    for variant in list(spec.variants) or [None]:
        fmus = spec.fmus_for_variant(variant)
        refs = _refs(spec, fmus)
        if refs is None:
            continue
        check_slots(spec, fmus, refs, None)
        system = resolve_system(spec, {k: info for k, (_, info) in refs.items()}, variant, fmus)
        check_slots(spec, fmus, refs, system)


def _resolved(spec):
    """The base system of a scenario, resolved against its FMUs' model descriptions."""
    from quadfmu.orchestrator.resolve import resolve_system
    refs = _refs(spec, spec.fmus)
    if refs is None:
        raise InputError(f"{spec.file}: a model of the scenario is neither quadfmu's nor an .fmu file")
    return resolve_system(spec, {k: info for k, (_, info) in refs.items()}, None, spec.fmus)


def check_slots(spec, fmus, refs, system=None) -> None:
    """quadfmu's check of a system before a run: an FMU that names its slot and is not one of
    quadfmu's models has every required port of the slot's contract, and connects it
    (quadfmu.swap.check_slots); else a ScenarioError of one line naming the port."""
    from quadfmu import swap
    from quadfmu.fmus.slots import slots
    swap.check_slots(slots(), spec, fmus, refs, system)


def known_model_name(path: Path, model_name: str) -> str | None:
    """``model_name`` when the FMU file at ``path`` is the one the application builds under that
    name (a native counterpart or quadfmu's own, the same bytes), so that a scenario can name it
    by model rather than by a path; else None."""
    import hashlib
    from quadfmu.interop import counterparts
    if model_name not in counterparts.COUNTERPARTS and model_name not in _builder().SLAVES:
        return None
    try:
        built = Path(application_models()[model_name])
    except (KeyError, UsageError):
        return None
    digest = lambda p: hashlib.sha256(Path(p).read_bytes()).hexdigest()  # noqa: E731
    return model_name if built.is_file() and digest(built) == digest(path) else None


def load_scenario(name_or_path, **overrides) -> Scenario:
    """The scenario of a shipped scenario's name (``"lemniscate"``; see :func:`scenarios`),
    else of a file (a ``Path``, or a string with a folder or ``.toml``), with ``overrides``
    applied: ``stop_time``, ``step_size``, ``algorithm``, ``variants`` (the variants to run)
    and FMU parameters by name (``**{"plant.m": 0.6}``, or ``plant__m=0.6``). Raises
    :class:`InputError` for a scenario that does not exist or does not parse and for a bad
    override."""
    if isinstance(name_or_path, os.PathLike):
        path = Path(name_or_path)
    else:
        path = resolve_scenario_path(str(name_or_path), scenarios_dir())
    try:
        sc = Scenario(_read_scenario(path))
    except ScenarioError as e:
        raise InputError(str(e)) from None
    variants = overrides.pop("variants", None)
    if overrides:
        sc.update({k if k in _SCENARIO_KEYS else k.replace("__", "."): v for k, v in overrides.items()})
    if variants is not None:
        sc.selected = variants
    return sc


def _scenario(scenario) -> Scenario:
    return scenario if isinstance(scenario, Scenario) else load_scenario(scenario)


# --------------------------------------------------------------------------- runs


class Result:
    """What a run gives: the verdict, the metrics and the recorded signals (what
    ``quadfmu run`` writes to metrics.json and timeseries.csv). A scenario with variants
    gives one :class:`Result` per variant in :attr:`variants`; its own :attr:`time` and
    :attr:`signals` are those of its variants, not its own. ``out`` is the folder the
    results were written to (None: nothing written), ``variant`` the variant a result is of
    (None: the whole run)."""

    def __init__(self, scenario: Scenario, outcome, out: Path | None, variant: str | None = None):
        self._scenario = scenario
        self._outcome = outcome
        self.out = out
        self.variant = variant

    @property
    def raw(self):
        """The engine's result (``RunResult``, or ``VariantsResult`` with variants)."""
        return self._outcome

    @property
    def variants(self) -> dict[str, "Result"]:
        """Variant name -> its result (empty for a scenario without variants)."""
        runs = getattr(self._outcome, "variants", None)
        if not isinstance(runs, dict):
            return {}
        out = None if self.out is None else self.out
        return {n: Result(self._scenario, r, None if out is None else out / n, n) for n, r in runs.items()}

    @property
    def passed(self) -> bool:
        """True when the run completed and every criterion (and comparison) passed."""
        return bool(self._outcome.passed)

    @property
    def status(self) -> str:
        """``"completed"``, ``"failed"`` (an FMU refused a call) or ``"diverged"`` (the
        abort guard stopped the run)."""
        return str(self._outcome.status)

    @property
    def message(self) -> str:
        """Why the run did not complete ('' when it did)."""
        return self._outcome.message

    @property
    def bad_input(self) -> bool:
        """True when an FMU refused its parameters (at instantiation or initialization)."""
        return bool(self._outcome.bad_input)

    @property
    def bad_input_line(self) -> str | None:
        """The one line ``quadfmu run`` prints on stderr for :attr:`bad_input` (else None)."""
        return engine.bad_input_line(self._scenario.spec, self._outcome)

    @property
    def criteria(self) -> list[dict[str, Any]]:
        """Each criterion: name, metric, value, op, limit, passed (and the variant, with
        variants), as in metrics.json."""
        if self.variants:
            return [dict(c, variant=n) for n, r in self.variants.items() for c in r.criteria]
        return [c.as_dict() for c in self._outcome.criteria]

    @property
    def comparisons(self) -> list[dict[str, Any]]:
        """The comparisons between variants, as in metrics.json (empty without variants)."""
        return [c.as_dict() for c in getattr(self._outcome, "comparisons", [])]

    @property
    def metrics(self) -> dict[str, Any]:
        """Metric name -> value (a float, or a list for per-axis metrics); with variants,
        variant name -> that dict."""
        if self.variants:
            return {n: r.metrics for n, r in self.variants.items()}
        return {name: m.value for name, m in self._outcome.metrics.items()}

    def _single(self):
        if self.variants:
            raise InputError(f"{self._scenario.file}: the scenario has variants "
                             f"({', '.join(self.variants)}): use result.variants[NAME]")
        return self._outcome

    @property
    def time(self):
        """The communication points [s], a numpy array (timeseries.csv's ``time``)."""
        return self._single().time

    @property
    def signals(self) -> dict[str, Any]:
        """Column name of timeseries.csv (``"fmu.variable"``) -> numpy array over :attr:`time`."""
        return self._single().signals

    def to_pandas(self):
        """The signals as a pandas DataFrame indexed by time (needs pandas)."""
        try:
            import pandas as pd
        except ImportError:
            raise ImportError("Result.to_pandas needs pandas: pip install pandas") from None
        run = self._single()
        frame = pd.DataFrame(run.values, columns=list(run.names), index=run.time)
        frame.index.name = "time"
        return frame

    @property
    def plots(self) -> list[str]:
        """The names of the scenario's plots (their files' stems), for :meth:`plot`."""
        return [Path(p.file).stem for p in self._scenario.spec.plots]

    def plot(self, name: str, path=None) -> Path:
        """Draw the scenario's plot ``name`` (a name of :attr:`plots`, or its file name) as
        a PNG at ``path`` (default: the run's folder, else a temporary folder); returns it."""
        from quadfmu.orchestrator import outputs

        specs = {Path(p.file).stem: p for p in self._scenario.spec.plots}
        specs.update({p.file: p for p in self._scenario.spec.plots})
        if name not in specs:
            raise InputError(f"{self._scenario.file}: plots: no plot {name!r} (the scenario's plots: "
                             f"{', '.join(self.plots) or 'none'})")
        spec = specs[name]
        if path is None:
            folder = self.out if self.out is not None else Path(tempfile.mkdtemp(prefix="quadfmu-plot-"))
            path = folder / spec.file
        path = Path(path)
        path.parent.mkdir(parents=True, exist_ok=True)
        runs = getattr(self._outcome, "variants", None)
        if isinstance(runs, dict):
            labels = {n: self._scenario.spec.variants[n].label for n in runs}
            outputs.plot_variants(spec, runs, labels, path)
        else:
            outputs.plot_single(spec, self._outcome, path)
        return path

    def summary(self) -> str:
        """The summary table ``quadfmu run`` prints."""
        from quadfmu.orchestrator import outputs
        return outputs.format_summary(self._scenario.spec, self._outcome)

    def __repr__(self) -> str:
        return f"<quadfmu.Result {self._scenario.name!r}: {self.status}, passed={self.passed}>"


def run(scenario, in_process: bool = False, out=None, *, algorithm: str | None = None,
        variants: Sequence[str] | None = None, plots: bool = True, fmu_dir=None) -> Result:
    """Run a scenario (a :class:`Scenario`, a file or a shipped scenario's name) and
    evaluate its metrics and criteria: through the quadfmu FMUs (built once and cached), or
    with ``in_process=True`` through their slave classes called directly (faster, the same
    numbers), or through the FMUs of the folder ``fmu_dir``. With ``out`` the results go
    there as ``quadfmu run --out`` writes them (timeseries.csv, metrics.json, the plots
    unless ``plots=False``). ``algorithm`` overrides the scenario's; ``variants`` runs only
    those (default: the scenario's :attr:`Scenario.selected`, else all). Raises
    :class:`InputError` on bad input found before the run; an FMU refusing its parameters
    is a result with :attr:`Result.bad_input`."""
    from quadfmu.orchestrator.master import run_scenario

    sc = _scenario(scenario)
    out = None if out is None else Path(out)
    try:
        resolver = _resolver(in_process, fmu_dir)
        outcome = run_scenario(sc.spec, resolver=resolver, out_dir=out, algorithm=algorithm,
                               in_process=in_process,
                               variants=variants if variants is not None else sc.selected,
                               plots=plots, check=check_slots)
    except (ScenarioError, UsageError) as e:
        raise _one_line(e) from None
    return Result(sc, outcome, out)


# --------------------------------------------------------------------------- sweeps


class SweepRows(list):
    """The rows of a sweep, one dict per run (the columns of runs.csv: the design's values,
    ``status``, ``passed``, ``metric:NAME``, ``criterion:NAME``, ...). ``out`` is the
    folder of runs.csv and summary.md, ``summary`` the summary (pass rate, worst runs,
    percentiles) as a dict, ``result`` the engine's ``SweepResult``."""

    def __init__(self, result):
        super().__init__(result.rows)
        self.result = result
        self.out = result.out_dir
        self.summary = result.summary

    @property
    def passed(self) -> int:
        """How many runs passed every criterion."""
        return self.result.passed


def sweep(scenario, grid=None, sample=None, *, samples: int | None = None, seed: int | None = None,
          tie=None, workers: int | None = None, dask: str | None = None, out=None,
          resume: bool = False, overwrite: bool = False, plots: bool = True,
          algorithm: str | None = None, fmu_dir=None, map=None, color: str | None = None,
          progress: bool = False, echo: Callable[[str], None] | None = None) -> SweepRows:
    """Run a scenario over a design of parameter values, as ``quadfmu sweep`` does, and
    return its rows. ``grid`` maps a name (``"fmu.parameter"`` or ``"variant"``) to a list of
    values (taken as they are: numbers, booleans, strings), one value, or a range text
    (``"0.5:0.6:5"``, ``"log:1e-3:1e-1:5"``); ``sample`` maps a name to a distribution
    (``"uniform(-1, 1)"``, ``"normal(0, 0.1)"``), drawn ``samples`` times with ``seed``;
    ``tie`` maps a parameter to the axis whose value it takes; ``map`` names the two axes of
    the pass/fail map, ``color`` its metric. The scenario's ``[sweep]`` table is the design's
    start, as on the command line. The runs go to ``workers`` processes (default: one per
    core; 1: this process; a script with more must call this under ``if __name__ ==
    "__main__":``) or to a Dask cluster (``dask="local"`` or a scheduler's address). Rows go
    to ``out`` (default ``out/<scenario>-sweep``) as each run ends; ``resume`` keeps the rows
    there, ``overwrite`` starts again. Raises :class:`InputError` on bad input, before any
    run."""
    from quadfmu.orchestrator.sweep import command as sweep_command
    from quadfmu.orchestrator.sweep.design import design_of

    sc = _scenario(scenario)
    b = _builder()
    compiled = b.use_compiled_models() == "compiled"
    try:
        design = design_of(grid=grid, sample=sample, tie=tie, samples=samples, seed=seed,
                           map_axes=map, color=color)
        result = sweep_command.sweep_scenario(
            sc.spec, design, lambda: _resolver(False, fmu_dir), out=out, workers=workers, dask=dask,
            resume=resume, overwrite=overwrite, plots=plots, algorithm=algorithm,
            worker_init=b.use_compiled_models if compiled else None, echo=echo, progress=progress)
    except Exception as e:
        line = sweep_command.bad_input_line(e)
        if line is None:
            raise
        raise InputError(line) from None
    return SweepRows(result)


# --------------------------------------------------------------------------- builds


def build(out, standalone: bool = False, pure: bool = False) -> dict[str, Path]:
    """Build every quadfmu FMU into the folder ``out`` (model name -> .fmu path), as
    ``quadfmu build --out`` does: with the compiled models when a C compiler is there, or
    only the Python source with ``pure=True``. ``standalone=True`` builds FMUs that carry their
    own Python runtime (docs/standalone.md); where that runtime cannot be made here (no
    shared libpython, no ``strip``), an ``InputError`` says why in one line."""
    b = _builder()
    if standalone:
        try:
            return _standalone_build(lambda: b.build_all(out, pure=pure, standalone=True))
        except UsageError as e:
            raise _one_line(e) from None
    return b.build_all(out, pure=pure)
