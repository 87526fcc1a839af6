"""The numpy path with `scipy.integrate.solve_ivp`: any method.

`systems.simulation.numpy_path` evaluates the interconnect once per block per
call, with numpy, and integrates exactly the equations python-control
integrates, by any `solve_ivp` method (LSODA unless one is asked: it switches
to BDF where the motor's 5 ms armature time constant and the 1 ms current loop
make the problem stiff), each step checked by the guard.  It needs nothing
beyond the toolbox's own dependencies, and takes every `solve_ivp` option.
"""

from systems.errors import SimulationError
from systems.simulation import numpy_path
from systems.simulation.diagnosis import solver_failure, with_causes
from systems.simulation.options import NUMPY_SOLVER
from systems.simulation.routes.base import AnyMethodRoute
from systems.simulation.schedule import schedule

__all__ = ['SOLVE_IVP']

class _SolveIVP(AnyMethodRoute):
    name = 'solve_ivp'
    path = 'numpy'
    failures = {'solver': "solve_ivp's method gave up (its message says "
                          "why)"}

    default_method = NUMPY_SOLVER

    def prepare(self, loop):
        return numpy_path.numpy_loop(loop)

    def run(self, runner, run, params, method, options):
        """The numpy path's response; a solver failure as SimulationError."""
        try:
            resp = runner.simulate(
                run.timepts, run.v, run.x0, params=params,
                t_eval=run.timepts, solve_ivp_method=method,
                solve_ivp_kwargs=options, ignore_errors=True,
                step_check=run.new_guard(), steps=run.steps,
                schedule=schedule(runner.diagram, run.timepts, run.steps,
                                  run.options.continued))
        except SimulationError as error:   # DivergenceError, algebraic loop
            with_causes(error, run.loop, 'solver')
            raise
        if not resp.success:
            raise solver_failure(run.loop, resp.message)
        return resp

    def run_batch(self, runner, run, variants, method, options,
                  batch_size=None):
        """The variants integrated together, in batches of `batch_size`
        (`systems.simulation.numpy_path.NumpyLoop.simulate_batch`); a run
        with events one variant after the other."""
        if schedule(runner.diagram, run.timepts, run.steps,
                    run.options.continued).hybrid or \
                run.steps is not None:
            return super().run_batch(runner, run, variants, method, options,
                                     batch_size)
        return runner.simulate_batch(
            run.timepts, run.v, run.x0, variants, t_eval=run.timepts,
            solve_ivp_method=method, solve_ivp_kwargs=options,
            batch_size=batch_size, return_exceptions=True,
            new_step_check=run.new_guard)


#: The route (registered in `systems.simulation.routes.REGISTRY`).
SOLVE_IVP = _SolveIVP()
