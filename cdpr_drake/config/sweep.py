"""The sweep section of a scenario and its expansion into runs (sweeps and Monte Carlo: many
runs of one scenario, each with some fields changed).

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

A ``--scenario-text`` (or a file layered on another) merges its ``grid`` and ``vectors`` into
the file's, axis by axis: it adds axes and replaces the values of those it names. An axis given
no values, ``[]``, is dropped: ``--scenario-text '{sweep: {grid: {"payload.com[0]": []}}}'`` runs
the grid without it (the field keeps the scenario's value).

`expand` turns it into `RunSpec`s. A run's values reach the scenario as YAML override texts
layered on the base scenario by `load_scenario` (one text per field, in path order); the run id
is a hash of those texts, so the same values give the same id on every machine and resuming
matches runs by id. Two facts of `pydrake.common.yaml.yaml_load_typed(defaults=...)` (checked by
tests/test_sweep.py) shape the texts:

- an override of a union-typed value (``controllers.NAME``) must carry the tag of the value's
  current type: with the same tag it is merged into the existing controller (its other fields
  kept); untagged it would become the union's first type (a JointPDConfig) and with another tag a
  fresh controller of defaults;
- a list is replaced as a whole, so ``payload.com[0]`` is written as the whole base list with
  that element changed (all elements swept of one list go into one text), and a number given
  for a list field becomes a one-element list (for the friction fields: every winch).

Random draws: each parameter has its own generator seeded from (seed, path), so adding a
parameter leaves the others' draws alone, and raising `samples` keeps the first draws (the
finished runs are then skipped). The same draws are used at every grid point (paired samples:
controllers and grid values are compared on the same draws).

Running the runs is `experiment.sweep_runner`; their results files, `experiment.sweep_results`.
"""

# No `from __future__ import annotations`: pydrake's YAML reader needs the dataclass fields'
# types as objects, not strings.
import dataclasses
import hashlib
import itertools
import json
import math
import re
import typing
import zlib
from typing import Union

import numpy as np

from .loading import dump_scenario, load_scenario
from .scenario import Distribution, ScenarioError, SweepConfig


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
    obj, declared, steps, where = scenario, type(scenario), [], "scenario"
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
    """The swept paths in column order: grid, vectors, random (not the dropped axes, ``[]``)."""
    return [p for p, v in config.grid.items() if len(v)] + [p for p, v in config.vectors.items() if len(v)] + (
        list(config.random.parameters) if config.random.samples > 0 else [])


def expand(scenario, config: SweepConfig | None = None) -> list[RunSpec]:
    """The runs of ``config`` (default ``scenario.sweep``) on ``scenario``, duplicates dropped.

    Order: the grid's product (first axis slowest), each point with every random sample.
    """
    config = config if config is not None else scenario.sweep
    if config is None:
        raise SweepError("the scenario has no `sweep` section (see scenarios/cogiro_payload_sweep.yaml)")
    axes = [(p, list(v)) for p, v in config.grid.items() if len(v)] + [
        (p, [list(x) for x in v]) for p, v in config.vectors.items() if len(v)]  # []: dropped
    random = config.random
    if random.samples < 0:
        raise SweepError(f"sweep.random.samples = {random.samples}; >= 0 required")
    if random.samples > 0 and not random.parameters:
        raise SweepError("sweep.random.samples > 0 but no sweep.random.parameters")
    draws = {p: _draw(p, d, random.samples, random.seed) for p, d in random.parameters.items()} \
        if random.samples > 0 else {}
    if not axes and not draws:
        raise SweepError("the sweep has no grid axes (an axis given [] is dropped) and no random samples")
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
    return dump_scenario(dataclasses.replace(scenario, sweep=None))


def resolve(base: str, overrides: list[str]):
    """The scenario of one run: the base text, then its override texts (validated).

    A ScenarioError names the run's override texts, not the (long) base text."""
    try:
        return load_scenario(overrides=[base, *overrides])
    except ScenarioError as e:
        text = str(e).replace(f"--scenario-text {base!r}", "the sweep's base scenario")
        raise ScenarioError(text.replace(repr(base), "<the sweep's base scenario>")) from None
