"""From `simulate` down to a solver, one way down.

Modules and packages, from the top:

* `simulator`: `simulate` and `simulate_batch`;
* `arguments`: a run's arguments checked (`CheckedRun`);
* `options`: the solver's defaults and the checks of its options;
* `changes`: plant changes during a run (`simulate_with_change`);
* `guard`: what stops a run that goes wrong (bounds, the stall rule);
* `diagnosis`: what a failed run's error says (causes, types);
* `probe`: the check of declared feedthrough at the start of a run;
* `routes/`: the registry of routes, the choice among them, one module
  per route (CVODE, odeint, solve_ivp, python-control);
* `numpy_path/`: the loop evaluated with numpy, any `solve_ivp` method;
* `compiled/`: the loop's kernels and diagram compiled by numba (knows no
  route);
* `diagram/`: what both evaluators read of a loop (evaluation order,
  parameter merge).

Imports run one way: a module imports only modules below it in this
list (and `systems.errors`, `systems.loops`, `blocks`).
"""

from systems import lazy

__getattr__ = lazy.attributes(__name__)
