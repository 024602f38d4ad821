"""The design of a sweep: axes, ties, and the design points they give.

An axis is a parameter of an FMU of the scenario (``fmu.parameter``, any parameter or
input that takes a start value) or the scenario's variant (``variant``). It is

* a grid axis, with its values written as
    ``a:b:n``            n points from a to b, both included, evenly spaced;
    ``log:a:b:n``        n points from a to b, evenly spaced in log (a, b of one sign);
    ``[v1, v2, ...]``    the listed values (numbers, true/false, or words);
    ``v``                one value;
* or a random axis, drawn from
    ``uniform(lo, hi)``, ``normal(mu, sigma)``, ``loguniform(lo, hi)``,
    ``choice(v1, v2, ...)``.

The design points are the Cartesian product of the grid axes (the first axis varies
slowest) crossed with ``samples`` random draws: draw i gives the same values of the
random axes at every grid point (common random numbers), so the runs at two grid
points differ in the grid values only. Each random axis draws from its own stream,
seeded by the design's seed and the axis name: adding an axis leaves the values of the
others unchanged, and more samples keep the first ones. A tie ``target = source``
gives the parameter ``target`` the value that the axis ``source`` takes at each point.

Every point has a run id: a hash of its axis values (and, with random axes, of the
seed and the draw's index), so that the same design always gives the same ids and
``--resume`` can find the points already run whatever their order in the file.
"""
from __future__ import annotations

import hashlib
import itertools
import json
import math
import numbers
import os
import re
import zlib
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Callable, Iterable, Mapping, Sequence

import numpy as np

from quadfmu.orchestrator import Scenario, ScenarioError
from quadfmu.orchestrator.resolve import Variable
from quadfmu.orchestrator.units import model_info_from_fmu

__all__ = ["Axis", "Tie", "Design", "Point", "DesignError", "parse_grid_spec",
           "parse_sample_spec", "parse_cli_design", "design_of", "parse_file_design", "merge_designs",
           "ModelVariables", "read_model_variables", "check_design", "DISTRIBUTIONS",
           "VARIANT_AXIS"]

VARIANT_AXIS = "variant"
DISTRIBUTIONS = ("uniform", "normal", "loguniform", "choice")
DEFAULT_SEED = 0


class DesignError(Exception):
    """A bad design item, reported as one line that names it (exit code 2)."""

    def __init__(self, where: str, message: str):
        self.where = where
        self.message = " ".join(message.split())
        super().__init__(f"{where}: {self.message}")


# --------------------------------------------------------------------------- data


@dataclass(frozen=True)
class Axis:
    name: str                      # "fmu.parameter" or "variant"
    kind: str                      # "grid" | "random"
    where: str                     # how the item was given, for messages
    values: tuple = ()             # grid: the values, in order
    dist: str = ""                 # random: one of DISTRIBUTIONS
    args: tuple = ()               # random: the distribution's arguments

    @property
    def fmu(self) -> str:
        return self.name.partition(".")[0]

    @property
    def parameter(self) -> str:
        return self.name.partition(".")[2]

    @property
    def is_variant(self) -> bool:
        return self.name == VARIANT_AXIS

    def describe(self) -> str:
        if self.kind == "grid":
            shown = ", ".join(_show(v) for v in self.values[:6])
            more = ", ..." if len(self.values) > 6 else ""
            return f"{self.name}: {len(self.values)} values [{shown}{more}]"
        return f"{self.name}: {self.dist}({', '.join(_show(a) for a in self.args)})"

    def support(self) -> tuple:
        """Every value the axis can take (grid values, choices), or () when continuous."""
        if self.kind == "grid":
            return self.values
        return self.args if self.dist == "choice" else ()

    def as_dict(self) -> dict[str, Any]:
        d: dict[str, Any] = {"name": self.name, "kind": self.kind}
        if self.kind == "grid":
            d["values"] = list(self.values)
        else:
            d["distribution"] = self.dist
            d["args"] = list(self.args)
        return d


@dataclass(frozen=True)
class Tie:
    target: str                    # "fmu.parameter"
    source: str                    # an axis name
    where: str


@dataclass(frozen=True)
class Point:
    """One run of the sweep: the value of every axis and tied parameter."""
    run_id: str
    sample: int | None             # the random draw's index, None without random axes
    values: tuple[tuple[str, Any], ...]     # (name, value): axes, then tie targets

    def value(self, name: str) -> Any:
        for n, v in self.values:
            if n == name:
                return v
        raise KeyError(name)

    @property
    def variant(self) -> str | None:
        for n, v in self.values:
            if n == VARIANT_AXIS:
                return v
        return None

    def parameters(self) -> dict[str, dict[str, Any]]:
        """fmu key -> {parameter: value} of the parameters this point sets."""
        out: dict[str, dict[str, Any]] = {}
        for n, v in self.values:
            if n != VARIANT_AXIS:
                fmu, _, par = n.partition(".")
                out.setdefault(fmu, {})[par] = v
        return out


@dataclass
class Design:
    grid: list[Axis] = field(default_factory=list)
    random: list[Axis] = field(default_factory=list)
    samples: int | None = None
    seed: int | None = None
    ties: list[Tie] = field(default_factory=list)
    map_axes: tuple[str, str] | None = None      # the two axes of the pass/fail map
    color: str | None = None                     # the metric shown as the map's colour
    samples_where: str = "--samples"
    map_where: str = "--map"
    color_where: str = "--color"

    @property
    def axes(self) -> list[Axis]:
        return self.grid + self.random

    def axis(self, name: str) -> Axis | None:
        return next((a for a in self.axes if a.name == name), None)

    @property
    def columns(self) -> list[str]:
        """The design's columns of a row: every axis, then every tie target."""
        return [a.name for a in self.axes] + [t.target for t in self.ties]

    @property
    def n_samples(self) -> int:
        return (self.samples or 0) if self.random else 1

    @property
    def n_points(self) -> int:
        n = self.n_samples
        for a in self.grid:
            n *= len(a.values)
        return n

    @property
    def effective_seed(self) -> int:
        return DEFAULT_SEED if self.seed is None else self.seed

    def draws(self) -> dict[str, list[Any]]:
        """The values of each random axis, draw by draw."""
        n = self.n_samples if self.random else 0
        return {a.name: _draw(a, self.effective_seed, n) for a in self.random}

    def points(self) -> list[Point]:
        """Every design point, the grid product (first axis slowest) by the draws."""
        draws = self.draws()
        grid_names = [a.name for a in self.grid]
        random_names = [a.name for a in self.random]
        out: list[Point] = []
        for combo in itertools.product(*(a.values for a in self.grid)):
            for i in range(self.n_samples):
                values = list(zip(grid_names, combo))
                if self.random:
                    values += [(n, draws[n][i]) for n in random_names]
                sample = i if self.random else None
                by_name = dict(values)
                values += [(t.target, by_name[t.source]) for t in self.ties]
                out.append(Point(_run_id(values[:len(grid_names) + len(random_names)],
                                         sample, self.effective_seed if self.random else None),
                                 sample, tuple(values)))
        return out

    def as_dict(self) -> dict[str, Any]:
        return {"grid": [a.as_dict() for a in self.grid],
                "random": [a.as_dict() for a in self.random],
                "samples": self.n_samples if self.random else None,
                "seed": self.effective_seed if self.random else None,
                "ties": [{"target": t.target, "source": t.source} for t in self.ties],
                "points": self.n_points}

    def describe(self) -> list[str]:
        lines = [f"grid {a.describe()}" for a in self.grid]
        lines += [f"random {a.describe()}" for a in self.random]
        if self.random:
            lines.append(f"{self.n_samples} samples, seed {self.effective_seed}")
        lines += [f"tie {t.target} = {t.source}" for t in self.ties]
        return lines


def _run_id(values: Sequence[tuple[str, Any]], sample: int | None, seed: int | None) -> str:
    key = json.dumps({"values": [[n, v] for n, v in values], "sample": sample, "seed": seed},
                     sort_keys=True, separators=(",", ":"))
    return hashlib.sha256(key.encode("utf-8")).hexdigest()[:16]


def _rng(seed: int, name: str) -> np.random.Generator:
    ss = np.random.SeedSequence(seed, spawn_key=(zlib.crc32(name.encode("utf-8")),))
    return np.random.Generator(np.random.PCG64(ss))


def _draw(axis: Axis, seed: int, n: int) -> list[Any]:
    rng = _rng(seed, axis.name)
    if axis.dist == "uniform":
        return [float(x) for x in rng.uniform(axis.args[0], axis.args[1], n)]
    if axis.dist == "normal":
        return [float(x) for x in rng.normal(axis.args[0], axis.args[1], n)]
    if axis.dist == "loguniform":
        lo, hi = axis.args
        sign = 1.0 if lo > 0 else -1.0
        u = rng.uniform(math.log(abs(lo)), math.log(abs(hi)), n)
        return [sign * float(math.exp(x)) for x in u]
    if axis.dist == "choice":
        idx = rng.integers(0, len(axis.args), n)
        return [axis.args[int(i)] for i in idx]
    raise ValueError(axis.dist)     # pragma: no cover


# --------------------------------------------------------------------------- grammar


_NUMBER_RE = re.compile(r"^[+-]?(\d+\.?\d*|\.\d+)([eE][+-]?\d+)?$")
_INT_RE = re.compile(r"^[+-]?\d+$")
_WORD_RE = re.compile(r"^[A-Za-z_][A-Za-z0-9_\-.]*$")
_DIST_RE = re.compile(r"^([A-Za-z_]\w*)\s*\((.*)\)$", re.S)


def _show(v: Any) -> str:
    if isinstance(v, bool):
        return "true" if v else "false"
    if isinstance(v, float):
        return f"{v:.6g}"
    return str(v)


def _scalar(text: str, where: str) -> Any:
    """One value: a number, true/false, a quoted string or a bare word."""
    t = text.strip()
    if not t:
        raise DesignError(where, "empty value")
    if len(t) >= 2 and t[0] == t[-1] and t[0] in "\"'":
        return t[1:-1]
    if t in ("true", "false"):
        return t == "true"
    if _INT_RE.match(t):
        return int(t)
    if _NUMBER_RE.match(t):
        return float(t)
    if t.lower() in ("nan", "inf", "+inf", "-inf", "infinity"):
        raise DesignError(where, f"{t!r}: values must be finite numbers")
    if _WORD_RE.match(t):
        return t
    raise DesignError(where, f"{t!r} is not a number, true/false or a word "
                             "(quote a string that has other characters)")


def _split_items(text: str, where: str) -> list[str]:
    """Split at commas outside quotes."""
    items, cur, quote = [], [], None
    for ch in text:
        if quote:
            cur.append(ch)
            if ch == quote:
                quote = None
        elif ch in "\"'":
            quote = ch
            cur.append(ch)
        elif ch == ",":
            items.append("".join(cur))
            cur = []
        else:
            cur.append(ch)
    if quote:
        raise DesignError(where, f"unclosed quote in {text!r}")
    items.append("".join(cur))
    if len(items) == 1 and not items[0].strip():
        return []
    return items


def _is_number(v: Any) -> bool:
    return isinstance(v, (int, float)) and not isinstance(v, bool)


def _kind(v: Any) -> str:
    return "boolean" if isinstance(v, bool) else "number" if _is_number(v) else "string"


def _check_values(values: Sequence[Any], where: str, what: str = "values") -> tuple:
    if not values:
        raise DesignError(where, f"empty range: no {what}")
    kinds = {_kind(v) for v in values}
    if len(kinds) > 1:
        raise DesignError(where, f"mixes {' and '.join(sorted(kinds))} {what}")
    for v in values:
        if _is_number(v) and not math.isfinite(v):
            raise DesignError(where, f"{v!r}: values must be finite numbers")
    seen: set = set()
    for v in values:
        key = (type(v) is bool, v)
        if key in seen:
            raise DesignError(where, f"the value {_show(v)} appears twice")
        seen.add(key)
    return tuple(values)


def _number(text: str, where: str, what: str) -> float:
    v = _scalar(text, where)
    if not _is_number(v):
        raise DesignError(where, f"{what} must be a number, got {text.strip()!r}")
    return float(v)


def _count(text: str, where: str) -> int:
    t = text.strip()
    if not _INT_RE.match(t):
        raise DesignError(where, f"the number of points must be a whole number, got {t!r}")
    n = int(t)
    if n < 1:
        raise DesignError(where, f"empty range: {n} points")
    return n


def parse_grid_spec(spec: Any, where: str) -> tuple:
    """The values of a grid axis from its text (or a TOML array or scalar)."""
    if isinstance(spec, list):
        return _check_values(list(spec), where)
    if isinstance(spec, (bool, int, float)):
        return _check_values([spec], where)
    if not isinstance(spec, str):
        raise DesignError(where, f"expected a range text or an array, got {type(spec).__name__}")
    text = spec.strip()
    if text.startswith("[") and text.endswith("]"):
        return _check_values([_scalar(x, where) for x in _split_items(text[1:-1], where)], where)
    if text[:1] in "\"'":
        return _check_values([_scalar(text, where)], where)
    if text.startswith("log:"):
        parts = text[4:].split(":")
        if len(parts) != 3:
            raise DesignError(where, f"expected log:FROM:TO:N, got {text!r}")
        a, b = _number(parts[0], where, "FROM"), _number(parts[1], where, "TO")
        n = _count(parts[2], where)
        if not (a > 0 and b > 0) and not (a < 0 and b < 0):
            raise DesignError(where, f"log spacing needs FROM and TO of one sign and non-zero, "
                                     f"got {a:g} and {b:g}")
        return _linear_or_log(a, b, n, where, log=True)
    if ":" in text:
        parts = text.split(":")
        if len(parts) != 3:
            raise DesignError(where, f"expected FROM:TO:N (or log:FROM:TO:N), got {text!r}")
        a, b = _number(parts[0], where, "FROM"), _number(parts[1], where, "TO")
        return _linear_or_log(a, b, _count(parts[2], where), where, log=False)
    return _check_values([_scalar(text, where)], where)


def _linear_or_log(a: float, b: float, n: int, where: str, log: bool) -> tuple:
    if n == 1:
        if a != b:
            raise DesignError(where, f"one point cannot span {a:g} to {b:g} (give N >= 2)")
        return (a,)
    if a == b:
        raise DesignError(where, f"empty range: FROM and TO are both {a:g}")
    xs = np.geomspace(a, b, n) if log else np.linspace(a, b, n)
    values = [float(x) for x in xs]
    values[0], values[-1] = a, b           # the ends exactly as written
    return _check_values(values, where)


def parse_sample_spec(spec: Any, where: str) -> tuple[str, tuple]:
    """(distribution, arguments) of a random axis from its text."""
    if not isinstance(spec, str):
        raise DesignError(where, "expected a distribution such as 'uniform(-1, 1)', got "
                                 f"{type(spec).__name__}")
    m = _DIST_RE.match(spec.strip())
    if not m:
        raise DesignError(where, f"expected a distribution NAME(ARGS) with NAME one of "
                                 f"{', '.join(DISTRIBUTIONS)}, got {spec.strip()!r}")
    dist, body = m.group(1), m.group(2)
    if dist not in DISTRIBUTIONS:
        raise DesignError(where, f"unknown distribution {dist!r} (one of {', '.join(DISTRIBUTIONS)})")
    items = _split_items(body, where)
    if dist == "choice":
        values = [_scalar(x, where) for x in items]
        return dist, _check_values(values, where, "choices")
    if len(items) != 2:
        names = {"uniform": "lo, hi", "normal": "mu, sigma", "loguniform": "lo, hi"}[dist]
        raise DesignError(where, f"{dist}({names}) takes 2 arguments, got {len(items)}")
    x, y = (_number(t, where, "an argument") for t in items)
    if not (math.isfinite(x) and math.isfinite(y)):
        raise DesignError(where, f"{dist}: arguments must be finite")
    if dist == "uniform" and not x < y:
        raise DesignError(where, f"uniform(lo, hi) needs lo < hi, got {x:g} and {y:g}")
    if dist == "normal" and not y > 0:
        raise DesignError(where, f"normal(mu, sigma) needs sigma > 0, got {y:g}")
    if dist == "loguniform" and not ((0 < x < y) or (x < y < 0)):
        raise DesignError(where, f"loguniform(lo, hi) needs lo < hi of one sign, non-zero, "
                                 f"got {x:g} and {y:g}")
    return dist, (x, y)


def _check_name(name: str, where: str) -> str:
    name = name.strip()
    if name == VARIANT_AXIS:
        return name
    fmu, dot, par = name.partition(".")
    if not dot or not fmu or not par:
        raise DesignError(where, f"expected FMU.PARAMETER or 'variant', got {name!r}")
    return name


def _split_item(item: str, option: str) -> tuple[str, str, str]:
    where = f"{option} {item}"
    name, eq, spec = item.partition("=")
    if not eq:
        raise DesignError(where, "expected NAME=VALUES")
    return _check_name(name, where), spec, where


# --------------------------------------------------------------------------- sources


def parse_cli_design(grid: Iterable[str] = (), sample: Iterable[str] = (),
                     tie: Iterable[str] = (), samples: int | None = None,
                     seed: int | None = None, map_axes: str | None = None,
                     color: str | None = None) -> Design:
    """The design given by --grid, --sample, --tie, --samples, --seed, --map, --color."""
    d = Design(samples=samples, seed=seed, color=color)
    for item in grid:
        name, spec, where = _split_item(item, "--grid")
        d.grid.append(Axis(name, "grid", where, values=parse_grid_spec(spec, where)))
    for item in sample:
        name, spec, where = _split_item(item, "--sample")
        dist, args = parse_sample_spec(spec, where)
        d.random.append(Axis(name, "random", where, dist=dist, args=args))
    for item in tie:
        target, spec, where = _split_item(item, "--tie")
        d.ties.append(Tie(target, _check_name(spec, where), where))
    if samples is not None and samples < 1:
        raise DesignError("--samples", f"must be >= 1, got {samples}")
    if map_axes is not None:
        parts = [p.strip() for p in map_axes.split(",")]
        if len(parts) != 2 or not all(parts):
            raise DesignError("--map", f"expected two axes X,Y, got {map_axes!r}")
        d.map_axes = (parts[0], parts[1])
    return d


def design_of(grid: Any = None, sample: Any = None, tie: Any = None, samples: int | None = None,
              seed: int | None = None, map_axes: Any = None, color: str | None = None) -> Design:
    """The design of Python values. ``grid`` maps a name (``"fmu.parameter"`` or
    ``"variant"``) to a list of values (taken as they are, as a TOML array's are), one value,
    or a range text (``"a:b:n"``, ``"log:a:b:n"``, ``"[v1, v2]"``); ``sample`` maps a name to
    a distribution text (``"uniform(-1, 1)"``); ``tie`` maps a parameter to the axis whose
    value it takes; ``map_axes`` is two axis names (or ``"X,Y"``). ``grid``, ``sample`` and
    ``tie`` may each be the command line's ``NAME=SPEC`` items instead (a string or a list of
    strings), read as :func:`parse_cli_design` reads them. A problem is a DesignError that
    names the item as the command line's option would (``--grid NAME=VALUES``)."""
    def items(given: Any) -> list[str]:
        if given is None or isinstance(given, Mapping):
            return []
        return [given] if isinstance(given, str) else [str(x) for x in given]

    axes = None
    if map_axes is not None and not isinstance(map_axes, str):
        axes = [str(a) for a in map_axes]
        if len(axes) != 2:
            raise DesignError("--map", f"expected two axes X,Y, got {map_axes!r}")
        map_axes = None
    d = parse_cli_design(grid=items(grid), sample=items(sample), tie=items(tie), samples=samples,
                         seed=seed, map_axes=map_axes, color=color)
    if axes is not None:
        d.map_axes = (axes[0], axes[1])
    for name, value in (grid.items() if isinstance(grid, Mapping) else ()):
        where = f"--grid {name}={_text(value)}"
        d.grid.append(Axis(_check_name(str(name), where), "grid", where,
                           values=parse_grid_spec(_plain(value, where), where)))
    for name, value in (sample.items() if isinstance(sample, Mapping) else ()):
        where = f"--sample {name}={_text(value)}"
        dist, args = parse_sample_spec(value, where)
        d.random.append(Axis(_check_name(str(name), where), "random", where, dist=dist, args=args))
    for target, source in (tie.items() if isinstance(tie, Mapping) else ()):
        where = f"--tie {target}={_text(source)}"
        if not isinstance(source, str):
            raise DesignError(where, "expected the name of an axis, such as \"plant.m\"")
        d.ties.append(Tie(_check_name(str(target), where), _check_name(source, where), where))
    return d


def _plain(value: Any, where: str) -> Any:
    """A grid axis's Python value as TOML would give it: a range text as it is, a list (a
    tuple, a numpy array) of plain numbers, booleans and strings, or one such value."""
    if isinstance(value, str):
        return value
    if _is_sequence(value):
        return [_plain_value(v, where) for v in list(value)]
    return _plain_value(value, where)


def _is_sequence(value: Any) -> bool:
    """A list, a tuple or a numpy array of one dimension or more."""
    return isinstance(value, (list, tuple)) or getattr(value, "ndim", 0) > 0


def _plain_value(v: Any, where: str) -> Any:
    if hasattr(v, "item") and not isinstance(v, (str, bytes)):      # a numpy scalar
        v = v.item()
    if isinstance(v, (bool, str)):
        return v
    if isinstance(v, numbers.Integral):
        return int(v)
    if isinstance(v, numbers.Real):
        return float(v)
    if isinstance(v, os.PathLike):
        return os.fspath(v)
    raise DesignError(where, f"{v!r}: expected a number, true/false or a string")


def _text(value: Any) -> str:
    """An item's value as a message shows it."""
    if isinstance(value, str):
        return value
    if _is_sequence(value):
        return "[" + ", ".join(_text_value(v) for v in list(value)) + "]"
    return _text_value(value)


def _text_value(v: Any) -> str:
    if isinstance(v, bool):
        return "true" if v else "false"
    if isinstance(v, str):
        return json.dumps(v)
    return repr(v.item() if hasattr(v, "item") else v)


def _flatten(table: Mapping[str, Any], prefix: str = "") -> list[tuple[str, Any]]:
    out = []
    for k, v in table.items():
        if isinstance(v, dict):
            out += _flatten(v, f"{prefix}{k}.")
        else:
            out.append((f"{prefix}{k}", v))
    return out


_SWEEP_KEYS = ("grid", "sample", "tie", "samples", "seed", "map", "color")


def parse_file_design(table: Any, file: str) -> Design:
    """The design of a scenario file's [sweep] table (see the package docs)."""
    def err(key: str, message: str) -> ScenarioError:
        return ScenarioError(file, key, message)

    if not isinstance(table, dict):
        raise err("sweep", "expected a table")
    for k in table:
        if k not in _SWEEP_KEYS:
            raise err(f"sweep.{k}", "unknown key (known: " + ", ".join(_SWEEP_KEYS) + ")")
    d = Design(samples_where=f"{file}: sweep.samples", map_where=f"{file}: sweep.map",
               color_where=f"{file}: sweep.color")
    for sub in ("grid", "sample", "tie"):
        if sub in table and not isinstance(table[sub], dict):
            raise err(f"sweep.{sub}", f"expected a table ([sweep.{sub}])")

    def where(sub: str, name: str) -> str:
        return f"{file}: sweep.{sub}.{name}"

    try:
        for name, spec in _flatten(table.get("grid", {})):
            w = where("grid", name)
            d.grid.append(Axis(_check_name(name, w), "grid", w, values=parse_grid_spec(spec, w)))
        for name, spec in _flatten(table.get("sample", {})):
            w = where("sample", name)
            dist, args = parse_sample_spec(spec, w)
            d.random.append(Axis(_check_name(name, w), "random", w, dist=dist, args=args))
        for name, spec in _flatten(table.get("tie", {})):
            w = where("tie", name)
            if not isinstance(spec, str):
                raise DesignError(w, "expected the name of an axis, such as \"plant.m\"")
            d.ties.append(Tie(_check_name(name, w), _check_name(spec, w), w))
    except DesignError as e:
        raise ScenarioError(file, e.where.split(": ", 1)[1], e.message) from None
    for key in ("samples", "seed"):
        if key in table:
            v = table[key]
            if isinstance(v, bool) or not isinstance(v, int):
                raise err(f"sweep.{key}", f"expected a whole number, got {v!r}")
            if key == "samples" and v < 1:
                raise err("sweep.samples", f"must be >= 1, got {v}")
            if key == "seed" and v < 0:
                raise err("sweep.seed", f"must be >= 0, got {v}")
            setattr(d, key, v)
    if "map" in table:
        v = table["map"]
        if not (isinstance(v, list) and len(v) == 2 and all(isinstance(x, str) for x in v)):
            raise err("sweep.map", "expected two axis names, such as [\"plant.m\", \"plant.b_x\"]")
        d.map_axes = (v[0], v[1])
    if "color" in table:
        if not isinstance(table["color"], str):
            raise err("sweep.color", "expected a metric name")
        d.color = table["color"]
    return d


def merge_designs(base: Design, over: Design) -> Design:
    """The file's design with the command line's on top: an axis or tie of the same name
    is replaced, new ones are added; --samples, --seed, --map and --color replace."""
    names = {a.name for a in over.axes} | {t.target for t in over.ties}
    d = Design(grid=[a for a in base.grid if a.name not in names] + over.grid,
               random=[a for a in base.random if a.name not in names] + over.random,
               samples=over.samples if over.samples is not None else base.samples,
               seed=over.seed if over.seed is not None else base.seed,
               ties=[t for t in base.ties if t.target not in names] + over.ties,
               map_axes=over.map_axes or base.map_axes, color=over.color or base.color,
               samples_where=over.samples_where if over.samples is not None else base.samples_where,
               map_where=over.map_where if over.map_axes else base.map_where,
               color_where=over.color_where if over.color else base.color_where)
    return d


# --------------------------------------------------------------------------- checks


#: a variable of a model description, as the orchestrator reads it (name, type, causality,
#: variability, start, ...)
ModelVariable = Variable
ModelVariables = dict  # name -> ModelVariable


def read_model_variables(fmu: Path) -> dict[str, ModelVariable]:
    """The variables of an .fmu's modelDescription.xml (FMI 2.0), read by the orchestrator."""
    return dict(model_info_from_fmu(Path(fmu)).variables)


def _type_error(var: ModelVariable, value: Any) -> str | None:
    t = var.type
    if t == "Real":
        return None if _is_number(value) else "expected a number"
    if t in ("Integer", "Enumeration"):
        if isinstance(value, bool) or not _is_number(value) or not float(value).is_integer():
            return "expected whole numbers"
        if not -2**31 <= value < 2**31:
            return f"{_show(value)} does not fit a 32-bit integer"
        return None
    if t == "Boolean":
        return None if isinstance(value, bool) else "expected true or false"
    if t == "String":
        return None if isinstance(value, str) else "expected a string"
    return "variables of this type cannot be set"


def check_design(design: Design, scenario: Scenario,
                 variables: Callable[[str | None, str], Mapping[str, ModelVariable]]) -> Design:
    """Check the design against the scenario and the FMUs' model descriptions.

    ``variables(variant, fmu_key)`` gives the model variables of the FMU that the key
    names in that variant (None: the base system). Returns the design with the implicit
    variant axis added (all the scenario's variants, when it has some and the design
    does not choose). Raises DesignError naming the item.
    """
    names = [a.name for a in design.axes]
    for a in design.axes:
        if names.count(a.name) > 1:
            raise DesignError(a.where, f"{a.name!r} is given twice")
    if design.random and design.samples is None:
        raise DesignError(design.random[0].where, "random axes need a number of samples "
                                                  "(--samples N or samples = N in [sweep])")
    if design.samples is not None and not design.random:
        raise DesignError(design.samples_where, "samples without a random axis (give --sample)")
    variant_axis = design.axis(VARIANT_AXIS)
    if variant_axis is not None:
        if not scenario.variants:
            raise DesignError(variant_axis.where, "the scenario has no [variants]")
        for v in variant_axis.support():
            if v not in scenario.variants:
                raise DesignError(variant_axis.where, f"unknown variant {v!r} (the scenario's: "
                                                      + ", ".join(scenario.variants) + ")")
        if variant_axis.kind == "random" and variant_axis.dist != "choice":
            raise DesignError(variant_axis.where, "a variant axis takes a list of variants or choice(...)")
    elif scenario.variants:
        design = Design(grid=[Axis(VARIANT_AXIS, "grid", "the scenario's [variants]",
                                   values=tuple(scenario.variants))] + design.grid,
                        random=design.random, samples=design.samples, seed=design.seed,
                        ties=design.ties, map_axes=design.map_axes, color=design.color,
                        samples_where=design.samples_where, map_where=design.map_where,
                        color_where=design.color_where)
        variant_axis = design.grid[0]
    variants: list[str | None] = list(variant_axis.support()) if variant_axis else [None]

    def lookup(name: str, where: str, variant: str | None) -> ModelVariable:
        fmu, _, par = name.partition(".")
        if fmu not in scenario.fmus:
            raise DesignError(where, f"unknown FMU {fmu!r} (the scenario's: "
                                     + ", ".join(scenario.fmus) + ")")
        table = variables(variant, fmu)
        var = table.get(par)
        in_variant = f" in variant {variant!r}" if variant else ""
        if var is None:
            import difflib
            pool = [v.name for v in table.values() if v.causality in ("parameter", "input")]
            close = difflib.get_close_matches(par, pool, n=3, cutoff=0.6)
            hint = ("did you mean " + ", ".join(repr(c) for c in close) + "?") if close else \
                f"its parameters and inputs: {', '.join(pool[:30])}{', ...' if len(pool) > 30 else ''}"
            raise DesignError(where, f"unknown parameter {name!r}{in_variant} ({hint})")
        if var.causality not in ("parameter", "input"):
            raise DesignError(where, f"{name!r} is {'an' if var.causality[0] in 'aeiou' else 'a'} "
                                     f"{var.causality}{in_variant}; only parameters and inputs "
                                     "take start values")
        if var.variability == "constant":
            raise DesignError(where, f"{name!r} is a constant{in_variant}")
        return var

    for a in design.axes:
        if a.is_variant:
            continue
        for v in variants:
            var = lookup(a.name, a.where, v)
            if a.kind == "random" and a.dist != "choice":
                if var.type != "Real":
                    raise DesignError(a.where, f"{a.name!r} is {var.type}: {a.dist} draws real "
                                               "numbers (use choice(...))")
                continue
            for value in a.support():
                problem = _type_error(var, value)
                if problem:
                    raise DesignError(a.where, f"{a.name!r} is {var.type}: {problem}, "
                                               f"got {_show(value)}")
    axis_names = {a.name for a in design.axes}
    targets = [t.target for t in design.ties]
    for t in design.ties:
        if t.target == VARIANT_AXIS or t.source == VARIANT_AXIS:
            raise DesignError(t.where, "the variant cannot be tied")
        if targets.count(t.target) > 1:
            raise DesignError(t.where, f"{t.target!r} is tied twice")
        if t.target in axis_names:
            raise DesignError(t.where, f"{t.target!r} is an axis of the design; it cannot also be tied")
        if t.source not in axis_names:
            raise DesignError(t.where, f"the tie's source {t.source!r} is not an axis of the design "
                                       "(a fixed value is a one-value --grid)")
        src = design.axis(t.source)
        for v in variants:
            var = lookup(t.target, t.where, v)
            lookup(t.source, t.where, v)
            if src.kind == "random" and src.dist != "choice":
                if var.type != "Real":
                    raise DesignError(t.where, f"{t.target!r} is {var.type}; {t.source!r} draws "
                                               "real numbers")
                continue
            for value in src.support():
                problem = _type_error(var, value)
                if problem:
                    raise DesignError(t.where, f"{t.target!r} is {var.type}: {problem}, got "
                                               f"{_show(value)} from {t.source!r}")
    if design.map_axes is not None:
        for name in design.map_axes:
            if design.axis(name) is None:
                raise DesignError(design.map_where, f"{name!r} is not an axis of the design")
        if design.map_axes[0] == design.map_axes[1]:
            raise DesignError(design.map_where, "needs two different axes")
    if design.color is not None and design.color not in scenario.metrics:
        raise DesignError(design.color_where, f"unknown metric {design.color!r} (the scenario's: "
                                     + ", ".join(scenario.metrics) + ")")
    return design
