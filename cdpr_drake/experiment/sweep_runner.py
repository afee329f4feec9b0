"""Running a sweep (`config.sweep`): its runs on a process pool or a Dask cluster, resumable.

`run_sweep` submits the runs to a `concurrent.futures.Executor`: by default a
`RecyclingProcessPool` (spawned processes, each replaced after `max_tasks_per_child` runs since
Python LeafSystems are never freed; ProcessPoolExecutor's own max_tasks_per_child deadlocks on
CPython 3.11-3.14, see the class), or any executor such as a Dask client's (`dask_executor`). A
worker receives the base scenario as YAML text and the override texts, never Drake objects,
and builds its own diagram. With ``isolate=True`` (the Dask default) each run is simulated in a
fresh Python subprocess of the worker, which frees its memory and survives a crash.

Results in the output folder (`experiment.sweep_results`): ``runs.csv`` (one row per run,
rewritten atomically as runs finish), ``summary.csv`` and ``summary.json`` (per controller:
medians, worst cases, failure counts), ``summary.png`` (metrics against each swept parameter,
one line per controller) and ``scenario.yaml`` (the resolved scenario, sweep included).
"""

from __future__ import annotations

import concurrent.futures as cf
import contextlib
import dataclasses
import json
import math
import os
import socket
import subprocess
import sys
import time
from pathlib import Path
from typing import Callable, Optional

from ..config import ScenarioError, dump_scenario, load_scenario
from .controller_module import ControllerModule
from ..config.sweep import RunSpec, SweepError, base_text, expand, resolve, swept_paths
from ..results.metrics import COMPLETED
from ..results.report import write_atomic
from .progress import ProgressBar
from .simulation import simulate
from .sweep_results import (FINISHED, METRIC_COLUMNS, plot_summary, read_runs_csv, summarize,
                            write_runs_csv, write_summary)


# --- one run, in a worker --------------------------------------------------------------------

def run_task(base: str, overrides: list[str], controller_module: str | None = None) -> dict:
    """Simulates one run from YAML texts, with the scenario's controller or the class of
    ``controller_module`` (FILE.py:ClassName, FILE an absolute path: imported here, in the
    worker); never raises: a failure is a row with its reason."""
    start = time.perf_counter()
    row = {"status": "failed", "reason": "", "worker": f"{socket.gethostname()}:{os.getpid()}"}
    try:
        try:
            scenario = resolve(base, overrides)
        except ScenarioError as e:
            row["reason"] = f"scenario refused: {e}"
        else:
            controller = scenario.controller
            if controller_module is not None:
                controller = ControllerModule.load(controller_module, scenario).instance(scenario)
            result = simulate(scenario, controller=controller)
            row.update({k: result.metrics.get(k) for k in METRIC_COLUMNS})
            row.update(status=result.status, reason=result.reason, controller=result.controller)
    except Exception as e:  # anything else is this run's failure, not the sweep's
        row["reason"] = f"{type(e).__name__}: {e}"
    row["wall_time_s"] = time.perf_counter() - start
    return row


_ROW_MARK = "CDPR_SWEEP_ROW "

#: Environment of the worker processes: numpy's BLAS single-threaded (unless set otherwise).
#: OpenBLAS's spare thread spin-waits after each of the many tiny matrix calls of a run, so a
#: worker keeps more than one core busy (benchmarks/README.md, "Figures the code rests on").
SINGLE_THREADED = {"OPENBLAS_NUM_THREADS": "1", "OMP_NUM_THREADS": "1", "MKL_NUM_THREADS": "1"}


def _worker_environment() -> dict:
    return {**SINGLE_THREADED, **os.environ}


def run_task_isolated(base: str, overrides: list[str], controller_module: str | None = None) -> dict:
    """`run_task` in a fresh Python subprocess (frees the run's memory, survives a crash)."""
    start = time.perf_counter()
    code = "from cdpr_drake.experiment.sweep_runner import _isolated_main; _isolated_main()"
    task = {"base": base, "overrides": overrides, "controller_module": controller_module}
    proc = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                          input=json.dumps(task),
                          env=_worker_environment())
    for line in reversed(proc.stdout.splitlines()):
        if line.startswith(_ROW_MARK):
            return json.loads(line[len(_ROW_MARK):])
    tail = (proc.stderr.strip().splitlines() or [""])[-1][-300:]
    return {"status": "failed", "worker": f"{socket.gethostname()}:{os.getpid()}",
            "reason": f"run subprocess exited with code {proc.returncode}: {tail}",
            "wall_time_s": time.perf_counter() - start}


def _isolated_main() -> None:
    task = json.loads(sys.stdin.read())
    row = run_task(task["base"], task["overrides"], task["controller_module"])
    sys.stdout.write("\n" + _ROW_MARK + json.dumps(row) + "\n")
    sys.stdout.flush()


# --- executors -------------------------------------------------------------------------------

def default_workers() -> int:
    """Local worker processes when none are asked for: one per CPU."""
    return os.cpu_count() or 1


class RecyclingProcessPool(cf.Executor):
    """``workers`` slots, each a one-process spawned ProcessPoolExecutor replaced by a fresh one
    after ``max_tasks_per_child`` tasks: `ProcessPoolExecutor(max_tasks_per_child=...)` itself.

    Why not that argument: CPython 3.11 to 3.14 deadlock with it when tasks are queued
    (gh-115634: the idle-worker semaphore keeps a stale token, a worker exiting at its limit is
    not replaced, and once none is left the queue waits forever; benchmarks/README.md says how
    it showed here). Here each slot runs one task at a time, so a slot's
    executor never holds a backlog, and recycling is an executor replaced, not a worker
    respawned. A worker that dies (segfault, OOM kill) breaks only its own slot: the one task
    it was running gets BrokenProcessPool, the slot is replaced, the others go on.
    """

    def __init__(self, workers: int, *, max_tasks_per_child: int = 4, mp_context=None):
        import multiprocessing
        import threading
        if workers < 1 or max_tasks_per_child < 1:
            raise ValueError("workers and max_tasks_per_child must be >= 1")
        self._context = mp_context or multiprocessing.get_context("spawn")
        # Spawned workers inherit os.environ and import numpy before any initializer runs:
        # single-threaded BLAS has to be in the environment (see SINGLE_THREADED).
        for key, value in SINGLE_THREADED.items():
            os.environ.setdefault(key, value)
        self._limit = max_tasks_per_child
        self._lock = threading.Lock()
        self._pending: list = []            # (future, fn, args, kwargs) not yet in a slot
        self._slots = [{"executor": None, "tasks": 0, "busy": False} for _ in range(workers)]
        self._shutdown = False

    def _new_executor(self):
        return cf.ProcessPoolExecutor(max_workers=1, mp_context=self._context,
                                      initializer=_ignore_sigint)

    def submit(self, fn, /, *args, **kwargs):
        future = cf.Future()
        with self._lock:
            if self._shutdown:
                raise RuntimeError("cannot schedule new futures after shutdown")
            self._pending.append((future, fn, args, kwargs))
            started = self._dispatch()
        self._watch(started)
        return future

    def _dispatch(self) -> list:
        """Hands pending tasks to idle slots (lock held); returns the (slot, future, inner
        future) started, whose callbacks `_watch` attaches once the lock is released (a task
        already done would run its callback at once, and that takes the lock)."""
        started = []
        for slot in self._slots:
            while not slot["busy"] and self._pending:
                future, fn, args, kwargs = self._pending.pop(0)
                if not future.set_running_or_notify_cancel():
                    continue  # cancelled while pending
                if slot["executor"] is None or slot["tasks"] >= self._limit:
                    if slot["executor"] is not None:  # recycle: its idle worker exits
                        slot["executor"].shutdown(wait=False)
                    slot["executor"], slot["tasks"] = self._new_executor(), 0
                slot["busy"], slot["tasks"] = True, slot["tasks"] + 1
                try:
                    inner = slot["executor"].submit(fn, *args, **kwargs)
                except Exception as e:  # a broken executor: this task fails, the slot is renewed
                    slot["busy"], slot["tasks"] = False, self._limit
                    future.set_exception(e)
                    continue
                started.append((slot, future, inner))
        return started

    def _watch(self, started: list) -> None:
        for slot, future, inner in started:
            inner.add_done_callback(lambda done, s=slot, f=future: self._finished(s, f, done))

    def _finished(self, slot, future, inner) -> None:
        if inner.cancelled():
            future.cancel()
        elif inner.exception() is not None:
            future.set_exception(inner.exception())
        else:
            future.set_result(inner.result())
        with self._lock:
            slot["busy"] = False
            if isinstance(inner.exception() if not inner.cancelled() else None,
                          cf.process.BrokenProcessPool):
                slot["tasks"] = self._limit  # its worker died: a fresh executor next time
            started = self._dispatch() if not self._shutdown or self._pending else []
        self._watch(started)

    def terminate(self) -> None:
        """Stops at once (Ctrl-C): pending tasks cancelled, worker processes killed (the runs
        they were simulating are lost; a resumed sweep runs them again)."""
        with self._lock:
            executors = [s["executor"] for s in self._slots if s["executor"]]
        for executor in executors:
            for process in list((getattr(executor, "_processes", None) or {}).values()):
                process.terminate()
        self.shutdown(wait=False, cancel_futures=True)

    def shutdown(self, wait: bool = True, *, cancel_futures: bool = False) -> None:
        with self._lock:
            self._shutdown = True
            if cancel_futures:
                for future, *_ in self._pending:
                    future.cancel()
                self._pending.clear()
        if wait:
            while True:  # the pending tasks still run (Executor.shutdown's contract)
                with self._lock:
                    running = [s for s in self._slots if s["busy"]] or self._pending
                if not running:
                    break
                time.sleep(0.05)
        for executor in [s["executor"] for s in self._slots if s["executor"]]:
            executor.shutdown(wait=wait, cancel_futures=cancel_futures)


def _ignore_sigint() -> None:
    """Pool workers leave Ctrl-C to the sweep's process, which stops them (`terminate`)."""
    import signal
    signal.signal(signal.SIGINT, signal.SIG_IGN)


def process_pool(workers: int | None = None, *, max_tasks_per_child: int = 4) -> cf.Executor:
    """A pool of ``workers`` spawned processes (default: one per CPU), each replaced after
    ``max_tasks_per_child`` runs (a `RecyclingProcessPool`)."""
    return RecyclingProcessPool(workers or default_workers(), max_tasks_per_child=max_tasks_per_child)


def dask_executor(address: str):
    """(executor, client) of the Dask scheduler at ``address`` (`distributed` is optional)."""
    try:
        import distributed
    except ImportError:
        raise SweepError("--scheduler needs Dask's `distributed` package: "
                         "pip install 'cdpr-drake[dask]' (on the workers too)") from None
    client = distributed.Client(address)
    return client.get_executor(pure=False), client


@contextlib.contextmanager
def executor_for(workers: int | None = None, scheduler: str | None = None):
    """(executor, isolate) of ``--workers N`` (a `process_pool`) or ``--scheduler ADDRESS`` (a
    Dask client's executor, each run isolated in a subprocess of its worker): the one choice of
    the commands that run many simulations. Closed at the end; a pool is terminated on an error
    or Ctrl-C (its running runs are lost, a resumed sweep runs them again)."""
    if scheduler:
        if workers is not None:
            raise SweepError("--workers is for the local process pool; with --scheduler "
                             "the Dask cluster's workers run the sweep")
        executor, client = dask_executor(scheduler)
        try:
            yield executor, True
        finally:
            client.close()
        return
    pool = process_pool(workers)
    try:
        yield pool, False
    except BaseException:
        pool.terminate()
        raise
    pool.shutdown(wait=True)


# --- the sweep -------------------------------------------------------------------------------

class RunProgress(ProgressBar):
    """The progress of a sweep over its runs (only when enabled, i.e. on a terminal)."""

    def __init__(self, total: int, done: int, enabled: bool):
        super().__init__("sweep", enabled)
        self.total, self.done, self.failed = total, done, 0
        self.start, self.first = time.perf_counter(), done

    def __call__(self, row: dict | None = None) -> None:
        if row is not None:
            self.done += 1
            self.failed += row["status"] not in COMPLETED
        elapsed = time.perf_counter() - self.start
        ran = self.done - self.first
        eta = elapsed / ran * (self.total - self.done) if ran else float("nan")
        eta_text = f", ~{eta / 60:.1f} min left" if math.isfinite(eta) and self.done < self.total else ""
        self.draw(self.done, self.total, f"{self.done}/{self.total} runs, {self.failed} failed, "
                  f"{elapsed / 60:.1f} min{eta_text}   ")


@dataclasses.dataclass
class SweepResult:
    """A finished (or interrupted) sweep: rows in plan order, what ran, the summary."""

    out: Path
    rows: list[dict]
    ran: int
    skipped: int
    summary: dict
    wall_time_s: float

    @property
    def complete(self) -> bool:
        return all(r["status"] in COMPLETED for r in self.rows) and len(self.rows) > 0


#: The first line of a sweep folder's scenario.yaml when every run simulates a user's class.
_MODULE_HEADER = "# controller: {} (--controller-module: every run simulates this class)\n"


def _check_resume(out: Path, base: str, header: str) -> None:
    """Refuses to mix the runs of two different base scenarios, or of two controllers (the
    scenario's, a --controller-module's: ``header``), in one folder."""
    previous = out / "scenario.yaml"
    if not (out / "runs.csv").is_file() or not previous.is_file():
        return
    try:
        old = base_text(load_scenario(previous, validate=False))
    except ScenarioError:
        old = None
    # both read back over the defaults, as the runs are: a mapping the defaults hold more of
    # (a study's subset of the controllers) merges alike into both
    if old != base_text(load_scenario(overrides=[base], validate=False)):
        raise SweepError(f"{out} holds runs of a different base scenario ({previous}); "
                         "use another --out folder, or delete it to start over")
    lines = previous.read_text().splitlines(keepends=True)
    old_header = lines[0] if lines and lines[0].startswith("# controller: ") else ""
    if old_header != header:
        were = old_header[len("# controller: "):].split(" (")[0] if old_header else "the scenario's"
        raise SweepError(f"{out} holds runs of another controller ({were}); use another --out "
                         "folder, or delete it to start over")


def _results_folder(scenario, out: Path, paths, controller_module: ControllerModule | None) -> tuple:
    """Checks that ``out`` may hold (or resume) this sweep and writes its scenario.yaml; returns
    (the base scenario's text, the controller module's absolute spec or None)."""
    if controller_module is not None and "controller" in paths:
        raise SweepError(f"--controller-module {controller_module.spec}: every run simulates that "
                         "class, so the sweep cannot vary `controller`; drop the axis "
                         "(--scenario-text '{sweep: {grid: {controller: []}}}')")
    base = base_text(scenario)
    module = controller_module.absolute_spec if controller_module is not None else None
    header = _MODULE_HEADER.format(module) if module else ""
    _check_resume(out, base, header)
    out.mkdir(parents=True, exist_ok=True)
    write_atomic(out / "scenario.yaml", header + dump_scenario(scenario))
    return base, module


def _result_of(future) -> dict:
    """A finished run's result, or a crashed one's (its worker died or the executor broke: it
    re-runs on resume)."""
    try:
        return future.result()
    except Exception as e:
        return {"status": "crashed", "reason": f"{type(e).__name__}: {e}".strip()}


def run_sweep(scenario, out: str | Path, *, executor: cf.Executor | None = None,
              workers: int | None = None, max_tasks_per_child: int = 4, isolate: bool = False,
              retry_failed: bool = False, progress: bool | None = None,
              on_row: Optional[Callable[[dict], None]] = None,
              controller_module: ControllerModule | None = None) -> SweepResult:
    """Runs ``scenario.sweep`` and writes its results folder ``out``; resumes a previous run.

    ``executor``: any concurrent.futures.Executor (left open); default a `process_pool` of
    ``workers`` (closed at the end). Runs already recorded in ``out/runs.csv`` as complete or
    failed are skipped (failed ones re-run with ``retry_failed``). ``isolate`` simulates each
    run in a subprocess of the worker. ``progress``: a bar on stderr (default: when a TTY).
    With ``controller_module``, every run simulates that class (its name in the controller
    column; a sweep over ``controller`` is refused); the workers import its file by its
    absolute path.
    """
    out = Path(out)
    specs = expand(scenario)
    paths = swept_paths(scenario.sweep)
    base, module = _results_folder(scenario, out, paths, controller_module)

    def row_of(spec: RunSpec, result: dict) -> dict:
        controller = (controller_module.name if controller_module is not None
                      else spec.inputs.get("controller", scenario.controller))
        return {**result, "run_id": spec.run_id, "index": spec.index, "inputs": spec.inputs,
                **{p: spec.inputs[p] for p in paths}, "controller": controller,
                "overrides": spec.overrides}

    previous, keep = read_runs_csv(out / "runs.csv"), FINISHED if not retry_failed else COMPLETED
    rows = {s.run_id: row_of(s, previous[s.run_id]) for s in specs
            if s.run_id in previous and previous[s.run_id]["status"] in keep}
    todo = [s for s in specs if s.run_id not in rows]
    bar = RunProgress(len(specs), len(rows), sys.stderr.isatty() if progress is None else progress)
    start, task = time.perf_counter(), run_task_isolated if isolate else run_task
    own = executor is None and bool(todo)
    if own:
        executor = process_pool(workers, max_tasks_per_child=max_tasks_per_child)
    futures = {}
    try:
        bar()
        futures = {executor.submit(task, base, s.overrides, module): s for s in todo}
        for future in cf.as_completed(futures):
            spec = futures[future]
            rows[spec.run_id] = row_of(spec, _result_of(future))
            write_runs_csv(out / "runs.csv", list(rows.values()), paths)
            bar(rows[spec.run_id])
            if on_row is not None:
                on_row(rows[spec.run_id])
    except BaseException:
        for f in futures:
            f.cancel()
        if own:
            executor.terminate()
        if rows:
            write_runs_csv(out / "runs.csv", list(rows.values()), paths)
        raise
    if own:
        executor.shutdown(wait=True)
    ordered, summary = _write_tables(out, rows, paths)
    return SweepResult(out, ordered, len(todo), len(specs) - len(todo), summary,
                       time.perf_counter() - start)


def _write_tables(out: Path, rows: dict, paths) -> tuple[list, dict]:
    """runs.csv (in the runs' order), summary.csv/json and summary.png of a finished sweep;
    returns (the rows in order, the summary)."""
    ordered = sorted(rows.values(), key=lambda r: r["index"])
    write_runs_csv(out / "runs.csv", ordered, paths)
    summary = summarize(ordered)
    write_summary(out, summary)
    plot_summary(ordered, paths, out / "summary.png")
    return ordered, summary


__all__ = ["SweepResult", "run_task", "run_task_isolated", "process_pool", "dask_executor", "executor_for", "run_sweep",
           "RecyclingProcessPool", "RunProgress"]
