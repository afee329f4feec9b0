"""Typed port getters, as Drake's own systems have them (``get_state_output_port()``): a class
decorator giving a system ``get_NAME_input_port()`` and ``get_NAME_output_port()`` for each of
its named ports, so that a diagram connects ports by method and a misspelt name fails where it
is written."""

from __future__ import annotations


def _getter(cls, name: str, kind: str):
    def get(self):
        return self.GetInputPort(name) if kind == "input" else self.GetOutputPort(name)
    get.__name__ = f"get_{name}_{kind}_port"
    get.__qualname__ = f"{cls.__qualname__}.{get.__name__}"
    get.__doc__ = f"The ``{name}`` {kind} port (`{cls.__name__}`'s docstring says what it carries)."
    return get


def port_getters(*, inputs=(), outputs=()):
    """Adds ``get_NAME_input_port`` for each name of ``inputs`` and ``get_NAME_output_port`` for
    each of ``outputs`` to the decorated System class."""
    def decorate(cls):
        for kind, names in (("input", inputs), ("output", outputs)):
            for name in names:
                setattr(cls, f"get_{name}_{kind}_port", _getter(cls, name, kind))
        return cls
    return decorate
