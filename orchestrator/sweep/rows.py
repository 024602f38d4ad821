"""Rows: one per run, with the design point, the run's status and its verdict.

Columns, in order:

    run_id                 the point's stable id (see design.Point)
    sample                 the random draw's index (empty without random axes)
    <axis>                 one per axis: "plant.m", "variant", ...
    <tie target>           one per tie: "position.m", ...
    status                 completed | failed | diverged
    passed                 every criterion passed and the run completed
    executed               false when the run gave no verdict: its worker died twice or the
                           harness raised; --resume runs these again
    message                the run's one-line message (why it failed or diverged)
    metric:NAME            one per scalar metric
    metric:NAME[SIGNAL]    one per component of a list metric (several signals, no reduce)
    criterion:NAME         true/false; empty when the criterion does not apply to the variant

``runs.csv`` is written row by row (flushed after each) in the order the runs finish;
numbers are written with Python's repr, which reads back bit for bit (nan, inf, -inf
included); true/false for booleans; an empty cell for no value. ``--resume`` reads it
back (when a run id appears more than once the last row counts) and, before it runs
anything, rewrites it without the lines of the rows it runs again (``executed =
false``) and without repeated run ids, so that every run id has one line in runs.csv
as in runs.parquet, which (with pyarrow) holds the same rows with typed columns.
Within one invocation a run id is written once: a second row of it is not written.
"""
from __future__ import annotations

import csv
import io
import math
import os
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Iterable, Mapping, Sequence

from quadfmu.orchestrator import ScenarioSpec

from .design import Design, Point

__all__ = ["Column", "Layout", "RowFile", "write_parquet", "parquet_available", "RowFileError"]

STATUSES = ("completed", "failed", "diverged")


class RowFileError(Exception):
    """runs.csv cannot be continued (other columns, unreadable): one line, exit code 2."""


@dataclass(frozen=True)
class Column:
    name: str
    type: str                     # "str" | "int" | "float" | "bool"
    role: str                     # "id" | "design" | "status" | "metric" | "criterion"
    key: str | None = None        # the metric's or the criterion's name
    component: int = 0            # metric columns: the component's index


def _value_type(values: Iterable[Any]) -> str:
    values = list(values)
    if values and all(isinstance(v, bool) for v in values):
        return "bool"
    if values and all(isinstance(v, str) for v in values):
        return "str"
    if values and all(isinstance(v, int) and not isinstance(v, bool) for v in values):
        return "int"
    return "float"


def metric_labels(scenario: ScenarioSpec, name: str) -> list[str] | None:
    """The component labels of a list metric (its signals), None for a scalar one."""
    spec = scenario.metrics[name]
    if len(spec.signals) > 1 and spec.reduce is None:
        return list(spec.signals)
    return None


class Layout:
    """The columns of the rows of one sweep, and the conversion of a run to a row."""

    def __init__(self, scenario: ScenarioSpec, design: Design):
        cols = [Column("run_id", "str", "id"), Column("sample", "int", "id")]
        types: dict[str, str] = {}
        for a in design.axes:
            support = a.support()
            types[a.name] = _value_type(support) if support else "float"
            cols.append(Column(a.name, types[a.name], "design"))
        for t in design.ties:
            cols.append(Column(t.target, types[t.source], "design"))
        cols += [Column("status", "str", "status"), Column("passed", "bool", "status"),
                 Column("executed", "bool", "status"), Column("message", "str", "status")]
        for name in scenario.metrics:
            labels = metric_labels(scenario, name)
            if labels is None:
                cols.append(Column(f"metric:{name}", "float", "metric", name, 0))
            else:
                cols += [Column(f"metric:{name}[{lab}]", "float", "metric", name, i)
                         for i, lab in enumerate(labels)]
        for c in scenario.criteria:
            cols.append(Column(f"criterion:{c.name}", "bool", "criterion", c.name))
        self.columns = cols
        self.names = [c.name for c in cols]
        self.by_name = {c.name: c for c in cols}
        self.design_columns = [c.name for c in cols if c.role == "design"]
        self.metric_columns = [c for c in cols if c.role == "metric"]
        self.criterion_columns = [c for c in cols if c.role == "criterion"]

    # -- rows from runs ---------------------------------------------------------

    def _base(self, point: Point) -> dict[str, Any]:
        row: dict[str, Any] = {n: None for n in self.names}
        row["run_id"] = point.run_id
        row["sample"] = point.sample
        for name, value in point.values:
            row[name] = value
        return row

    def row(self, point: Point, result: Any) -> dict[str, Any]:
        """The row of a finished run (a RunResult of the orchestrator)."""
        row = self._base(point)
        row["status"] = str(result.status)
        row["passed"] = bool(result.passed)
        row["executed"] = True
        row["message"] = " ".join(str(result.message or "").split())
        for c in self.metric_columns:
            m = result.metrics.get(c.key)
            comps = list(m.components) if m is not None else []
            row[c.name] = float(comps[c.component]) if c.component < len(comps) else math.nan
        got = {cr.name: bool(cr.passed) for cr in result.criteria}
        for c in self.criterion_columns:
            row[c.name] = got.get(c.key)
        return row

    def lost_row(self, point: Point, message: str) -> dict[str, Any]:
        """The row of a run that gave no verdict (its worker died, the harness raised)."""
        row = self._base(point)
        row.update(status="failed", passed=False, executed=False,
                   message=" ".join(message.split()))
        for c in self.metric_columns:
            row[c.name] = math.nan
        return row

    # -- text -------------------------------------------------------------------

    def encode(self, row: Mapping[str, Any]) -> list[str]:
        out = []
        for c in self.columns:
            v = row.get(c.name)
            if v is None:
                out.append("")
            elif isinstance(v, bool):
                out.append("true" if v else "false")
            elif isinstance(v, float):
                out.append(repr(v))
            else:
                out.append(str(v))
        return out

    def decode(self, cells: Sequence[str]) -> dict[str, Any]:
        row: dict[str, Any] = {}
        for c, text in zip(self.columns, cells):
            if c.type == "str":
                row[c.name] = text if (text or c.role != "id") else None
            elif text == "":
                row[c.name] = None
            elif c.type == "bool":
                if text not in ("true", "false"):
                    raise ValueError(f"column {c.name!r}: {text!r} is not true/false")
                row[c.name] = text == "true"
            elif c.type == "int":
                row[c.name] = int(text)
            else:
                row[c.name] = float(text)
        return row

    def line(self, row: Mapping[str, Any]) -> str:
        buf = io.StringIO()
        csv.writer(buf, lineterminator="\n").writerow(self.encode(row))
        return buf.getvalue()


class RowFile:
    """DIR/runs.csv, appended to row by row and flushed after each row."""

    def __init__(self, path: Path, layout: Layout, resume: bool):
        self.path = Path(path)
        self.layout = layout
        self.rows: dict[str, dict[str, Any]] = {}
        self._written: set[str] = set()
        if resume and self.path.exists():
            self._read()
            self._f = open(self.path, "a", encoding="utf-8", newline="")
        else:
            self._f = open(self.path, "w", encoding="utf-8", newline="")
            csv.writer(self._f, lineterminator="\n").writerow(layout.names)
            self._f.flush()

    def _read(self) -> None:
        data = self.path.read_bytes()
        if data and not data.endswith(b"\n"):
            # a row cut short when the sweep was killed while writing it: drop it
            cut = data.rfind(b"\n") + 1
            with open(self.path, "r+b") as f:
                f.truncate(cut)
            data = data[:cut]
        try:
            text = data.decode("utf-8")
        except UnicodeDecodeError as e:
            raise RowFileError(f"{self.path}: not UTF-8 text ({e})") from None
        reader = csv.reader(io.StringIO(text))
        header = next(reader, None)
        if header is None:
            with open(self.path, "w", encoding="utf-8", newline="") as f:
                csv.writer(f, lineterminator="\n").writerow(self.layout.names)
            return
        if header != self.layout.names:
            missing = [n for n in self.layout.names if n not in header]
            extra = [n for n in header if n not in self.layout.names]
            what = (f"it lacks {', '.join(missing[:3])}" if missing else
                    f"it has {', '.join(extra[:3])}" if extra else "its columns are in another order")
            raise RowFileError(f"{self.path}: its columns are not this sweep's ({what}); "
                               "choose another --out or --overwrite it")
        lines: dict[str, list[str]] = {}     # run id -> the cells of its last line
        count = 0
        for i, cells in enumerate(reader, start=2):
            if len(cells) != len(header):
                raise RowFileError(f"{self.path}: line {i} has {len(cells)} cells, "
                                   f"expected {len(header)}")
            try:
                row = self.layout.decode(cells)
            except ValueError as e:
                raise RowFileError(f"{self.path}: line {i}: {e}") from None
            count += 1
            rid = row["run_id"]
            self.rows.pop(rid, None)           # its place is that of its last line
            lines.pop(rid, None)
            self.rows[rid] = row
            lines[rid] = cells
        rerun = [rid for rid, r in self.rows.items() if not r["executed"]]
        if rerun or count != len(lines):
            for rid in rerun:
                del self.rows[rid], lines[rid]
            self._rewrite(list(lines.values()))

    def _rewrite(self, kept: list[list[str]]) -> None:
        """runs.csv with only these lines (the header first), replaced at once."""
        tmp = self.path.with_name(self.path.name + ".partial")
        with open(tmp, "w", encoding="utf-8", newline="") as f:
            w = csv.writer(f, lineterminator="\n")
            w.writerow(self.layout.names)
            w.writerows(kept)
            f.flush()
            os.fsync(f.fileno())
        os.replace(tmp, self.path)

    def write(self, row: Mapping[str, Any]) -> None:
        if row["run_id"] in self._written:
            return
        self._written.add(row["run_id"])
        self._f.write(self.layout.line(row))
        self._f.flush()
        self.rows[row["run_id"]] = dict(row)

    def close(self) -> None:
        if not self._f.closed:
            self._f.flush()
            os.fsync(self._f.fileno())
            self._f.close()


def parquet_available() -> bool:
    try:
        import pyarrow  # noqa: F401
        import pyarrow.parquet  # noqa: F401
    except ImportError:
        return False
    return True


def write_parquet(path: Path, layout: Layout, rows: Iterable[Mapping[str, Any]]) -> bool:
    """Write the rows to a Parquet file with typed columns; False without pyarrow."""
    if not parquet_available():
        return False
    import pyarrow as pa
    import pyarrow.parquet as pq

    types = {"str": pa.string(), "int": pa.int64(), "float": pa.float64(), "bool": pa.bool_()}
    rows = list(rows)
    arrays = [pa.array([r.get(c.name) for r in rows], type=types[c.type]) for c in layout.columns]
    table = pa.Table.from_arrays(arrays, schema=pa.schema([(c.name, types[c.type])
                                                           for c in layout.columns]))
    tmp = Path(str(path) + ".partial")
    pq.write_table(table, tmp)
    os.replace(tmp, path)
    return True
