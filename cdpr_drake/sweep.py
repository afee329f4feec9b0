"""Sweeps and Monte Carlo: many runs of one scenario, each with some fields changed.

A scenario's ``sweep`` section names scenario fields by their path and the values to try:

    sweep:
      grid:                                # Cartesian product of these axes, in this order
        payload.mass: [0, 110, 300]
        payload.com[0]: [-0.3, 0.0, 0.3]   # [i]: one element of a list field
        controller: [pd, feedforward, adaptive]
      vectors:                             # grid axes whose values are whole lists
        payload.com: [[0, 0, -0.3], [0.3, 0, -0.3]]
      random:                              # `samples` draws at every grid point
        samples: 20
        seed: 1
        parameters:
          plant.friction.dry: {uniform: [1.5, 2.5]}
          controllers.adaptive.nominal.mass: {normal: [91.0, 5.0]}

`expand` turns it into `RunSpec`s. A run's values reach the scenario as YAML override texts
layered on the base scenario by `load_scenario` (one text per field, in path order); the run id
is a hash of those texts, so the same values give the same id on every machine and resuming
matches runs by id. Two facts of `pydrake.common.yaml.yaml_load_typed(defaults=...)` (checked by
tests/test_sweep.py) shape the texts:

- an override of a union-typed value (``controllers.NAME``) must carry the tag of the value's
  current type: with the same tag it is merged into the existing controller (its other fields
  kept); untagged it would become the union's first type (a JointPD) and with another tag a
  fresh controller of defaults;
- a list is replaced as a whole, so ``payload.com[0]`` is written as the whole base list with
  that element changed (all elements swept of one list go into one text), and a number given
  for a list field becomes a one-element list (for the friction fields: every winch).

Random draws: each parameter has its own generator seeded from (seed, path), so adding a
parameter leaves the others' draws alone, and raising `samples` keeps the first draws (the
finished runs are then skipped). The same draws are used at every grid point (paired samples:
controllers and grid values are compared on the same draws).

`run_sweep` submits the runs to a `concurrent.futures.Executor`: by default a
`RecyclingProcessPool` (spawned processes, each replaced after `max_tasks_per_child` runs since
Python LeafSystems are never freed; ProcessPoolExecutor's own max_tasks_per_child deadlocks on
CPython 3.11-3.14, see the class), or any executor such as a Dask client's (`dask_executor`). A
worker receives the base scenario as YAML text and the override texts, never Drake objects,
and builds its own diagram. With ``isolate=True`` (the Dask default) each run is simulated in a
fresh Python subprocess of the worker, which frees its memory and survives a crash.

Results in the output folder: ``runs.csv`` (one row per run, rewritten atomically as runs
finish), ``summary.csv`` and ``summary.json`` (per controller: medians, worst cases, failure
counts), ``summary.png`` (metrics against each swept parameter, one line per controller) and
``scenario.yaml`` (the resolved scenario, sweep included).
"""

# No `from __future__ import annotations`: pydrake's YAML reader needs the dataclass fields'
# types as objects, not strings.
import concurrent.futures as cf
import csv
import dataclasses
import hashlib
import io
import itertools
import json
import math
import os
import re
import socket
import subprocess
import sys
import time
import typing
import zlib
from pathlib import Path
from typing import Callable, Optional, Union

import numpy as np

# This module is imported by scenario.py (for SweepConfig): it imports scenario, simulation
# and report inside functions only.


# --- the sweep section of a scenario ------------------------------------------------------

@dataclasses.dataclass
class Distribution:
    """One random parameter's distribution: set exactly one field."""

    # [low, high]: uniform on the interval.
    uniform: Optional[list[float]] = None
    # [mean, standard deviation]: Gaussian.
    normal: Optional[list[float]] = None
    # [low, high] with 0 < low: uniform in log(value) (gains, masses over decades).
    log_uniform: Optional[list[float]] = None
    # Equally likely values (numbers or names, e.g. controller names).
    choice: list[Union[float, str]] = dataclasses.field(default_factory=list)


@dataclasses.dataclass
class RandomConfig:
    """Monte Carlo samples, drawn once and used at every grid point."""

    # Number of draws (0: no random parameters).
    samples: int = 0
    # Seed of the draws: the same seed gives the same runs (and run ids) everywhere.
    seed: int = 0
    # Scenario field path -> its distribution.
    parameters: dict[str, Distribution] = dataclasses.field(default_factory=dict)


@dataclasses.dataclass
class SweepConfig:
    """A sweep over scenario fields named by path (``payload.mass``, ``payload.com[0]``,
    ``plant.friction.dry``, ``controllers.adaptive.nominal.dry``, ``controller``)."""

    # Grid axes: path -> values (numbers or names); the runs are their Cartesian product.
    grid: dict[str, list[Union[float, str]]] = dataclasses.field(default_factory=dict)
    # More grid axes, whose values are whole lists (e.g. payload.com: [[0, 0, -0.3], ...]).
    vectors: dict[str, list[list[float]]] = dataclasses.field(default_factory=dict)
    # Random samples (at every grid point).
    random: RandomConfig = dataclasses.field(default_factory=RandomConfig)


class SweepError(ValueError):
    """A sweep description is refused (the message names the path and what is allowed)."""


# --- paths into a scenario -----------------------------------------------------------------

_SEGMENT = re.compile(r"^([A-Za-z_][A-Za-z0-9_\-]*)((?:\[\d+\])*)$")


@dataclasses.dataclass(frozen=True)
class _Step:
    key: str | int          # field name, dict key or list index
    value: object           # the base scenario's value there
    declared: object        # its declared type (typing form)


def parse_path(path: str) -> list[str | int]:
    """``"payload.com[0]"`` -> ``["payload", "com", 0]``."""
    out: list[str | int] = []
    for part in path.split("."):
        match = _SEGMENT.match(part)
        if not match:
            raise SweepError(f"sweep path {path!r}: {part!r} is not a field name (optionally "
                             "followed by [index])")
        out.append(match.group(1))
        out.extend(int(i) for i in re.findall(r"\[(\d+)\]", match.group(2)))
    return out


def _strip_optional(tp):
    if typing.get_origin(tp) is Union:
        args = [a for a in typing.get_args(tp) if a is not type(None)]
        if len(args) == 1:
            return args[0]
    return tp


def _is_tagged_union(tp) -> bool:
    """A union of several dataclasses: its YAML values carry a ``!Tag`` naming the type."""
    if typing.get_origin(tp) is not Union:
        return False
    members = [a for a in typing.get_args(tp) if a is not type(None)]
    return len(members) > 1 and all(dataclasses.is_dataclass(a) for a in members)


def _walk(scenario, path: str) -> list[_Step]:
    """The steps of ``path`` through ``scenario`` (SweepError naming what exists)."""
    from .scenario import Scenario
    obj, declared, steps, where = scenario, Scenario, [], "scenario"
    segments = parse_path(path)
    for k, key in enumerate(segments):
        if isinstance(key, int):
            if not isinstance(obj, list):
                raise SweepError(f"sweep path {path!r}: {where} is not a list")
            if any(not isinstance(s, int) for s in segments[k:]):
                raise SweepError(f"sweep path {path!r}: an index is allowed only at the end "
                                 "(sweep the whole list with `vectors`)")
            if not 0 <= key < len(obj):
                raise SweepError(f"sweep path {path!r}: {where} has {len(obj)} elements in the "
                                 "base scenario")
            declared = typing.get_args(_strip_optional(declared))[0]
            obj = obj[key]
        elif dataclasses.is_dataclass(obj):
            hints = typing.get_type_hints(type(obj))
            if key not in hints:
                raise SweepError(f"sweep path {path!r}: {where} has no field {key!r}; its fields: "
                                 f"{', '.join(f.name for f in dataclasses.fields(obj))}")
            declared, obj = hints[key], getattr(obj, key)
        elif isinstance(obj, dict):
            if key not in obj:
                raise SweepError(f"sweep path {path!r}: {where} has no entry {key!r}; it has: "
                                 f"{', '.join(map(str, obj))}")
            declared, obj = typing.get_args(_strip_optional(declared))[1], obj[key]
        else:
            raise SweepError(f"sweep path {path!r}: {where} is {obj!r} (a "
                             f"{type(obj).__name__}), it has no field {key!r}")
        steps.append(_Step(key, obj, declared))
        where = f"{where}.{key}" if isinstance(key, str) else f"{where}[{key}]"
    if obj is not None and dataclasses.is_dataclass(obj) or isinstance(obj, dict):
        raise SweepError(f"sweep path {path!r}: {where} is a whole {type(obj).__name__}; "
                         "sweep its fields one by one")
    return steps


def get_path(scenario, path: str):
    """The value of a scenario field by its path."""
    return _walk(scenario, path)[-1].value


def set_path(scenario, path: str, value) -> None:
    """Sets a scenario field by its path, in place (for tests and tools)."""
    segments = parse_path(path)
    obj = scenario
    for key in segments[:-1]:
        obj = obj[key] if isinstance(key, int) or isinstance(obj, dict) else getattr(obj, key)
    last = segments[-1]
    if isinstance(last, int) or isinstance(obj, dict):
        obj[last] = value
    else:
        setattr(obj, last, value)


# --- override texts --------------------------------------------------------------------------

def yaml_value(value) -> str:
    """A value as YAML flow text that pydrake's loader (PyYAML, YAML 1.1) reads back exactly."""
    if isinstance(value, bool) or value is None:
        return {True: "true", False: "false", None: "null"}[value]
    if isinstance(value, (int, np.integer)):
        return str(int(value))
    if isinstance(value, (float, np.floating)):
        v = float(value)
        if math.isnan(v):
            return ".nan"
        if math.isinf(v):
            return ".inf" if v > 0 else "-.inf"
        text = repr(v)
        if "e" in text:  # YAML 1.1 floats need a "." and a signed exponent: 1e-05 -> 1.0e-05
            mantissa, exponent = text.split("e")
            mantissa = mantissa if "." in mantissa else mantissa + ".0"
            exponent = exponent if exponent[0] in "+-" else "+" + exponent
            text = f"{mantissa}e{exponent}"
        return text
    if isinstance(value, str):
        return json.dumps(value)  # a double-quoted YAML scalar
    if isinstance(value, (list, tuple, np.ndarray)):
        return "[" + ", ".join(yaml_value(v) for v in value) + "]"
    raise SweepError(f"sweep value {value!r}: numbers, names or lists of numbers allowed")


def _key_text(key: str) -> str:
    return key if re.fullmatch(r"[A-Za-z_][A-Za-z0-9_\-]*", key) else json.dumps(key)


def _field_path(path: str) -> str:
    """The path without a trailing index: the field an override text replaces."""
    return re.sub(r"(\[\d+\])+$", "", path)


def _coerce(value, declared):
    """A swept value as the field's YAML expects: ints for int fields, lists for list fields."""
    declared = _strip_optional(declared)
    if declared is int and isinstance(value, float) and value.is_integer():
        return int(value)
    if typing.get_origin(declared) is list and not isinstance(value, (list, tuple)):
        return [value]
    return value


def override_texts(scenario, assignments: dict) -> list[str]:
    """YAML override texts setting ``assignments`` (path -> value) on ``scenario``: one text per
    field, in path order; indexed elements of one list are written as that whole list."""
    fields: dict[str, dict] = {}
    for path, value in assignments.items():
        fields.setdefault(_field_path(path), {})[path] = value
    texts = []
    for field in sorted(fields):
        steps = _walk(scenario, field)
        group = fields[field]
        if list(group) == [field]:
            value = _coerce(group[field], steps[-1].declared)
        else:
            if field in group:
                raise SweepError(f"sweep: {field!r} and its elements are both swept")
            value = list(steps[-1].value)
            for path, element in group.items():
                value[parse_path(path)[-1]] = element
        text = yaml_value(value)
        for step in reversed(steps):
            tag = f"!{type(step.value).__name__} " if _is_tagged_union(step.declared) else ""
            if tag:  # the union member: merge into it (see the module docstring)
                text = f"{tag}{text}"
            if isinstance(step.key, int):
                raise SweepError(f"sweep path {field!r}: an index is allowed only at the end")
            text = f"{{{_key_text(step.key)}: {text}}}"
        texts.append(text)
    return texts


def run_id(overrides: list[str]) -> str:
    """A run's id: the first 12 hex digits of the SHA-256 of its override texts."""
    return hashlib.sha256("\n".join(overrides).encode()).hexdigest()[:12]


# --- expansion -------------------------------------------------------------------------------

@dataclasses.dataclass
class RunSpec:
    """One run of a sweep: its position, id, swept values (path -> value) and override texts."""

    index: int
    run_id: str
    inputs: dict
    overrides: list[str]


def _draw(path: str, dist: Distribution, samples: int, seed: int) -> list:
    rng = np.random.default_rng([seed, zlib.crc32(path.encode())])
    given = [name for name in ("uniform", "normal", "log_uniform") if getattr(dist, name) is not None]
    given += ["choice"] if dist.choice else []
    if len(given) != 1:
        raise SweepError(f"sweep.random.parameters[{path!r}]: set exactly one of uniform, normal, "
                         f"log_uniform, choice (given: {given or 'none'})")
    kind = given[0]
    if kind == "choice":
        return [dist.choice[i] for i in rng.integers(len(dist.choice), size=samples)]
    a = getattr(dist, kind)
    if len(a) != 2 or not all(math.isfinite(v) for v in a):
        raise SweepError(f"sweep.random.parameters[{path!r}].{kind} = {a}; two finite numbers required")
    if kind == "uniform":
        if not a[0] < a[1]:
            raise SweepError(f"sweep.random.parameters[{path!r}].uniform = {a}; low < high required")
        return [float(v) for v in rng.uniform(a[0], a[1], size=samples)]
    if kind == "normal":
        if not a[1] >= 0:
            raise SweepError(f"sweep.random.parameters[{path!r}].normal = {a}; std >= 0 required")
        return [float(v) for v in rng.normal(a[0], a[1], size=samples)]
    if not 0 < a[0] < a[1]:
        raise SweepError(f"sweep.random.parameters[{path!r}].log_uniform = {a}; 0 < low < high required")
    return [float(v) for v in np.exp(rng.uniform(math.log(a[0]), math.log(a[1]), size=samples))]


def swept_paths(config: SweepConfig) -> list[str]:
    """The swept paths in column order: grid, vectors, random."""
    return list(config.grid) + list(config.vectors) + (
        list(config.random.parameters) if config.random.samples > 0 else [])


def expand(scenario, config: SweepConfig | None = None) -> list[RunSpec]:
    """The runs of ``config`` (default ``scenario.sweep``) on ``scenario``, duplicates dropped.

    Order: the grid's product (first axis slowest), each point with every random sample.
    """
    config = config if config is not None else scenario.sweep
    if config is None:
        raise SweepError("the scenario has no `sweep` section (see scenarios/cogiro_payload_sweep.yaml)")
    axes = [(p, list(v)) for p, v in config.grid.items()] + [
        (p, [list(x) for x in v]) for p, v in config.vectors.items()]
    for path, values in axes:
        if not values:
            raise SweepError(f"sweep grid axis {path!r}: no values")
    random = config.random
    if random.samples < 0:
        raise SweepError(f"sweep.random.samples = {random.samples}; >= 0 required")
    if random.samples > 0 and not random.parameters:
        raise SweepError("sweep.random.samples > 0 but no sweep.random.parameters")
    draws = {p: _draw(p, d, random.samples, random.seed) for p, d in random.parameters.items()} \
        if random.samples > 0 else {}
    if not axes and not draws:
        raise SweepError("the sweep has no grid axes and no random samples")
    paths = [p for p, _ in axes] + list(draws)
    if len(set(paths)) != len(paths):
        raise SweepError(f"sweep: a path is swept twice in {paths}")
    fields = {}
    for p in paths:
        _walk(scenario, p)  # refuses unknown paths before anything runs
        fields.setdefault(_field_path(p), []).append(p)
    for field, group in fields.items():  # (whole structures and mid-path indices are refused)
        if field in group and len(group) > 1:
            raise SweepError(f"sweep: {field!r} overlaps {[p for p in group if p != field]}; "
                             "sweep the list or its elements")
    specs, seen = [], set()
    for point in itertools.product(*[values for _, values in axes]):
        for k in range(max(random.samples, 1) if draws else 1):
            inputs = dict(zip([p for p, _ in axes], point))
            inputs.update({p: values[k] for p, values in draws.items()})
            texts = override_texts(scenario, inputs)
            rid = run_id(texts)
            if rid not in seen:
                seen.add(rid)
                specs.append(RunSpec(len(specs), rid, inputs, texts))
    return specs


def base_text(scenario) -> str:
    """The scenario every run starts from, as YAML: the resolved scenario without its sweep."""
    from .scenario import dump_scenario
    return dump_scenario(dataclasses.replace(scenario, sweep=None))


def resolve(base: str, overrides: list[str]):
    """The scenario of one run: the base text, then its override texts (validated).

    A ScenarioError names the run's override texts, not the (long) base text."""
    from .scenario import ScenarioError, load_scenario
    try:
        return load_scenario(overrides=[base, *overrides])
    except ScenarioError as e:
        text = str(e).replace(f"--scenario-text {base!r}", "the sweep's base scenario")
        raise ScenarioError(text.replace(repr(base), "<the sweep's base scenario>")) from None


# --- one run, in a worker --------------------------------------------------------------------

#: Metrics kept per run (runs.csv columns), in order.
METRIC_COLUMNS = ("max_pte_mm", "rms_pte_mm", "max_ote_rad", "rms_ote_rad", "td_failures",
                  "slack_events", "overload_events", "fk_failures", "min_tension_n", "max_tension_n",
                  "max_abs_torque_nm", "final_mass_estimate_kg", "sim_time_s")
_INT_COLUMNS = ("index", "td_failures", "slack_events", "overload_events", "fk_failures")

#: Statuses of a recorded run; "complete" and "failed" runs are skipped when resuming
#: ("failed" is deterministic: the same scenario fails the same way), the others are re-run.
FINISHED = ("complete", "failed")


def run_task(base: str, overrides: list[str]) -> dict:
    """Simulates one run from YAML texts; never raises: a failure is a row with its reason."""
    start = time.perf_counter()
    row = {"status": "failed", "reason": "", "worker": f"{socket.gethostname()}:{os.getpid()}"}
    try:
        from .scenario import ScenarioError
        from .simulation import simulate
        try:
            scenario = resolve(base, overrides)
        except ScenarioError as e:
            row["reason"] = f"scenario refused: {e}"
        else:
            result = simulate(scenario, controller=scenario.controller)
            row.update({k: result.metrics.get(k) for k in METRIC_COLUMNS})
            row.update(status=result.status, reason=result.reason, controller=result.controller)
    except Exception as e:  # anything else is this run's failure, not the sweep's
        row["reason"] = f"{type(e).__name__}: {e}"
    row["wall_time_s"] = time.perf_counter() - start
    return row


_ROW_MARK = "CDPR_SWEEP_ROW "

#: Environment of the worker processes: numpy's BLAS single-threaded (unless set otherwise).
#: OpenBLAS's spare thread spin-waits after each of the many tiny matrix calls of a run:
#: measured here, a 1 s run took 0.83 s of CPU with it and 0.63 s without, and 2 workers on
#: 2 cores sped a sweep up only 1.28x as each worker kept ~1.3 cores busy.
SINGLE_THREADED = {"OPENBLAS_NUM_THREADS": "1", "OMP_NUM_THREADS": "1", "MKL_NUM_THREADS": "1"}


def _worker_environment() -> dict:
    return {**SINGLE_THREADED, **os.environ}


def run_task_isolated(base: str, overrides: list[str]) -> dict:
    """`run_task` in a fresh Python subprocess (frees the run's memory, survives a crash)."""
    start = time.perf_counter()
    code = "from cdpr_drake.sweep import _isolated_main; _isolated_main()"
    proc = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                          input=json.dumps({"base": base, "overrides": overrides}),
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
    row = run_task(task["base"], task["overrides"])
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
    not replaced, and once none is left the queue waits forever; measured here on 3.11.7: a
    sweep stopped after 2 x 4 runs). Here each slot runs one task at a time, so a slot's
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


# --- results ---------------------------------------------------------------------------------

def _cell(value) -> str:
    if value is None:
        return ""
    if isinstance(value, (list, tuple)):
        return json.dumps(value)
    if isinstance(value, float):
        return repr(value)
    return str(value)


def _parse_cell(column: str, text: str):
    if text == "":
        return None
    if column in _INT_COLUMNS:
        return int(float(text))
    if column in METRIC_COLUMNS or column == "wall_time_s":
        return float(text)
    return text


def _columns(paths: list[str]) -> list[str]:
    inputs = [p for p in paths if p != "controller"]  # the controller has its own column
    return ["run_id", "index", *inputs, "controller", "status", "reason", *METRIC_COLUMNS,
            "wall_time_s", "worker", "overrides"]


def write_runs_csv(path: Path, rows: list[dict], paths: list[str]) -> None:
    """runs.csv: one row per recorded run, in plan order."""
    from .report import write_atomic
    columns = _columns(paths)
    buffer = io.StringIO()
    writer = csv.writer(buffer, lineterminator="\n")
    writer.writerow(columns)
    for row in sorted(rows, key=lambda r: r["index"]):
        writer.writerow([_cell(row.get(c)) for c in columns])
    write_atomic(path, buffer.getvalue())


def read_runs_csv(path: Path) -> dict[str, dict]:
    """The rows of an existing runs.csv by run id (numbers parsed; swept values as text)."""
    if not Path(path).is_file():
        return {}
    with open(path, newline="") as f:
        return {r["run_id"]: {k: _parse_cell(k, v) for k, v in r.items()} for r in csv.DictReader(f)}


#: For each summarised metric, which end is the worst case.
WORST = {"max_pte_mm": max, "rms_pte_mm": max, "max_ote_rad": max, "rms_ote_rad": max,
         "td_failures": max, "slack_events": max, "overload_events": max, "min_tension_n": min,
         "max_tension_n": max,
         "max_abs_torque_nm": max, "wall_time_s": max}


def summarize(rows: list[dict]) -> dict:
    """Per controller: run counts by status, runs with TD failures / slack cables, and for each
    metric the median and the worst case (with its run) over the complete runs."""
    out = {}
    for name in dict.fromkeys(r["controller"] for r in sorted(rows, key=lambda r: r["index"])):
        mine = [r for r in rows if r["controller"] == name]
        done = [r for r in mine if r["status"] == "complete"]
        entry = {"runs": len(mine), "complete": len(done),
                 "failed": sum(r["status"] == "failed" for r in mine),
                 "not_finished": sum(r["status"] not in FINISHED for r in mine),
                 "runs_with_td_failures": sum((r.get("td_failures") or 0) > 0 for r in done),
                 "runs_with_slack_cables": sum((r.get("slack_events") or 0) > 0 for r in done),
                 "failures": [{"run_id": r["run_id"], "inputs": r["inputs"], "reason": r["reason"]}
                              for r in mine if r["status"] != "complete"],
                 "metrics": {}}
        for key, worst in WORST.items():
            values = [(r[key], r) for r in done if r.get(key) is not None and math.isfinite(r[key])]
            if not values:
                continue
            value, run = worst(values, key=lambda v: v[0])
            entry["metrics"][key] = {"median": float(np.median([v for v, _ in values])),
                                     "worst": value, "worst_run": run["run_id"],
                                     "worst_inputs": run["inputs"]}
        out[name] = entry
    return out


def write_summary(out: Path, summary: dict) -> None:
    """summary.json (everything) and summary.csv (one row per controller)."""
    from .report import write_atomic, write_json
    write_json(out / "summary.json", summary)
    header = ["controller", "runs", "complete", "failed", "not_finished", "runs_with_td_failures",
              "runs_with_slack_cables"] + [f"{s}_{k}" for k in WORST for s in ("median", "worst")]
    buffer = io.StringIO()
    writer = csv.writer(buffer, lineterminator="\n")
    writer.writerow(header)
    for name, e in summary.items():
        cells = [name] + [e[k] for k in header[1:7]]
        for k in WORST:
            m = e["metrics"].get(k)
            cells += [m["median"], m["worst"]] if m else ["", ""]
        writer.writerow([_cell(c) for c in cells])
    write_atomic(out / "summary.csv", buffer.getvalue())


#: Metrics drawn in summary.png (rows) with their axis labels.
PLOTTED = (("max_pte_mm", "max PTE [mm]"), ("rms_pte_mm", "RMS PTE [mm]"),
           ("max_ote_rad", "max OTE [rad]"), ("max_tension_n", "max tension [N]"))


def plot_summary(rows: list[dict], paths: list[str], path: Path) -> bool:
    """Each metric of `PLOTTED` against each swept parameter but the controller: per controller
    the median over the other parameters (line) and their range (band). False if nothing to plot."""
    params = [p for p in paths if p != "controller"]
    done = [r for r in rows if r["status"] == "complete"]
    if not params or not done:
        return False
    from .plots import _pyplot, _save
    from .report import COLUMN_TITLES
    plt = _pyplot()
    fig, axes = plt.subplots(len(PLOTTED), len(params), figsize=(max(6.0, 4.2 * len(params) + 0.6), 10),
                             squeeze=False, sharex="col")
    controllers = list(dict.fromkeys(r["controller"] for r in sorted(rows, key=lambda r: r["index"])))
    for j, param in enumerate(params):
        labels = list(dict.fromkeys(_cell(r["inputs"][param]) for r in rows))
        numeric = all(isinstance(r["inputs"][param], (int, float)) for r in rows)
        xs = sorted({r["inputs"][param] for r in rows}) if numeric else list(range(len(labels)))
        position = (lambda v: v) if numeric else (lambda v: labels.index(_cell(v)))
        for i, (key, label) in enumerate(PLOTTED):
            ax = axes[i][j]
            for c, name in enumerate(controllers):
                by_x = {}
                for r in done:
                    if r["controller"] == name and r.get(key) is not None and math.isfinite(r[key]):
                        by_x.setdefault(position(r["inputs"][param]), []).append(r[key])
                x = [v for v in xs if v in by_x]
                if not x:
                    continue
                failed = sum(r["status"] != "complete" for r in rows if r["controller"] == name)
                color = f"C{c}"
                ax.plot(x, [np.median(by_x[v]) for v in x], "o-", color=color, ms=4,
                        label=COLUMN_TITLES.get(name, name) + (f" ({failed} failed)" if failed else ""))
                ax.fill_between(x, [min(by_x[v]) for v in x], [max(by_x[v]) for v in x],
                                color=color, alpha=0.15, lw=0)
            ax.grid(True, alpha=0.3)
            if j == 0:
                ax.set_ylabel(label)
            if i == len(PLOTTED) - 1:
                ax.set_xlabel(param)
                if not numeric:
                    ax.set_xticks(xs, labels, rotation=20, fontsize=7)
        if j == 0:
            axes[0][j].legend(fontsize=8)
    fig.suptitle(f"{len(rows)} runs; per controller the median (line) and range (band) over "
                 "the other swept values", fontsize=10)
    fig.tight_layout()
    _save(fig, path)
    plt.close(fig)
    return True


def format_summary(summary: dict) -> str:
    """A text table of the summary: per controller, median / worst of the main metrics."""
    head = (f"{'controller':<12} {'runs':>5} {'failed':>6} {'max PTE mm (med/worst)':>24} "
            f"{'RMS PTE mm (med/worst)':>24} {'max OTE rad (worst)':>20} {'tensions N':>14} "
            f"{'TD fail runs':>12} {'slack runs':>10}")
    lines = [head]
    for name, e in summary.items():
        m = e["metrics"]

        def pair(k, fmt):
            return f"{m[k]['median']:{fmt}} / {m[k]['worst']:{fmt}}" if k in m else "-"
        tensions = (f"[{m['min_tension_n']['worst']:.0f}, {m['max_tension_n']['worst']:.0f}]"
                    if "min_tension_n" in m else "-")
        ote = f"{m['max_ote_rad']['worst']:.2e}" if "max_ote_rad" in m else "-"
        lines.append(f"{name:<12} {e['runs']:>5} {e['failed'] + e['not_finished']:>6} "
                     f"{pair('max_pte_mm', '.3g'):>24} {pair('rms_pte_mm', '.3g'):>24} {ote:>20} "
                     f"{tensions:>14} {e['runs_with_td_failures']:>12} {e['runs_with_slack_cables']:>10}")
    return "\n".join(lines)


# --- the sweep -------------------------------------------------------------------------------

class RunProgress:
    """A one-line progress bar over runs on stderr (only when enabled, i.e. on a terminal)."""

    def __init__(self, total: int, done: int, enabled: bool):
        self.total, self.done, self.failed, self.enabled = total, done, 0, enabled
        self.start, self.first = time.perf_counter(), done

    def __call__(self, row: dict | None = None) -> None:
        if row is not None:
            self.done += 1
            self.failed += row["status"] != "complete"
        if not self.enabled:
            return
        width, elapsed = 30, time.perf_counter() - self.start
        filled = int(width * self.done / max(self.total, 1))
        ran = self.done - self.first
        eta = elapsed / ran * (self.total - self.done) if ran else float("nan")
        eta_text = f", ~{eta / 60:.1f} min left" if math.isfinite(eta) and self.done < self.total else ""
        sys.stderr.write(f"\rsweep [{'#' * filled}{'.' * (width - filled)}] {self.done}/{self.total} "
                         f"runs, {self.failed} failed, {elapsed / 60:.1f} min{eta_text}   ")
        if self.done >= self.total:
            sys.stderr.write("\n")
        sys.stderr.flush()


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
        return all(r["status"] == "complete" for r in self.rows) and len(self.rows) > 0


def _check_resume(out: Path, base: str) -> None:
    """Refuses to mix the runs of two different base scenarios in one folder."""
    from .scenario import ScenarioError, load_scenario
    previous = out / "scenario.yaml"
    if not (out / "runs.csv").is_file() or not previous.is_file():
        return
    try:
        old = base_text(load_scenario(previous, validate=False))
    except ScenarioError:
        old = None
    if old != base:
        raise SweepError(f"{out} holds runs of a different base scenario ({previous}); "
                         "use another --out folder, or delete it to start over")


def run_sweep(scenario, out: str | Path, *, executor: cf.Executor | None = None,
              workers: int | None = None, max_tasks_per_child: int = 4, isolate: bool = False,
              retry_failed: bool = False, progress: bool | None = None,
              on_row: Optional[Callable[[dict], None]] = None) -> SweepResult:
    """Runs ``scenario.sweep`` and writes its results folder ``out``; resumes a previous run.

    ``executor``: any concurrent.futures.Executor (left open); default a `process_pool` of
    ``workers`` (closed at the end). Runs already recorded in ``out/runs.csv`` as complete or
    failed are skipped (failed ones re-run with ``retry_failed``). ``isolate`` simulates each
    run in a subprocess of the worker. ``progress``: a bar on stderr (default: when a TTY).
    """
    from .report import write_atomic
    from .scenario import dump_scenario
    out = Path(out)
    specs = expand(scenario)
    paths = swept_paths(scenario.sweep)
    base = base_text(scenario)
    _check_resume(out, base)
    out.mkdir(parents=True, exist_ok=True)
    write_atomic(out / "scenario.yaml", dump_scenario(scenario))

    def row_of(spec: RunSpec, result: dict) -> dict:
        controller = spec.inputs.get("controller", scenario.controller)
        return {**result, "run_id": spec.run_id, "index": spec.index, "inputs": spec.inputs,
                **{p: spec.inputs[p] for p in paths}, "controller": controller,
                "overrides": spec.overrides}

    previous = read_runs_csv(out / "runs.csv")
    keep = FINISHED if not retry_failed else ("complete",)
    rows = {s.run_id: row_of(s, previous[s.run_id]) for s in specs
            if s.run_id in previous and previous[s.run_id]["status"] in keep}
    todo = [s for s in specs if s.run_id not in rows]
    bar = RunProgress(len(specs), len(rows), sys.stderr.isatty() if progress is None else progress)
    start = time.perf_counter()
    task = run_task_isolated if isolate else run_task
    own = executor is None and bool(todo)
    if own:
        executor = process_pool(workers, max_tasks_per_child=max_tasks_per_child)
    futures = {}
    try:
        bar()
        futures = {executor.submit(task, base, s.overrides): s for s in todo}
        for future in cf.as_completed(futures):
            spec = futures[future]
            try:
                result = future.result()
            except Exception as e:  # its worker died (or the executor broke): re-run on resume
                result = {"status": "crashed", "reason": f"{type(e).__name__}: {e}".strip()}
            rows[spec.run_id] = row_of(spec, result)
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
    ordered = sorted(rows.values(), key=lambda r: r["index"])
    write_runs_csv(out / "runs.csv", ordered, paths)
    summary = summarize(ordered)
    write_summary(out, summary)
    plot_summary(ordered, paths, out / "summary.png")
    return SweepResult(out, ordered, len(todo), len(specs) - len(todo), summary,
                       time.perf_counter() - start)


__all__ = ["SweepConfig", "RandomConfig", "Distribution", "SweepError", "RunSpec", "SweepResult",
           "expand", "override_texts", "run_id", "resolve", "base_text", "get_path", "set_path",
           "run_task", "run_task_isolated", "process_pool", "dask_executor", "run_sweep",
           "summarize", "format_summary", "METRIC_COLUMNS"]
