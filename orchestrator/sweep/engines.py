"""Engines: the same design points run in this process, on a pool of worker processes,
or as tasks on a Dask distributed cluster; each calls :func:`point.run_point`.

Every engine hands each finished row to ``sink(row)`` in this process, in the order
the runs finish. A worker that dies (its process exits, a Dask worker is lost) costs
only the run it was doing: that run is tried once more, and then recorded as a row
with ``executed = false``. Ctrl-C raises KeyboardInterrupt here after the engine has
stopped its workers; the rows handed to ``sink`` so far are the sweep's result.

* ``run_serial``: this process. The first Ctrl-C lets the run in progress finish
  and stops after it; a second one stops at once (that run is not recorded).
* ``run_processes``: ``workers`` processes of the ``spawn`` start method, each
  making its WorkerContext once and then taking one point at a time (pythonfmu FMUs
  share one interpreter per process, so processes and not threads). Workers ignore
  SIGINT; the parent stops them.
* ``run_dask``: tasks on a Dask cluster (``"local"`` starts a LocalCluster of
  ``workers`` single-threaded worker processes, with the settings of DASK_QUIET). The
  job and the .fmu files go to every worker once, as a worker plugin (dask_tasks); a
  worker writes the files into its cache folder by content hash and runs one task at a
  time (a lock per process). A task carries a batch of points: one at first, then as
  many as run in about DASK_BATCH_S by the runs measured so far (short runs), and it
  returns their rows as tuples. At most as many tasks are in flight as the cluster has
  threads, so that a worker that dies takes only the runs of its task with it: they are
  run again, one point per task, and a point whose worker dies alone is tried once more.
  On a LocalCluster the scheduler gives up on a task at the first worker death
  (allowed-failures = 0); a remote scheduler keeps its own setting (it runs the task of a
  worker that died elsewhere itself, up to allowed-failures times), and the sweep retries
  once more. A scheduler that stays out of reach for DASK_LOST_S ends the sweep with
  DaskLost (the rows so far are kept; --resume continues).
"""
from __future__ import annotations

import collections
import contextlib
import logging
import multiprocessing
import multiprocessing.connection
import signal
import statistics
import sys
import time
import threading
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Callable, Iterable, Sequence

from quadfmu.orchestrator import ScenarioError

from .design import Point
from .point import SweepJob, WorkerContext, run_point

__all__ = ["run_serial", "run_processes", "run_dask", "DaskConnection", "EngineError", "DaskUnavailable",
           "DaskUnreachable", "DaskLost", "DASK_HINT", "RETRIES", "DASK_QUIET"]

Sink = Callable[[dict], None]
Note = Callable[[str], None]

#: times a run whose worker died is tried again before it is recorded as not executed
RETRIES = 1
DASK_HINT = "pip install 'quadfmu[sweep]' (or: pip install 'dask[distributed]')"


class EngineError(Exception):
    """The runs could not be executed (a worker could not start): exit code 1."""


class DaskUnavailable(Exception):
    """--dask without dask.distributed installed: exit code 2 with the install hint."""


class DaskUnreachable(Exception):
    """--dask ADDRESS that cannot be reached: exit code 2."""


class DaskLost(Exception):
    """The Dask scheduler went away during the sweep: exit code 1, --resume continues."""


def _lost_message(tries: int) -> str:
    return (f"not executed: the worker running it died, {tries} times "
            f"(the run was tried {tries} times)")


def _scenario_error(msg: Sequence[Any]) -> ScenarioError:
    return ScenarioError(msg[1], msg[2] or None, msg[3])


# --------------------------------------------------------------------------- this process


def run_serial(job: SweepJob, points: Iterable[Point], sink: Sink, note: Note = print) -> None:
    ctx = WorkerContext(job)
    state = {"asked": False, "forced": False}

    def on_sigint(signum, frame):
        if state["asked"]:
            state["forced"] = True
            raise KeyboardInterrupt
        state["asked"] = True
        note("stopping after the run in progress (Ctrl-C again to stop now)")

    main = threading.current_thread() is threading.main_thread()
    old = signal.signal(signal.SIGINT, on_sigint) if main else None
    try:
        for p in points:
            row = run_point(ctx, p)
            if state["forced"]:
                # an interrupt inside an FMU's code can surface as that FMU's failure
                raise KeyboardInterrupt
            sink(row)
            if state["asked"]:
                raise KeyboardInterrupt
    finally:
        if main:
            signal.signal(signal.SIGINT, old)
        ctx.close()


# --------------------------------------------------------------------------- processes


def _pool_worker(conn, job: SweepJob) -> None:
    signal.signal(signal.SIGINT, signal.SIG_IGN)
    try:
        ctx = WorkerContext(job)
    except BaseException as e:     # pragma: no cover - reported to the parent
        conn.send(("init-error", f"{type(e).__name__}: {e}"))
        return
    try:
        while True:
            try:
                point = conn.recv()
            except (EOFError, OSError):
                break
            if point is None:
                break
            try:
                conn.send(("row", run_point(ctx, point)))
            except ScenarioError as e:
                conn.send(("scenario-error", e.file, e.key, e.message))
    finally:
        ctx.close()


@dataclass
class _Slot:
    proc: Any
    conn: Any
    point: Point | None = None


@contextlib.contextmanager
def spawn_path():
    """``sys.path`` as a process started now should inherit it (the ``spawn`` start method
    copies it): without the folders that hold another package of this package's name. An
    FMU's ``resources/`` holds the models it runs as such a package, and a Python FMU host
    (pythonfmu) puts that folder first on the path of the process that loads the FMU; a
    worker started from that process would import that partial package instead of its
    parent's."""
    top = __name__.split(".")[0]
    module = sys.modules.get(top)
    own = Path(module.__file__).resolve().parent.parent if getattr(module, "__file__", None) else None
    saved = list(sys.path)

    def foreign(entry: str) -> bool:
        folder = Path(entry or ".")
        return (folder / top).is_dir() and folder.resolve() != own

    sys.path[:] = [e for e in saved if not foreign(e)]
    try:
        yield
    finally:
        sys.path[:] = saved


def run_processes(job: SweepJob, points: Iterable[Point], sink: Sink, workers: int,
                  note: Note = print, start_method: str = "spawn") -> None:
    mp = multiprocessing.get_context(start_method)
    pending = collections.deque(points)
    tries: dict[str, int] = collections.Counter()
    slots: list[_Slot] = []

    def start() -> _Slot:
        parent, child = mp.Pipe()
        proc = mp.Process(target=_pool_worker, args=(child, job), daemon=True,
                          name="quadfmu-sweep-worker")
        with spawn_path():
            proc.start()
        child.close()
        return _Slot(proc, parent)

    def died(slot: _Slot) -> None:
        slot.proc.join(5)
        slots.remove(slot)
        slot.conn.close()
        p = slot.point
        if p is not None:
            tries[p.run_id] += 1
            code = slot.proc.exitcode
            if tries[p.run_id] <= RETRIES:
                note(f"a worker process died (exit code {code}) running {p.run_id}; trying it again")
                pending.appendleft(p)
            else:
                note(f"a worker process died (exit code {code}) running {p.run_id} again; "
                     "recorded as not executed")
                sink(job.layout.lost_row(p, _lost_message(tries[p.run_id])))
        if pending and len(slots) < workers:
            slots.append(start())

    try:
        for _ in range(min(workers, len(pending))):
            slots.append(start())
        while slots and (pending or any(s.point is not None for s in slots)):
            for s in list(slots):
                if s.point is None and pending:
                    s.point = pending.popleft()
                    try:
                        s.conn.send(s.point)
                    except (BrokenPipeError, OSError):
                        pass           # its sentinel reports the death
            waitables = [s.conn for s in slots] + [s.proc.sentinel for s in slots]
            ready = set(multiprocessing.connection.wait(waitables, timeout=1.0))
            for s in list(slots):
                if s.conn in ready:
                    try:
                        msg = s.conn.recv()
                    except (EOFError, OSError):
                        died(s)
                        continue
                    if msg[0] == "row":
                        s.point = None
                        sink(msg[1])
                    elif msg[0] == "scenario-error":
                        raise _scenario_error(msg)
                    else:
                        raise EngineError(f"a worker process could not start: {msg[1]}")
                elif s.proc.sentinel in ready:
                    died(s)
        for s in slots:
            try:
                s.conn.send(None)
            except (BrokenPipeError, OSError):
                pass
        for s in slots:
            s.proc.join(10)
    finally:
        for s in slots:
            if s.proc.is_alive():
                s.proc.terminate()
        for s in slots:
            s.proc.join(5)
            if s.proc.is_alive():     # pragma: no cover
                s.proc.kill()
                s.proc.join(1)
            s.conn.close()


# --------------------------------------------------------------------------- Dask


def import_dask():
    try:
        import dask
        import distributed
    except ImportError:
        raise DaskUnavailable(f"--dask needs dask.distributed, which is not installed: {DASK_HINT}") from None
    return dask, distributed


#: how long to wait for a Dask scheduler given by address
DASK_CONNECT_TIMEOUT = "10s"
#: how long the scheduler may be out of reach during a sweep before the sweep gives up
DASK_LOST_S = 15.0
DASK_POLL_S = 0.5
#: a task carries as many points as run in about this many seconds (measured as the
#: sweep goes; the first tasks carry one), at most DASK_MAX_BATCH
DASK_BATCH_S = 0.5
DASK_MAX_BATCH = 64
#: the LocalCluster's settings for long CPU-bound tasks: the statistical profiler (which
#: samples the task's stack every 10 ms), the event-loop health check (every 20 ms) and
#: the resource monitors (every 0.1 s and 0.5 s) wake every worker up often and cost CPU
#: that the runs then lack; a remote cluster can be started with the same settings as
#: environment variables (docs/sweeps.md)
DASK_QUIET = {
    "distributed.worker.profile.enabled": False,
    "distributed.admin.tick.interval": "1s",
    "distributed.admin.system-monitor.interval": "5s",
    "distributed.worker.memory.monitor-interval": "1s",
}


def _quiet_dask_logs() -> None:
    """Dask's own log lines off in this process (distributed's configuration gives some of
    its loggers their own level): the sweep reports what happens in one line."""
    names = [n for n in logging.root.manager.loggerDict if n == "distributed" or n.startswith("distributed.")]
    for name in ["distributed", "distributed.client", *names]:
        logging.getLogger(name).setLevel(logging.CRITICAL)


class DaskConnection:
    """A client of a Dask scheduler (and the LocalCluster it started, for "local", with the
    settings of DASK_QUIET unless ``quiet`` is False)."""

    def __init__(self, address: str, workers: int, quiet: bool = True):
        dask, _ = import_dask()
        from distributed import Client, LocalCluster
        self.address = address
        self.cluster = None
        if address == "local":
            settings = {"distributed.scheduler.allowed-failures": 0, **(DASK_QUIET if quiet else {})}
            with dask.config.set(settings), spawn_path():
                # no dashboard; the scheduler's HTTP server (always started) on a free port of
                # the loopback address rather than on 8787, which another cluster may hold
                self.cluster = LocalCluster(n_workers=workers, threads_per_worker=1, processes=True,
                                            host="127.0.0.1", dashboard_address=None,
                                            scheduler_kwargs={"dashboard": False,
                                                              "dashboard_address": "127.0.0.1:0"},
                                            silence_logs=logging.CRITICAL)
            self.client = Client(self.cluster)
        else:
            try:
                self.client = Client(address, timeout=DASK_CONNECT_TIMEOUT)
            except (OSError, TimeoutError, ValueError, TypeError) as e:
                detail = " ".join(str(e).split()) or type(e).__name__
                raise DaskUnreachable(f"--dask {address}: cannot reach the Dask scheduler ({detail})") from None
        _quiet_dask_logs()

    def close(self) -> None:
        try:
            self.client.close()
        finally:
            if self.cluster is not None:
                self.cluster.close()


def _dask_files(job: SweepJob) -> dict[str, tuple[str, str, bytes]]:
    return {path: (digest, Path(path).name, Path(path).read_bytes()) for path, digest in job.fmus.items()}


def run_dask(job: SweepJob, points: Iterable[Point], sink: Sink, conn: DaskConnection,
             note: Note = print) -> None:
    _DaskSweep(job, points, sink, conn, note).run()


class _DaskSweep:
    """The state of one sweep on a Dask cluster (module docstring): the points not yet
    submitted, the tasks in flight with their batches, the run times measured so far, and
    the cluster's threads as last asked of the scheduler."""

    def __init__(self, job: SweepJob, points: Iterable[Point], sink: Sink, conn: DaskConnection,
                 note: Note):
        from . import dask_tasks

        self.job, self.sink, self.conn, self.note = job, sink, conn, note
        self.client = conn.client
        self.pending: collections.deque[Point] = collections.deque(points)
        self.alone: set[str] = set()                 # run ids of a batch that lost its worker
        self.tries: dict[str, int] = collections.Counter()
        self.in_flight: dict[Any, list[Point]] = {}
        self.per_run: collections.deque[float] = collections.deque(maxlen=16)
        self.serial = iter(range(1 << 62))
        self.plugin = dask_tasks.SweepPlugin(job, _dask_files(job))
        self.asked_at = 0.0                          # when the threads were last asked
        self.nthreads = 1

    def run(self) -> None:
        client = self.client
        registered = False
        try:
            try:
                client.register_plugin(self.plugin, name=self.plugin.name)
            except Exception as e:       # a worker that cannot unpickle it (no quadfmu there)
                detail = " ".join(str(e).split())[:300] or type(e).__name__
                raise EngineError(f"the Dask workers could not take the sweep ({type(e).__name__}: "
                                  f"{detail})") from None
            registered = True
            self.fill()
            away = None                          # since when the scheduler is out of reach
            while self.in_flight:
                done = self.wait()
                if not done:
                    if client.status != "running":
                        away = away or time.monotonic()
                        if time.monotonic() - away > DASK_LOST_S:
                            raise self.gone()
                    else:
                        away = None
                    continue
                for f in done:
                    self.collect(f, self.in_flight.pop(f))
                if self.pending:
                    self.fill()
        finally:
            if self.in_flight and client.status == "running":
                with contextlib.suppress(Exception):
                    client.cancel(list(self.in_flight))
            if registered and client.status == "running":
                with contextlib.suppress(Exception):
                    client.unregister_worker_plugin(self.plugin.name)

    def threads(self) -> int:
        """The cluster's threads (workers join and leave), asked of the scheduler at most
        every DASK_POLL_S * 4 seconds."""
        now = time.monotonic()
        if now - self.asked_at >= DASK_POLL_S * 4:
            info = self.client.scheduler_info(n_workers=-1)
            self.asked_at = now
            self.nthreads = max(1, sum(w.get("nthreads", 1) for w in info.get("workers", {}).values()))
        return self.nthreads

    def batch_size(self, limit: int) -> int:
        if not self.per_run:
            return 1
        run_s = statistics.median(self.per_run)
        k = int(DASK_BATCH_S / max(run_s, 1e-6))
        # the last batches small enough that every worker stays busy to the end
        return max(1, min(k, DASK_MAX_BATCH, -(-len(self.pending) // (2 * limit))))

    def fill(self) -> None:
        """Submit tasks until as many are in flight as the cluster has threads."""
        limit = self.threads()
        while self.pending and len(self.in_flight) < limit:
            self.submit(limit)

    def submit(self, limit: int) -> None:
        from . import dask_tasks

        pending = self.pending
        if pending[0].run_id in self.alone:
            batch = [pending.popleft()]
        else:
            batch = []
            k = self.batch_size(limit)
            while pending and len(batch) < k and pending[0].run_id not in self.alone:
                batch.append(pending.popleft())
        job = self.job
        f = self.client.submit(dask_tasks.run_batch, job.job_id, batch, pure=False, retries=0,
                               key=f"quadfmu-sweep-{job.job_id}-{next(self.serial)}")
        self.in_flight[f] = batch

    def wait(self) -> set:
        """The tasks that finished within DASK_POLL_S (none while the scheduler is away)."""
        from distributed import wait

        try:
            done, _ = wait(list(self.in_flight), timeout=DASK_POLL_S, return_when="FIRST_COMPLETED")
        except TimeoutError:
            return set()
        except Exception:                # the client lost its scheduler
            if self.client.status == "running":
                raise
            return set()
        return done

    def collect(self, f: Any, batch: list[Point]) -> None:
        """The rows of a finished task to the sink; a lost worker's batch to :meth:`lost`."""
        from distributed.scheduler import KilledWorker

        try:
            try:
                msg = f.result()
            finally:
                # the result's copy on the worker goes now: were that worker to die
                # later, the scheduler would otherwise run the task again to keep it
                f.release()
        except KilledWorker:
            self.lost(batch)
            return
        except Exception as e:
            if self.client.status != "running" or "Cancelled" in type(e).__name__:
                self.in_flight[f] = batch          # counted among the runs not done
                raise self.gone() from None
            for p in batch:
                self.sink(self.job.layout.lost_row(p, f"the task raised {type(e).__name__}: {e}"))
            return
        if msg[0] == "scenario-error":
            raise _scenario_error(msg)
        _, values, seconds = msg
        names = self.job.layout.names
        for v in values:
            self.sink(dict(zip(names, v)))
        if values:
            self.per_run.append(seconds / len(values))

    def lost(self, batch: list[Point]) -> None:
        """The batch's worker died (or the scheduler gave up on it): a batch of several
        points is run again one point per task; a point alone is tried again once. The
        cluster's threads are counted again before the next task goes: no task may wait on a
        worker behind another (a result waiting there would go if that worker died too)."""
        self.asked_at = -1e9
        if len(batch) > 1:
            self.note(f"a Dask worker died running {len(batch)} runs; running each of them again")
            for p in reversed(batch):
                self.alone.add(p.run_id)
                self.pending.appendleft(p)
            return
        p = batch[0]
        self.alone.add(p.run_id)
        self.tries[p.run_id] += 1
        if self.tries[p.run_id] <= RETRIES:
            self.note(f"a Dask worker died running {p.run_id}; trying it again")
            self.pending.appendleft(p)
        else:
            self.note(f"a Dask worker died running {p.run_id} again; recorded as not executed")
            self.sink(self.job.layout.lost_row(p, _lost_message(self.tries[p.run_id])))

    def gone(self) -> DaskLost:
        left = len(self.pending) + sum(map(len, self.in_flight.values()))
        return DaskLost(f"lost the Dask scheduler at {self.conn.address} ({left} runs not done)")
