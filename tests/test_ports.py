"""The typed port getters of the shipped blocks (`systems.ports.port_getters`): on the blocks of
a built realistic diagram (elastic plant, encoders, composite controller), each getter returns
the port of its name, and every port of every shipped block has its getter (a controller's law's
own ports too: getters of the instance)."""

import pytest

from cdpr_drake.config import load_scenario
from cdpr_drake.experiment import make_diagram
from cdpr_drake.systems.ports import port_getters

REALISTIC = "scenarios/cogiro_realistic.yaml"
BLOCKS = ("cdpr_plant", "winch_friction", "payload_schedule", "trajectory", "controller",
          "tension_distribution", "motor_torque", "encoders", "external_wrench")


@pytest.fixture(scope="module")
def systems():
    from pathlib import Path
    scenario = load_scenario(Path(__file__).resolve().parent.parent / REALISTIC, overrides=[
        "{faults: {external_wrench: {start: 0.1, duration: 0.1, wrench: [1.0, 0, 0, 0, 0, 0]}}}"])
    diagram = make_diagram(scenario, controller="composite", log=False).diagram
    return {s.get_name(): s for s in diagram.GetSystems()}


def _getters(system, kind):
    return {name[4:-len(f"_{kind}_port")]: getattr(system, name)() for name in dir(system)
            if name.startswith("get_") and name.endswith(f"_{kind}_port")
            and not name.startswith(("get_input_port", "get_output_port"))
            and (system.HasInputPort if kind == "input" else system.HasOutputPort)(name[4:-len(f"_{kind}_port")])}


@pytest.mark.parametrize("block", BLOCKS)
def test_every_port_of_a_shipped_block_has_its_getter(systems, block):
    system = systems[block]
    for kind, count, port in (("input", system.num_input_ports(), system.get_input_port),
                              ("output", system.num_output_ports(), system.get_output_port)):
        names = [port(i).get_name() for i in range(count)]
        got = _getters(system, kind)
        assert sorted(got) == sorted(names), (block, kind)
        for name, found in got.items():
            assert found.get_name() == name and found.get_index() == names.index(name)


def test_a_getter_of_a_port_the_block_lacks_raises_naming_it(systems):
    # the rigid-cable plant has no cable_stretch, a controller without tension sensors no
    # measured_tensions input: their getters exist (one class) and Drake refuses the name
    from cdpr_drake.config import default_scenario_path
    diagram = make_diagram(load_scenario(default_scenario_path()), controller="pd", log=False).diagram
    plant = diagram.GetSubsystemByName("cdpr_plant")
    with pytest.raises(RuntimeError, match="cable_stretch"):
        plant.get_cable_stretch_output_port()


def test_the_decorator_names_and_documents_its_getters():
    class Fake:
        def GetInputPort(self, name):
            return ("in", name)

        def GetOutputPort(self, name):
            return ("out", name)

    Fake = port_getters(inputs=("a",), outputs=("b", "c"))(Fake)
    assert Fake().get_a_input_port() == ("in", "a") and Fake().get_c_output_port() == ("out", "c")
    assert Fake.get_b_output_port.__name__ == "get_b_output_port" and "``b``" in Fake.get_b_output_port.__doc__
    assert not hasattr(Fake, "get_a_output_port")
