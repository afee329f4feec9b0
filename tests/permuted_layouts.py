"""Short runs of the shipped scenarios with the kernels' settings layouts and theta stored in
another order (`tests/test_layouts.py`): ``python tests/permuted_layouts.py {named,permuted} OUT.npz``.

The compiled kernels read these layouts through index constants of `cdpr_drake.layouts` frozen
at their compile time, so the order is changed where the constants come from: `layouts` is
executed with each layout below rebuilt in another order as it is assigned, before any kernel
module imports it. Run with NUMBA_DISABLE_JIT=1 (the kernels as Python, no machine code cached
for an order the package does not have). ``named`` runs the package's order the same way.
"""

import importlib.util
import sys
import types

import numpy as np

#: The layouts of fixed size whose parts are rotated by one (the first last): every part moves
#: (a reversal would leave the middle one of an odd count where it was).
ROTATED = ("PLANT_SETTINGS", "ADAPTIVE_SETTINGS", "CAPSTAN_SETTINGS", "CABLE_FORCES", "DAMPING_SETTINGS",
            "CAPSTAN_COLUMNS")
#: theta's parts in another order: theta_x first (its 10 rows in eq. 23's order, as one vector
#: the kernels read), the viscous friction before the dry; mu stays last (it is optional, so
#: its row 2m + 10 is the same in every order: a literal row of it is not caught here).
THETA_ORDER = ("mass", "first_moment", "inertia", "viscous_friction", "dry_friction", "capstan_friction")
#: The runs: (scenario file, controller): the rigid plant with the adaptive and composite laws,
#: the elastic plant with composite adaptation estimating the capstan, damped and stretch-aware.
RIGID, ELASTIC = "scenarios/cogiro_pick_and_place.yaml", "scenarios/cogiro_realistic.yaml"
RUNS = ((RIGID, "adaptive"), (RIGID, "composite"), (ELASTIC, "composite+damping"), (ELASTIC, "composite+elastic"))
DURATION = 0.02


def _permuted(name, value):
    """``value`` assigned to ``name`` in `layouts`, in this file's order where it is one above."""
    if name in ROTATED:
        return value.reordered(value.names[1:] + value.names[:1])
    if name == "THETA_PARTS":
        parts = {part[0]: part for part in value}
        return tuple(parts[part] for part in THETA_ORDER)
    if name == "composite_settings":   # its scalars rotated; I_m (m rows) stays last
        def composite_settings(num_cables, built=value):
            layout = built(num_cables)
            return layout.reordered(layout.names[1:-1] + layout.names[:1] + layout.names[-1:])
        return composite_settings
    return value


class _PermutingNamespace(dict):
    """The module body's namespace: each assignment is permuted (`_permuted`) and also written
    to the module's globals, which its functions and generator expressions read."""

    def __init__(self, module_globals):
        super().__init__()
        self.module_globals = module_globals

    def __setitem__(self, name, value):
        value = _permuted(name, value)
        self.module_globals[name] = value
        super().__setitem__(name, value)


def install_permuted_layouts():
    """`cdpr_drake.layouts` executed with the orders above, in sys.modules before any kernel."""
    import cdpr_drake
    spec = importlib.util.find_spec("cdpr_drake.layouts")
    module = types.ModuleType(spec.name)
    module.__file__, module.__package__ = spec.origin, "cdpr_drake"
    with open(spec.origin) as f:
        code = compile(f.read(), spec.origin, "exec")
    sys.modules[spec.name] = module
    exec(code, module.__dict__, _PermutingNamespace(module.__dict__))
    cdpr_drake.layouts = module


def named_estimates(values, layout):
    """The logged estimates (N, size) of ``layout`` in the package's order, by part name."""
    order = ("dry_friction", "viscous_friction", "mass", "first_moment", "inertia", "capstan_friction")
    return np.column_stack([values[:, layout.rows[name]] for name in order if name in layout.rows])


def run(out):
    from cdpr_drake import layouts
    from cdpr_drake.config import load_scenario
    from cdpr_drake.experiment.simulation import simulate
    arrays = {f"order:{name}": np.array(getattr(layouts, name).names) for name in ROTATED}
    arrays["order:theta"] = np.array(layouts.theta_layout(8, capstan=True).names)
    arrays["order:composite_settings"] = np.array(layouts.composite_settings(8).names)
    for path, controller in RUNS:
        scenario = load_scenario(path, overrides=[f"{{duration: {DURATION}}}"], validate=False)
        result = simulate(scenario, controller=controller)
        assert result.status == "complete", (path, controller, result.reason)
        for signal, (times, values) in result.logs.items():
            if signal == "parameter_estimates":   # 2m + 10 estimates, 2m + 11 with mu
                m, capstan = divmod(values.shape[1] - 10, 2)
                values = named_estimates(values, layouts.theta_layout(m, capstan=bool(capstan)))
            arrays[f"{path}:{controller}:{signal}"] = values
            arrays[f"{path}:{controller}:{signal}:t"] = times
    np.savez(out, **arrays)


if __name__ == "__main__":
    order, out = sys.argv[1:]
    if order == "permuted":
        install_permuted_layouts()
    with np.errstate(over="ignore"):   # the sensors' noise hash wraps its uint64 on purpose
        run(out)
