"""The compiled path with SUNDIALS' CVODE: the fastest route.

The loop's generated right-hand side and Jacobian
(`systems.simulation.compiled`) are integrated by CVODE (BDF, dense Newton)
called from compiled code, one step at a time, each accepted step checked as
`systems.simulate` checks it on the other paths
(`systems.simulation.compiled.runtime.integrate`). CVODE comes from
scikit-sundae's wheel (`systems.simulation.compiled.sundials`);
``INTERLACED_SUNDIALS=0`` hides it (for tests: the loop then runs on the
`odeint` route, with the warning a missing SUNDIALS gives).
"""

import numpy as np

from systems.errors import RouteNotApplicableError
from systems.simulation import compiled
from systems.simulation.routes.availability import (
    compiled_missing,
    sundials_missing,
)
from systems.simulation.routes.base import CompiledRoute, CompiledRunner

__all__ = ['CVODE', 'ENVIRONMENT', 'OPTIONS']

#: The environment variable that hides SUNDIALS (``0``, ``false``, ``no``
#: or ``off``), as on a machine without it
#: (`systems.simulation.compiled.SUNDIALS_ENVIRONMENT`).
ENVIRONMENT = compiled.SUNDIALS_ENVIRONMENT

#: Options of `solve_ivp_kwargs` that CVODE takes.
OPTIONS = CompiledRoute.OPTIONS

class _CVODE(CompiledRoute):
    name = 'CVODE'
    reports_steps = True
    failures = {
        'setup': "CVODE could not be set up (out of memory?)",
        'solver': "CVODE failed (its flag says why)",
    }

    def missing(self):
        return compiled_missing() or sundials_missing()

    def prepare(self, loop):
        from systems.simulation.compiled import sundials
        lacking = self.missing()
        if lacking is not None:
            raise RouteNotApplicableError(
                f"the CVODE route is unavailable: {lacking}")
        kernel_loop = compiled.compile_kernels(loop)
        functions, addresses, _ = sundials.load()
        return _Runner(kernel_loop, functions, addresses)

    def failure(self, run):
        """What went wrong in a run that is not done, in words."""
        from systems.simulation.compiled import sundials
        if run.status == 'setup':
            return self.failures['setup']
        meaning = sundials.FLAGS.get(run.flag, 'see the CVODE guide')
        return (f"CVODE failed at t = {run.t:.4g} s after {run.steps} "
                f"steps with flag {run.flag} ({meaning})")


class _Runner(CompiledRunner):
    """A `KernelLoop` with CVODE's functions: `run` integrates once."""

    def __init__(self, kernel_loop, functions, addresses):
        super().__init__(kernel_loop)
        self._functions, self._addresses = functions, addresses

    def run(self, timepts, inputs, x0, P, *, rtol, atol, bounds, budget,
            max_step=0.0, first_step=0.0, t_eval=None, steps=None,
            schedule=None, solver_steps=False):
        """Integrate once (`runtime.integrate`); a `compiled.loop.Run`.

        `inputs` is (ninputs, len(timepts)); `t_eval` (default `timepts`)
        must start at ``timepts[0]``; `steps` and `schedule` as
        `base.CompiledRunner.run` takes them; with `solver_steps` the run
        reports its states at every step CVODE accepted (and just before
        and after each event) besides `t_eval` (`KernelLoop.result`).
        """
        from systems.simulation.compiled import runtime
        kernel_loop = self.kernel_loop
        loop, module = kernel_loop.loop, kernel_loop.module
        T, t_eval, buffer = kernel_loop.buffer(
            timepts, inputs, P, t_eval, self._addresses, steps)
        events, due, start = self.events(schedule)
        X = np.empty((t_eval.size, loop.nstates))
        info = np.zeros(len(runtime.INFO))
        R = np.empty((4 * t_eval.size if solver_steps else 0,
                      loop.nstates + 2))
        filled, R, recorded = runtime.integrate(
            self._functions, module.rhs.address, module.jacobian.address,
            buffer, np.ascontiguousarray(x0, dtype=float), t_eval,
            float(T[-1]), float(rtol), float(atol), float(max_step),
            float(first_step), np.asarray(bounds, dtype=float),
            float(budget), X, info, events, due, start,
            kernel_loop.discrete, R)
        return self.kernel_loop.result(t_eval[:filled], X[:filled], buffer,
                                       runtime.info_of(info),
                                       steps=R[:recorded] if solver_steps
                                       else None)


#: The route (registered in `systems.simulation.routes.REGISTRY`).
CVODE = _CVODE()
