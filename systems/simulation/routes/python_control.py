"""python-control's own `input_output_response`: the route of last resort.

It takes any loop python-control simulates, with any `solve_ivp` method,
and is the one used where the fast path does not apply (with a warning)
or where it is asked for (``path='python-control'``).  The guard runs as a
`solve_ivp` event.
"""

import control as ct
import numpy as np

from systems.simulation.diagnosis import control_failure
from systems.simulation.numpy_path.stepping import with_step_check
from systems.simulation.options import NUMPY_SOLVER
from systems.simulation.probe import probe_feedthrough
from systems.simulation.routes.base import AnyMethodRoute

__all__ = ['PYTHON_CONTROL']


class _PythonControl(AnyMethodRoute):
    name = 'python-control'
    path = 'python-control'
    failures = {'solver': "solve_ivp's method gave up (python-control's "
                          "message says why)",
                'algebraic loop': "the loop's signals have no consistent "
                                  "values (python-control's sweeps)"}

    default_method = NUMPY_SOLVER

    def prepare(self, loop):
        return None

    def run(self, runner, run, params, method, options):
        """python-control's response, the guard run as a solve_ivp event.

        python-control raises a plain `RuntimeError` for a solver failure
        and an algebraic loop alike: `guard.control_failure` tells them
        apart by the loop's structure.
        """
        probe_feedthrough(run.loop, run.x0, params, run.timepts[0])
        guard = run.new_guard()
        kwargs = {**options, 'events': with_step_check(
            guard, options.get('events'))}
        try:
            return ct.input_output_response(
                run.loop, run.timepts, run.v, run.x0, params=params,
                t_eval=run.timepts, solve_ivp_method=method,
                solve_ivp_kwargs=kwargs)
        except RuntimeError as error:
            if type(error) is not RuntimeError:  # the guard's, or a block's
                raise
            t, x = guard.last or (run.timepts[0], run.x0)
            raise control_failure(run.loop, error, t, x, np.interp(
                t, run.timepts, run.v), params) from error


#: The route (registered in `systems.simulation.routes.REGISTRY`).
PYTHON_CONTROL = _PythonControl()
