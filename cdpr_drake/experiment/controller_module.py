"""A user's controller from ``--controller-module FILE.py:ClassName``, and the controller port
contract it must have (README, "The controller port contract")."""

from __future__ import annotations

import sys
from pathlib import Path


class ControllerModuleError(Exception):
    """A controller module that cannot be loaded or breaks the port contract: one line, naming
    the file or the ports."""


class ControllerModule:
    """A user's controller class from ``--controller-module FILE.py:ClassName``.

    The class is imported from the file and built as ``ClassName(model, period=...,
    initial_pose=...)``: the scenario's robot (`config.build_model`), its control period and the
    trajectory's first pose. The instance must have the controller port contract's ports
    (`CONTRACT`, sizes for m cables), checked before anything runs.
    """

    def __init__(self, spec: str, cls, name: str, path: Path):
        self.spec, self.cls, self.name = spec, cls, name
        #: FILE.py:ClassName with FILE's absolute path: what a sweep's workers load
        self.absolute_spec = f"{path.resolve()}:{cls.__name__}"

    @classmethod
    def load(cls, spec: str, scenario) -> "ControllerModule":
        import importlib.util
        path, sep, class_name = spec.rpartition(":")
        if not sep or not path or not class_name:
            raise ControllerModuleError(f"--controller-module {spec!r}: FILE.py:ClassName required, e.g. "
                           "examples/custom_controller.py:GravityCompensatedPD")
        if not Path(path).is_file():
            raise ControllerModuleError(f"--controller-module {spec!r}: no such file {path!r}")
        module_name = f"cdpr_drake_user_controller_{abs(hash(str(Path(path).resolve())))}"
        try:
            loader = importlib.util.spec_from_file_location(module_name, path)
            module = importlib.util.module_from_spec(loader)
            sys.modules[module_name] = module  # dataclasses and pickling look classes up here
            loader.loader.exec_module(module)
        except Exception as e:  # the user's file: say what it raised, in one line
            raise ControllerModuleError(f"--controller-module {spec!r}: importing {path} failed "
                           f"({type(e).__name__}: {' '.join(str(e).split())[:200]})") from None
        found = getattr(module, class_name, None)
        if not isinstance(found, type):
            classes = sorted(n for n, v in vars(module).items()
                             if isinstance(v, type) and v.__module__ == module_name)
            raise ControllerModuleError(f"--controller-module {spec!r}: {path} has no class {class_name!r}; "
                           f"its classes: {', '.join(classes) or 'none'}")
        loaded = cls(spec, found, class_name, Path(path))
        loaded.name = loaded.instance(scenario).get_name() or class_name
        return loaded

    def instance(self, scenario):
        """A new instance for one diagram (a System belongs to one), its ports checked."""
        from pydrake.systems.framework import System

        from ..config import build_model
        model = build_model(scenario)
        try:
            system = self.cls(model, period=scenario.control_period,
                              initial_pose=scenario.trajectory[0].pose)
        except Exception as e:
            raise ControllerModuleError(f"--controller-module {self.spec!r}: {self.cls.__name__}(model, period="
                           f"{scenario.control_period:g}, initial_pose=...) failed ({type(e).__name__}: "
                           f"{' '.join(str(e).split())[:200]})") from None
        if not isinstance(system, System):
            raise ControllerModuleError(f"--controller-module {self.spec!r}: {self.cls.__name__} is not a Drake "
                           "System (a LeafSystem or a Diagram)")
        check_contract(system, model.num_cables, f"--controller-module {self.spec!r}")
        return system


def contract_ports(m: int) -> dict:
    """The controller port contract (`systems.controller`) for m cables: ("input" | "output",
    port name) -> size."""
    from ..layouts import desired_layout
    return {("input", "motor_angles"): m, ("input", "motor_speeds"): m,
            ("input", "desired"): desired_layout(m).size,
            ("output", "wrench_command"): 6, ("output", "joint_feedforward"): m,
            ("output", "pose_estimate"): 6, ("output", "fk_failures"): 1}


def check_contract(system, m: int, label: str) -> None:
    """Refuses (ControllerModuleError) a controller without a port of the contract or with one of the wrong
    size, naming every port missing or wrong and the ports it has."""
    have = {"input": {system.get_input_port(i).get_name(): system.get_input_port(i).size()
                      for i in range(system.num_input_ports())},
            "output": {system.get_output_port(i).get_name(): system.get_output_port(i).size()
                       for i in range(system.num_output_ports())}}
    wrong = []
    for (kind, port), size in contract_ports(m).items():
        if port not in have[kind]:
            wrong.append(f"no {kind} port {port!r} ({size} values)")
        elif have[kind][port] != size:
            wrong.append(f"{kind} port {port!r} has {have[kind][port]} values, {size} required")
    if wrong:
        listing = "; ".join(f"{kind}s: {', '.join(f'{n} ({k})' for n, k in ports.items()) or 'none'}"
                            for kind, ports in have.items())
        raise ControllerModuleError(f"{label}: not the controller port contract for {m} cables: {'; '.join(wrong)} "
                       f"(it has {listing}; see README, 'The controller port contract')")
