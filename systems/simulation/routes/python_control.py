"""python-control's own `input_output_response`: the route of last resort.

It takes any loop python-control simulates, with any `solve_ivp` method,
and is the one used where the numpy path does not apply (with a warning)
or where it is asked for (``path='python-control'``).  The guard runs as a
`solve_ivp` event.  A set-point given as steps is simulated piece by
piece, one call between two jumps with the level held; a loop with
sampled blocks (`blocks.sampled`) is not python-control's to run: it
stops at no sample (the route does not apply, saying so).
"""

import control as ct
import numpy as np

import blocks
from systems.errors import RouteNotApplicableError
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
        sampled = [b.name for b in blocks.leaf_blocks(loop.syslist)
                   if blocks.is_sampled(b)] if isinstance(
                       loop, ct.InterconnectedSystem) else []
        if sampled:
            raise RouteNotApplicableError(
                f"python-control cannot stop at the samples of "
                f"{', '.join(map(repr, sampled))} (its "
                "input_output_response integrates continuous time): "
                "simulate the loop on the numpy or the compiled path")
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
            if run.steps is None:
                return ct.input_output_response(
                    run.loop, run.timepts, run.v, run.x0, params=params,
                    t_eval=run.timepts, solve_ivp_method=method,
                    solve_ivp_kwargs=kwargs)
            return _by_pieces(run, params, method, kwargs, guard)
        except RuntimeError as error:
            if type(error) is not RuntimeError:  # the guard's, or a block's
                raise
            t, x = guard.last or (run.timepts[0], run.x0)
            raise control_failure(run.loop, error, t, x, np.interp(
                t, run.timepts, run.v), params) from error


def _by_pieces(run, params, method, kwargs, guard):
    """``input_output_response`` between the jumps of the set-point's
    steps, its level held over each piece; one response, its values at a
    jump's instant just after it."""
    t0, tf = run.timepts[0], run.timepts[-1]
    jumps = run.steps.jumps(t0, tf).tolist()
    bounds = [t0, *jumps] + ([tf] if not jumps or jumps[-1] < tf else [])
    x, pieces = run.x0, []
    for ta, tb in zip(bounds[:-1], bounds[1:], strict=True):
        inside = run.timepts[(run.timepts > ta) & (run.timepts < tb)]
        points = np.concatenate([[ta], inside, [tb]])
        guard.started = False          # a piece's start is no step
        piece = ct.input_output_response(
            run.loop, points, float(run.steps.at(ta)), x, params=params,
            t_eval=points, solve_ivp_method=method, solve_ivp_kwargs=kwargs)
        pieces.append(piece)
        x = np.asarray(piece.x)[:, -1]
    keep = [np.isin(p.t, run.timepts) & ((p.t < p.t[-1]) | (k == len(
        pieces) - 1)) for k, p in enumerate(pieces)]
    t = np.concatenate([p.t[k] for p, k in zip(pieces, keep, strict=True)])
    first = pieces[0]

    def joined(field):
        return np.concatenate([np.asarray(getattr(p, field)).reshape(
            -1, p.t.size)[:, k] for p, k in zip(pieces, keep, strict=True)],
            axis=1)

    return ct.TimeResponseData(
        t, joined('y'), joined('x'), run.steps.at(t)[None],
        params=params, issiso=first.issiso,
        output_labels=first.output_labels, input_labels=first.input_labels,
        state_labels=first.state_labels, sysname=run.loop.name,
        title=first.title, transpose=False, return_x=False, squeeze=None,
        success=all(p.success for p in pieces),
        message='; '.join(str(p.message) for p in pieces
                          if not p.success) or None)


#: The route (registered in `systems.simulation.routes.REGISTRY`).
PYTHON_CONTROL = _PythonControl()
