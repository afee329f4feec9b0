"""Cost of one 0.5 ms sample of each block, on pinned contexts (median and 99th percentile, us).

Measures, in one run: each controller's discrete update (forward kinematics, Jacobian,
regressors and adaptation included), the tension distribution block, the plant's discrete
step and its continuous derivative (the ``time_step: 0`` model at the same state and inputs),
the trajectory source and the winch friction; every controller update of the realistic
scenario, timed interleaved (rounds that visit each in turn, so a change of the machine's load
falls on all alike), with each one's ratio to the adaptive (and the composite) update there (the
damping is closed inside the controller's update, `systems.tension_damping`); the elastic-cable plants' steps (default
ElasticCables and ElasticCatenaryCables, capstan mu = 0.25) with the same inputs, the straight
one's ratio to the rigid step and the catenary's to the straight one.
Inputs: those of the CoGiRo pick-and-place diagram's default context at t = 25 s (references of the transfer, pallet carried; the platform
at its initial state). "FixValue + Eval" rows include fixing a new input value (which forces
the recompute), costlier than the port reads of a running diagram.

    python benchmarks/step_costs.py [--samples 3000] [--rounds 10]
"""

from __future__ import annotations

import argparse
import time
from pathlib import Path

import numpy as np

from machine import describe  # benchmarks/machine.py (this script's directory)

from cdpr_drake.truth.cables import DrawingPointFriction, ElasticCables, ElasticCatenaryCables
from cdpr_drake.config import default_scenario_path, load_scenario
from cdpr_drake.experiment.diagram import make_diagram
from cdpr_drake.systems.plant import CdprPlant


def _time(fn, samples: int) -> np.ndarray:
    fn()  # warm caches and lazy imports
    out = np.empty(samples)
    for k in range(samples):
        start = time.perf_counter_ns()
        fn()
        out[k] = (time.perf_counter_ns() - start) / 1e3
    return out


def _time_interleaved(fns: dict, samples: int, rounds: int) -> dict:
    """``samples`` timings of each of ``fns`` (us), taken in ``rounds`` rounds that visit every
    function in turn, starting one further each round: a load change falls on all alike."""
    for fn in fns.values():
        fn()
    names = list(fns)
    out = {name: [] for name in names}
    for r in range(rounds):
        for name in names[r % len(names):] + names[:r % len(names)]:
            out[name].append(_time(fns[name], max(1, samples // rounds)))
    return {name: np.concatenate(out[name]) for name in names}


def _pinned_update(scenario, name: str):
    """The discrete update of controller ``name`` on a context pinned at the diagram's inputs at
    t = 25 s; each call invalidates the caches as a new sample does."""
    handles = make_diagram(scenario, controller=name, log=False)
    root = handles.diagram.CreateDefaultContext()
    root.SetTime(25.0)
    ctrl = handles.diagram.GetSubsystemByName("controller")
    ctx = ctrl.GetMyContextFromRoot(root)
    pinned = ctrl.CreateDefaultContext()
    pinned.SetTime(25.0)
    for i in range(ctrl.num_input_ports()):
        ctrl.get_input_port(i).FixValue(pinned, ctrl.get_input_port(i).Eval(ctx).copy())

    def update():
        pinned.SetTime(pinned.get_time())
        ctrl.EvalUniquePeriodicDiscreteUpdate(pinned)
    return update


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--samples", type=int, default=3000)
    parser.add_argument("--rounds", type=int, default=10,
                        help="interleaving rounds of the realistic file's controller updates")
    args = parser.parse_args()
    scenario = load_scenario(default_scenario_path())
    rows = []
    for name in scenario.controllers:
        handles = make_diagram(scenario, controller=name, log=False)
        diagram = handles.diagram
        root = diagram.CreateDefaultContext()
        root.SetTime(25.0)  # mid-transfer: moving, payload on
        ctrl = diagram.GetSubsystemByName("controller")
        ctx = ctrl.GetMyContextFromRoot(root)
        # pin the controller inputs at their values in the running diagram
        values = [ctrl.get_input_port(i).Eval(ctx).copy() for i in range(ctrl.num_input_ports())]
        pinned = ctrl.CreateDefaultContext()
        pinned.SetTime(25.0)
        for i, v in enumerate(values):
            ctrl.get_input_port(i).FixValue(pinned, v)
        def ctrl_update():
            pinned.SetTime(pinned.get_time())  # invalidate caches, as a new sample does
            ctrl.EvalUniquePeriodicDiscreteUpdate(pinned)
        rows.append((f"controller update: {name}", _time(ctrl_update, args.samples)))
        if name == "adaptive":
            td = diagram.GetSubsystemByName("tension_distribution")
            tctx = td.CreateDefaultContext()
            wrench, pose = (td.get_input_port(i).Eval(td.GetMyContextFromRoot(root)).copy() for i in range(2))

            def td_call():
                td.get_input_port(0).FixValue(tctx, wrench)  # new input value: forces a recompute
                td.get_input_port(1).FixValue(tctx, pose)
                td.GetOutputPort("tensions").Eval(tctx)
            rows.append(("tension distribution (2 FixValue + Eval)", _time(td_call, args.samples)))
            plant = diagram.GetSubsystemByName("cdpr_plant")
            pctx = plant.CreateDefaultContext()
            proot = plant.GetMyContextFromRoot(root)
            for i in range(plant.num_input_ports()):
                port = plant.get_input_port(i)
                if port.HasValue(proot):  # optional inputs (external_wrench) may be unconnected
                    port.FixValue(pctx, port.Eval(proot).copy())

            def plant_step():
                pctx.SetTime(pctx.get_time())  # invalidate the per-state cache like a real step
                plant.EvalUniquePeriodicDiscreteUpdate(pctx)
            rows.append(("plant discrete step", _time(plant_step, args.samples)))
            # the elastic-cable plants (straight and sagging: ElasticCables, ElasticCatenaryCables
            # defaults; capstan mu = 0.25), same inputs, at their static starts at the rigid
            # plant's pose
            cable_us = {}
            for label, cables in (("elastic cables", ElasticCables()),
                                  ("catenary cables", ElasticCatenaryCables())):
                elastic = CdprPlant(handles.model, initial_pose=plant.GetOutputPort("pose").Eval(proot),
                                    cables=cables, drawing_point_friction=DrawingPointFriction(0.25))
                ectx = elastic.CreateDefaultContext()
                for i in range(plant.num_input_ports()):
                    port = plant.get_input_port(i)
                    if port.HasValue(proot):
                        elastic.get_input_port(i).FixValue(ectx, port.Eval(proot).copy())

                def elastic_step(elastic=elastic, ectx=ectx):
                    ectx.SetTime(ectx.get_time())
                    elastic.EvalUniquePeriodicDiscreteUpdate(ectx)
                cable_us[label] = _time(elastic_step, args.samples)
                rows.append((f"plant discrete step, {label}", cable_us[label]))
            ratio = np.median(cable_us["elastic cables"]) / np.median(rows[-3][1])
            sag_ratio = np.median(cable_us["catenary cables"]) / np.median(cable_us["elastic cables"])
            # the continuous model (time_step 0), same state and inputs: one derivative call
            continuous = CdprPlant(handles.model, time_step=0.0)
            cctx = continuous.CreateDefaultContext()
            x = plant.platform_state(plant.GetMyContextFromRoot(root))
            cctx.SetContinuousState(x)
            for i in range(continuous.num_input_ports()):
                port = plant.get_input_port(i)
                if port.HasValue(proot):
                    continuous.get_input_port(i).FixValue(cctx, port.Eval(proot).copy())

            def plant_derivative():
                cctx.SetTime(cctx.get_time())  # invalidate, as a new integrator stage does
                continuous.EvalTimeDerivatives(cctx)
            rows.append(("plant derivative (time_step 0)", _time(plant_derivative, args.samples)))
            friction = diagram.GetSubsystemByName("winch_friction")
            fctx = friction.CreateDefaultContext()
            qdot = friction.get_input_port().Eval(friction.GetMyContextFromRoot(root)).copy()

            def friction_eval():
                friction.get_input_port().FixValue(fctx, qdot)  # new input: forces a recompute
                friction.get_output_port().Eval(fctx)
            rows.append(("winch friction (FixValue + Eval)", _time(friction_eval, args.samples)))
            source = diagram.GetSubsystemByName("trajectory")
            sctx = source.CreateDefaultContext()
            t = [25.0]

            def source_eval():
                t[0] += 5e-4
                sctx.SetTime(t[0])
                source.GetOutputPort("desired").Eval(sctx)
            rows.append(("trajectory source (one time)", _time(source_eval, args.samples)))
    # every controller of the realistic file (elastic plant, sensors), pinned the same way and
    # timed interleaved, so that a change of the machine's load falls on all of them alike
    realistic = load_scenario(Path(__file__).resolve().parent.parent / "scenarios" / "cogiro_realistic.yaml")
    updates = {name: _pinned_update(realistic, name) for name in realistic.controllers}
    stretch_rows = _time_interleaved(updates, args.samples, args.rounds)
    rows += [(f"controller update, realistic: {name}", us) for name, us in stretch_rows.items()]
    print(describe())
    print(f"{'block':<52}{'median us':>12}{'p99 us':>10}")
    for label, us in rows:
        print(f"{label:<52}{np.median(us):>12.1f}{np.percentile(us, 99):>10.1f}")
    print(f"elastic / rigid plant step (medians): {ratio:.2f}")
    print(f"catenary / elastic plant step (medians): {sag_ratio:.2f}")
    for name, us in stretch_rows.items():
        base = "composite" if name.startswith("composite+") else "adaptive"
        if name != base and base in stretch_rows:
            ratios = [f"{np.median(us) / np.median(stretch_rows[ref]):.2f} of {ref}"
                      for ref in dict.fromkeys(("adaptive", base))]
            print(f"{name} update, realistic (medians, interleaved): {', '.join(ratios)}")

if __name__ == "__main__":
    main()
