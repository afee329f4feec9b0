"""Loading a scenario: defaults, then a YAML file, then YAML text overrides (as Drake's
hardware_sim layers them), each checked against the schema (`config.scenario`) with messages
that name the field, then validated once (`config.validation.validate_scenario`)."""

from __future__ import annotations

import copy
import dataclasses
import difflib
import typing
from pathlib import Path
from typing import Union

from pydrake.common.yaml import yaml_dump_typed, yaml_load_typed

from ..model import PER_CABLE
from .scenario import RENAMED_TAGS, Scenario, ScenarioError
from .validation import validate_scenario

class _Tagged(dict):
    """A YAML mapping written with a type tag (``!JointPDConfig {...}``); ``tag`` is its name."""

    tag = ""


def _raw_yaml(label: str, text: str):
    """The YAML ``text`` as plain dicts/lists/scalars (tags kept on `_Tagged` mappings), so the
    schema check below can name the field of any mistake; ScenarioError on a syntax error."""
    import yaml  # PyYAML, a dependency of pydrake.common.yaml

    class Loader(yaml.SafeLoader):
        def construct_mapping(self, node, deep=False):
            # YAML lets a repeated key silently override the first: a scenario typo that would
            # run the wrong experiment, so it is refused (merge keys "<<" may still override)
            first = {}
            for key_node, _ in node.value:
                if key_node.tag == "tag:yaml.org,2002:merge":
                    continue
                key = self.construct_object(key_node, deep=deep)
                if not isinstance(key, typing.Hashable):
                    continue            # SafeLoader's own check refuses it
                if key in first:
                    raise yaml.constructor.ConstructorError(
                        None, None, f"the key {key!r} is given twice (first at line "
                        f"{first[key].line + 1}); each key once allowed", key_node.start_mark)
                first[key] = key_node.start_mark
            return super().construct_mapping(node, deep=deep)

    def tagged(loader, suffix, node):
        value = _Tagged(loader.construct_mapping(node, deep=True)
                        if isinstance(node, yaml.MappingNode) else {})
        value.tag = suffix
        return value

    Loader.add_multi_constructor("!", tagged)
    try:
        data = yaml.load(text, Loader=Loader)  # noqa: S506 (a SafeLoader subclass)
    except yaml.YAMLError as e:
        mark = getattr(e, "problem_mark", None)
        where = f" at line {mark.line + 1}, column {mark.column + 1}" if mark is not None else ""
        problem = getattr(e, "problem", None) or " ".join(str(e).split())
        raise ScenarioError(f"{label}: not valid YAML{where}: {problem}") from None
    if data is not None and not isinstance(data, dict):
        raise ScenarioError(f"{label}: the top level is a {type(data).__name__} ({_short(data)}); "
                            "a mapping of scenario fields required, e.g. '{duration: 5.0}'")
    return data


def _short(value, limit: int = 60) -> str:
    text = repr(dict(value) if isinstance(value, _Tagged) else value)
    return text if len(text) <= limit else text[:limit - 3] + "..."


def _schema_fields(schema) -> dict | None:
    """{field: type} of a dataclass or of a Drake-bound struct (``__fields__``); None otherwise."""
    if dataclasses.is_dataclass(schema) and isinstance(schema, type):
        return typing.get_type_hints(schema)
    fields = getattr(schema, "__fields__", None)
    if isinstance(fields, tuple) and all(hasattr(f, "name") for f in fields):
        return {f.name: f.type for f in fields}
    return None


def _per_cable_fields(schema) -> set:
    """The fields of a dataclass ``schema`` made by `model.per_cable_field`."""
    if not dataclasses.is_dataclass(schema):
        return set()
    return {f.name for f in dataclasses.fields(schema) if f.metadata.get(PER_CABLE)}


def _check_raw(value, schema, path: str, label: str, current=None, *, per_cable: bool = False):
    """Refuses, naming the field, what `yaml_load_typed` would refuse with a message that does
    not (an unknown key, a string for a number) or would accept silently but wrongly (an
    untagged controller entry, which becomes a JointPDConfig). ``current``: the value being
    overridden. Returns ``value``, or, for a field of per-cable values (``per_cable``) given one
    number, that number in a list (the mappings above it updated in place)."""
    def refuse(allowed):
        raise ScenarioError(f"{label}: {path or 'scenario'} = {_short(value)}; {allowed}")

    origin, args = typing.get_origin(schema), typing.get_args(schema)
    fields = _schema_fields(schema)
    if fields is not None:
        _check_fields(value, schema, fields, path, label, current, refuse)
    elif origin is Union:
        return _check_union(value, args, path, label, current, per_cable, refuse)
    elif origin is list:
        if per_cable and not isinstance(value, list):
            _check_raw(value, args[0], path, label)
            return [value]              # one value for every cable
        if not isinstance(value, list):
            refuse(f"a list required{' (e.g. [0.0, 1.0])' if args and args[0] is float else ''}")
        for i, item in enumerate(value):
            _check_raw(item, args[0], f"{path}[{i}]", label)
    elif origin is dict:
        if not isinstance(value, dict):
            refuse("a mapping required")
        for key, item in list(value.items()):
            checked = _check_raw(item, args[1], f"{path}.{key}", label,
                                 current.get(key) if isinstance(current, dict) else None)
            if checked is not item:
                value[key] = checked
    elif schema in (float, int):
        ok = isinstance(value, (int, float)) and not isinstance(value, bool)
        if isinstance(value, str):  # Drake's reader parses numbers PyYAML keeps as text (1e3)
            try:
                float(value)
                ok = schema is float
            except ValueError:
                pass
        if not ok:
            refuse("a number required" if schema is float else "an integer required")
    elif schema is str and not isinstance(value, str):
        refuse("a string required")
    elif schema is bool and not isinstance(value, bool):
        refuse("true or false required")
    return value


def _check_fields(value, schema, fields: dict, path: str, label: str, current, refuse) -> None:
    """`_check_raw` of a mapping of the dataclass ``schema``'s ``fields``: every key one of them,
    each value checked (and replaced in ``value`` when the check returns another)."""
    if not isinstance(value, dict):
        refuse(f"a mapping of {schema.__name__} fields required ({', '.join(fields)})")
    per_cable_fields = _per_cable_fields(schema)
    for key, item in list(value.items()):
        where = f"{path}.{key}" if path else str(key)
        if key not in fields:
            close = difflib.get_close_matches(str(key), list(fields), n=1)
            hint = f"did you mean {close[0]!r}? " if close else ""
            raise ScenarioError(f"{label}: unknown field {where!r}; {hint}allowed in "
                                f"{path or 'the top level'}: {', '.join(fields)}")
        checked = _check_raw(item, fields[key], where, label, getattr(current, key, None),
                             per_cable=key in per_cable_fields)
        if checked is not item:
            value[key] = checked


def _check_union(value, args, path: str, label: str, current, per_cable: bool, refuse):
    """`_check_raw` of a Union ``args``: None for an Optional, the one option, the first option
    an untagged value fits, or the tagged dataclass (a renamed or unknown tag refused)."""
    options = [a for a in args if a is not type(None)]
    if value is None and len(options) < len(args):
        return
    if len(options) == 1:
        return _check_raw(value, options[0], path, label, current, per_cable=per_cable)
    if all(_schema_fields(a) is None for a in options):  # untagged, e.g. Union[float, str]
        for option in options:
            try:
                return _check_raw(value, option, path, label, current)
            except ScenarioError:
                pass
        refuse(f"one of {', '.join(getattr(a, '__name__', str(a)) for a in options)} required")
    names = {a.__name__: a for a in options}
    tag = getattr(value, "tag", "")
    if tag in RENAMED_TAGS and RENAMED_TAGS[tag] in names:
        refuse(f"the tag !{tag} is now !{RENAMED_TAGS[tag]}: write !{RENAMED_TAGS[tag]} {{...}}")
    if tag and tag not in names:
        refuse(f"the tag !{tag} is not a known type; one of {', '.join('!' + n for n in names)}")
    if not tag and current is not None and type(current) is not options[0]:
        refuse(f"an entry overriding a {type(current).__name__} needs its tag: "
               f"!{type(current).__name__} {{...}} (untagged, it would become a {options[0].__name__})")
    return _check_raw(value, names[tag] if tag else options[0], path, label,
                      current if type(current) is (names[tag] if tag else options[0]) else None)


def _yaml_text(data) -> str:
    """``data`` of `_raw_yaml` (with its tags) as YAML text again, for `yaml_load_typed`."""
    import yaml

    class Dumper(yaml.SafeDumper):
        def ignore_aliases(self, data):   # each value written out: no anchors to resolve
            return True

    Dumper.add_representer(_Tagged, lambda dumper, value: dumper.represent_mapping(f"!{value.tag}", dict(value)))
    return yaml.dump(data, Dumper=Dumper, sort_keys=False)


def load_typed(schema, text: str, label: str, *, defaults=None):
    """The dataclass ``schema`` read from the YAML ``text`` over ``defaults`` (default: the
    schema's own), as a scenario is read: a syntax error, a repeated or unknown key, a value of
    the wrong type raise ScenarioError naming ``label`` and the field; an empty text gives the
    defaults."""
    defaults = schema() if defaults is None else defaults
    raw = _raw_yaml(label, text)
    if raw is None:  # an empty file or text: nothing to override
        return defaults
    given = copy.deepcopy(raw)
    _check_raw(raw, schema, "", label, defaults)
    if raw != given:  # a per-cable field given one number, now in a list: read that text
        text = _yaml_text(raw)
    try:
        return yaml_load_typed(schema=schema, data=text, defaults=defaults)
    except Exception as e:  # what the check above missed, in the YAML reader's words
        raise ScenarioError(f"{label}: {' '.join(str(e).split())}") from None


def load_scenario(filename: str | Path | None = None, *, overrides: list[str] | tuple = (),
                  validate: bool = True) -> Scenario:
    """Defaults, then ``filename``, then each YAML text of ``overrides`` (hardware_sim style).

    Mappings merge into what is below them (``{robot: {tension_max: 4000}}`` changes one field);
    lists replace (``trajectory``). Any mistake raises ScenarioError naming the file (or the
    override), the field, the value and what is allowed; with ``validate`` the result is also
    checked by `validate_scenario` (geometry, ranges, the wrench-feasible workspace).
    """
    scenario = Scenario()
    sources = ([(str(filename), Path(filename))] if filename else []) + [
        (f"--scenario-text {text!r}", text) for text in overrides]
    for label, source in sources:
        if isinstance(source, Path):
            if not source.is_file():
                raise ScenarioError(f"{label}: no such scenario file"
                                    f"{' (it is a folder)' if source.is_dir() else ''}")
            try:
                source = source.read_text()
            except (OSError, UnicodeDecodeError) as e:
                raise ScenarioError(f"{label}: cannot be read ({e})") from None
        scenario = load_typed(Scenario, source, label, defaults=scenario)
    if validate:
        label = str(filename) if filename else "<defaults>"
        if overrides:
            label += " with --scenario-text " + " ".join(repr(t) for t in overrides)
        validate_scenario(scenario, source=label)
    return scenario


def dump_scenario(scenario: Scenario) -> str:
    """The resolved scenario as YAML (so any run can be repeated exactly)."""
    return yaml_dump_typed(scenario)


def default_scenario_path() -> Path:
    """The shipped paper scenario, ``scenarios/cogiro_pick_and_place.yaml`` of the source tree."""
    return Path(__file__).resolve().parents[2] / "scenarios" / "cogiro_pick_and_place.yaml"
