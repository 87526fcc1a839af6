"""Parameter variants integrated together: one system of B copies.

The variants of a batch are stored contiguously (state ``[x_0, x_1,
...]``) and evaluated over columns (`columns.ColumnEvaluator`: a kernel
block once for all variants, its differing parameters as arrays along
the variant axis; a plain block whose parameters differ, column by
column).  Each passes an error test at least as strict as alone
(`jacobian.group_options`); the step sequence is the batch's.

Batches are fixed: `batch_size` variants each, in order (`BATCH_SIZE` by
default), so the same call gives the same numbers on any machine load.
A batch that fails is split, the variants its step check names (or whose
states stopped being finite) apart from the others, until the failing
variant runs alone and gets its own error.
"""

from typing import NamedTuple

import numpy as np

from systems.errors import SimulationError
from systems.simulation.arguments import check_count
from systems.simulation.diagram.params import columns_of, packed
from systems.simulation.guard import VariantsFailedError
from systems.simulation.numpy_path.columns import ColumnEvaluator
from systems.simulation.numpy_path.evaluate import scalar_rhs
from systems.simulation.numpy_path.inputs import (
    initial_states,
    input_at,
    interpolate,
    loop_inputs,
    times,
)
from systems.simulation.numpy_path.jacobian import (
    group_options,
    jacobian_option,
)
from systems.simulation.numpy_path.results import rebuild, response
from systems.simulation.numpy_path.stepping import (
    SOLVE_IVP_ONLY,
    NonFiniteError,
    solve,
    solver_options,
)
from systems.simulation.probe import probe_blocks

__all__ = ['simulate_batch', 'BATCH_SIZE']

#: Variants integrated together by default.  On the benchmark's adaptive
#: loop (64 plant variants, benchmarks/bench_simulate.py) batches of 8, 16
#: and 64 cost 51, 31 and 14 single runs: a batched call costs about as
#: much as a dozen single calls plus a little per variant.  A batch takes
#: the steps of its hardest variant: variants that need very different
#: step sizes are better run apart (``batch_size=1``).
BATCH_SIZE = 64


class _Outcome(NamedTuple):
    """A batch's result: the solution, or its failure and suspects."""

    done: bool
    t: np.ndarray
    y: np.ndarray
    calls: int
    message: str
    suspects: list
    error: Exception


def _batch_rhs(diagram, params, at, B):
    """Right-hand side of B variants stored contiguously (B*n,)."""
    n = diagram.nstates
    evaluator = ColumnEvaluator(diagram, params, needed_only=True)

    def f(t, z):
        X = z.reshape(B, n).T.copy()
        _, dX = evaluator(t, X, np.array(at(t))[:, None])
        finite = np.isfinite(dX)
        if not finite.all():        # such variants run alone instead
            raise NonFiniteError(np.flatnonzero(~finite.all(axis=0)))
        return dX.T.ravel()

    return f


def _run(prepared, group, T, at, X0, dicts, options, vectorized_jacobian,
         new_step_check):
    """Integrate the variants `group` together: an `_Outcome`."""
    diagram, B, n = prepared.diagram, len(group), prepared.nstates
    params = columns_of(diagram, [dicts[v] for v in group])
    fun = scalar_rhs(diagram, at, packed(diagram, dicts[group[0]])) \
        if B == 1 else _batch_rhs(diagram, params, at, B)
    jac = jacobian_option(diagram, options.method, options.kwargs, T[0], X0,
                          params, vectorized_jacobian, at)
    kwargs = group_options(prepared._structure, options.method,
                           options.kwargs, B, jac)
    calls = [0]

    def counted(t, z):
        calls[0] += 1
        return fun(t, z)

    check = None
    if new_step_check is not None:
        inner = new_step_check()

        def check(t, z):
            inner(t, z.reshape(B, n))

    try:
        result = solve(counted, T[0], T[-1], X0.ravel(),
                       options._replace(kwargs=kwargs), check)
    except VariantsFailedError as error:
        return _Outcome(False, None, None, calls[0], str(error),
                        [group[k] for k in error.columns], error)
    except Exception as error:       # a block raised: which variant?
        return _Outcome(False, None, None, calls[0],
                        f"{type(error).__name__}: {error}", [], error)
    if not result.success:
        message = "solve_ivp failed: " + str(result.message)
        bad = ~np.all(np.isfinite(result.y.reshape(B, n, -1)), axis=(1, 2))
        return _Outcome(False, None, None, calls[0], message,
                        [group[k] for k in np.flatnonzero(bad)],
                        SimulationError(message))
    return _Outcome(True, result.t, result.y, calls[0], None, [], None)


def _split(group, suspects):
    """The batches a failed batch is rerun as: its suspects alone and the
    others together, or, without suspects, its two halves."""
    if suspects:
        others = [v for v in group if v not in suspects]
        return [[v] for v in suspects] + ([others] if others else [])
    half = len(group) // 2
    return [group[:half], group[half:]]


def simulate_batch(prepared, timepts, inputs=0., initial_state=0.,
                   params_list=(), *, t_eval='T', solve_ivp_method='RK45',
                   solve_ivp_kwargs=None, batch_size=None,
                   vectorized_jacobian=None, return_exceptions=False,
                   new_step_check=None):
    """Simulate many parameter variants of a `NumpyLoop`, in batches.

    Each response is the one `NumpyLoop.simulate` gives for that
    variant, to the solver's tolerance.

    Parameters
    ----------
    prepared : NumpyLoop
    timepts, inputs, initial_state : array_like
        As for `simulate`, shared by all variants; `initial_state` may
        also be of shape (len(params_list), nstates).
    params_list : sequence of dict
        Parameter overrides of each variant.
    t_eval, solve_ivp_method, solve_ivp_kwargs
        As for `simulate` (without solve_ivp's driver options,
        `SOLVE_IVP_ONLY`).
    batch_size : int, optional
        Variants per integration (`BATCH_SIZE` by default), in order.
    vectorized_jacobian : bool, optional
        As for `simulate`; otherwise LSODA gets the band widths of one
        variant's Jacobian, BDF and Radau a block-diagonal sparsity.
    return_exceptions : bool, optional
        Put a failed variant's exception in its place in the result
        instead of raising it.  A failure never stops other variants.
    new_step_check : callable, optional
        Called with no arguments before each integration, it returns a
        fresh ``check(t, X)``, called after every step with the states of
        the B variants integrated together, ``X`` of shape (B, nstates).
        A `VariantsFailedError` names the variants at fault (they then
        run alone), anything else fails the batch (it is then split); in
        a run alone, what it raises is that variant's error.

    Returns
    -------
    results : list of TimeResponseData (or exceptions)
        One per variant, in order; ``params`` is that variant's dict.
    log : list of dict
        The batches run: ``variants``, ``outcome`` ('done' or 'failed'),
        right-hand-side ``calls`` and, for a failure, its ``message``.
    """
    T = times(timepts)
    U = loop_inputs(inputs, prepared.loop.input_labels, T)
    variants = [dict(p or {}) for p in params_list]
    N = len(variants)
    X0 = initial_states(initial_state, prepared.nstates, N)
    options = solver_options(solve_ivp_method, solve_ivp_kwargs, T, t_eval)
    refused = sorted(SOLVE_IVP_ONLY & set(options.kwargs))
    if refused:
        raise ValueError(f"solve_ivp options {refused} are not available "
                         "in a batch: use simulate")
    size = check_count('batch_size', batch_size) or BATCH_SIZE
    dicts = [prepared.block_params(v) for v in variants]
    for v in range(N):
        probe_blocks(prepared.loop, X0[v], dicts[v], T[0])
    at = input_at(T, U)
    queue = [list(range(N))[k:k + size] for k in range(0, N, size)]
    results, log = [None] * N, []
    while queue:
        group = queue.pop(0)
        outcome = _run(prepared, group, T, at, X0[group], dicts, options,
                       vectorized_jacobian, new_step_check)
        entry = {'variants': list(group),
                 'outcome': 'done' if outcome.done else 'failed',
                 'calls': outcome.calls}
        log.append(entry)
        if outcome.done:
            n = prepared.nstates
            Y = [outcome.y[k * n:(k + 1) * n] for k in range(len(group))]
            u = interpolate(T, U, outcome.t)
            ys, _ = rebuild(prepared.diagram, outcome.t, Y, u,
                            [dicts[v] for v in group])
            for k, v in enumerate(group):
                results[v] = response(prepared.loop, outcome.t,
                                      Y[k].copy(), u, ys[k], variants[v],
                                      True, None)
            continue
        entry['message'] = outcome.message
        if len(group) > 1:
            queue[:0] = _split(group, outcome.suspects)
        elif return_exceptions:
            results[group[0]] = outcome.error
        else:
            raise outcome.error
    return results, log
