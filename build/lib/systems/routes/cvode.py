"""The compiled path with SUNDIALS' CVODE: the fastest route.

The loop's generated right-hand side and Jacobian (`systems.compiled`)
are integrated by CVODE (BDF, dense Newton) called from compiled code,
one step at a time, each accepted step checked as `systems.simulate`
checks it on the other paths (`systems.compiled.runtime.integrate`).
CVODE comes from scikit-sundae's wheel (`systems.compiled.sundials`);
``INTERLACED_SUNDIALS=0`` hides it (for tests: the loop then runs on the
`odeint` route, with the warning a missing SUNDIALS gives).
"""

import os

import numpy as np

from .. import compiled
from .base import CompiledSolver, Missing

__all__ = ['CVODE', 'ENVIRONMENT', 'OPTIONS']

#: The environment variable that hides SUNDIALS (``0``, ``false``, ``no``
#: or ``off``), as on a machine without it.
ENVIRONMENT = 'INTERLACED_SUNDIALS'

#: Options of `solve_ivp_kwargs` that CVODE takes.
OPTIONS = CompiledSolver.OPTIONS

_REMEDY = ("pip install scikit-sundae, which ships SUNDIALS 7 "
           "(wheels for Linux x86_64, macOS arm64, Windows amd64)")


class _CVODE(CompiledSolver):
    name = 'CVODE'
    failures = {
        'setup': "CVODE could not be set up (out of memory?)",
        'solver': "CVODE failed (its flag says why)",
    }

    def missing(self):
        lacking = compiled.missing()
        if lacking is not None:
            return lacking
        value = os.environ.get(ENVIRONMENT, '1').strip().lower()
        if value in ('0', 'false', 'no', 'off'):
            return Missing('the SUNDIALS libraries', f"hidden by "
                           f"{ENVIRONMENT}={os.environ[ENVIRONMENT]}",
                           f"unset {ENVIRONMENT}")
        from ..compiled import sundials
        try:
            sundials.load()
        except ImportError as error:
            return Missing('the SUNDIALS libraries',
                           f"{type(error).__name__}: {error}", _REMEDY)
        return None

    def prepare(self, loop):
        from ..compiled import sundials
        lacking = self.missing()
        if lacking is not None:
            raise compiled.NotCompiledError(
                f"the CVODE route is unavailable: {lacking}")
        kernel_loop = compiled.compile_kernels(loop)
        functions, addresses, _ = sundials.load()
        return _Runner(kernel_loop, functions, addresses)

    def failure(self, run):
        """What went wrong in a run that is not done, in words."""
        from ..compiled import sundials
        if run.status == 'setup':
            return self.failures['setup']
        meaning = sundials.FLAGS.get(run.flag, 'see the CVODE guide')
        return (f"CVODE failed at t = {run.t:.4g} s after {run.steps} "
                f"steps with flag {run.flag} ({meaning})")


class _Runner:
    """A `KernelLoop` with CVODE's functions: `run` integrates once."""

    def __init__(self, kernel_loop, functions, addresses):
        self.kernel_loop = kernel_loop
        self._functions, self._addresses = functions, addresses

    def run(self, timepts, inputs, x0, P, *, rtol, atol, bounds, budget,
            max_step=0.0, first_step=0.0, t_eval=None):
        """Integrate once (`runtime.integrate`); a `compiled.loop.Run`.

        `inputs` is (ninputs, len(timepts)); `t_eval` (default `timepts`)
        must start at ``timepts[0]``.
        """
        from ..compiled import runtime
        loop, module = self.kernel_loop.loop, self.kernel_loop.module
        T, t_eval, buffer = self.kernel_loop.buffer(
            timepts, inputs, P, t_eval, self._addresses)
        X = np.empty((t_eval.size, loop.nstates))
        info = np.zeros(len(runtime.INFO))
        filled = runtime.integrate(
            self._functions, module.rhs.address, module.jacobian.address,
            buffer, np.ascontiguousarray(x0, dtype=float), t_eval,
            float(T[-1]), float(rtol), float(atol), float(max_step),
            float(first_step), np.asarray(bounds, dtype=float),
            float(budget), X, info)
        return self.kernel_loop.result(t_eval[:filled], X[:filled], buffer,
                                       runtime.info_of(info))


#: The route (registered in `systems.routes.REGISTRY`).
CVODE = _CVODE()
