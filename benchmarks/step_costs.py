"""Cost of one 0.5 ms sample of each block, on pinned contexts (median and 99th percentile, us).

Measures, in one run: each controller's discrete update (forward kinematics, Jacobian,
regressors and adaptation included), the tension distribution block, the plant's discrete
step and its continuous derivative (the ``time_step: 0`` model at the same state and inputs),
the trajectory source and the winch friction; the stretch-aware and the damped controllers'
updates on the realistic scenario beside its adaptive controller's (and their ratios; the
damping is closed inside the controller's update, `systems.tension_damping`); the elastic-cable plants' steps (default
ElasticCables and ElasticCatenaryCables, capstan mu = 0.25) with the same inputs, the straight
one's ratio to the rigid step and the catenary's to the straight one.
Inputs: those of the CoGiRo pick-and-place diagram's default context at t = 25 s (references of the transfer, pallet carried; the platform
at its initial state). "FixValue + Eval" rows include fixing a new input value (which forces
the recompute), costlier than the port reads of a running diagram.

    python benchmarks/step_costs.py [--samples 3000]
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


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--samples", type=int, default=3000)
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
    # the stretch-aware controllers on the realistic file (elastic plant, sensors), beside its
    # adaptive controller pinned the same way
    realistic = load_scenario(Path(__file__).resolve().parent.parent / "scenarios" / "cogiro_realistic.yaml")
    stretch_rows = {}
    for name in ("adaptive", "adaptive+elastic", "composite+elastic", "composite", "adaptive+damping",
                 "composite+damping"):
        handles = make_diagram(realistic, controller=name, log=False)
        root = handles.diagram.CreateDefaultContext()
        root.SetTime(25.0)
        ctrl = handles.diagram.GetSubsystemByName("controller")
        ctx = ctrl.GetMyContextFromRoot(root)
        pinned = ctrl.CreateDefaultContext()
        pinned.SetTime(25.0)
        for i in range(ctrl.num_input_ports()):
            ctrl.get_input_port(i).FixValue(pinned, ctrl.get_input_port(i).Eval(ctx).copy())

        def realistic_update(pinned=pinned, ctrl=ctrl):
            pinned.SetTime(pinned.get_time())
            ctrl.EvalUniquePeriodicDiscreteUpdate(pinned)
        stretch_rows[name] = _time(realistic_update, args.samples)
        rows.append((f"controller update, realistic: {name}", stretch_rows[name]))
    print(describe())
    print(f"{'block':<44}{'median us':>12}{'p99 us':>10}")
    for label, us in rows:
        print(f"{label:<44}{np.median(us):>12.1f}{np.percentile(us, 99):>10.1f}")
    print(f"elastic / rigid plant step (medians): {ratio:.2f}")
    print(f"catenary / elastic plant step (medians): {sag_ratio:.2f}")
    for name in ("adaptive+elastic", "composite+elastic", "composite", "adaptive+damping", "composite+damping"):
        print(f"{name} / adaptive update, realistic (medians): "
              f"{np.median(stretch_rows[name]) / np.median(stretch_rows['adaptive']):.2f}")
    print(f"composite+damping / composite update, realistic (medians): "
          f"{np.median(stretch_rows['composite+damping']) / np.median(stretch_rows['composite']):.2f}")


if __name__ == "__main__":
    main()
