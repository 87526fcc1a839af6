"""`NumpyLoop`: python-control's ``input_output_response``, faster.

`numpy_loop` analyses a loop once (`Diagram`, Jacobian `Structure`) and
keeps the analysis for as long as the loop lives (weak references: a
repeated `systems.simulate` of the same loop does not analyse it again).
"""

import weakref
from typing import NamedTuple

import control as ct
import numpy as np

from blocks import declaration
from systems.errors import SimulationError
from systems.simulation.diagram.graph import Diagram
from systems.simulation.diagram.params import columns_of, merged, packed
from systems.simulation.numpy_path import batch
from systems.simulation.numpy_path.evaluate import scalar_rhs
from systems.simulation.numpy_path.hybrid import (
    Samples,
    SegmentInput,
    integrate_events,
)
from systems.simulation.numpy_path.inputs import (
    input_at,
    interpolate,
    loop_inputs,
    one_state,
    times,
)
from systems.simulation.numpy_path.jacobian import (
    group_options,
    jacobian_option,
    structure,
)
from systems.simulation.numpy_path.results import rebuild, response
from systems.simulation.numpy_path.scalar_calls import check_kernels
from systems.simulation.numpy_path.stepping import (
    SOLVE_IVP_ONLY,
    not_finite,
    solve,
    solver_options,
)
from systems.simulation.probe import probe_blocks

__all__ = ['NumpyLoop', 'numpy_loop']

class _Analysis(NamedTuple):
    """A loop's analysis and what it was made from (`_maps`)."""

    maps: tuple
    diagram: Diagram
    structure: object


#: Loop -> its `_Analysis`, for as long as the loop lives.
_ANALYSED = weakref.WeakKeyDictionary()


def _maps(loop):
    """What the analysis of a loop depends on: blocks, maps, feedthrough."""
    maps = [np.asarray(m) for m in (loop.connect_map, loop.input_map,
                                    loop.output_map)]
    return (tuple(map(id, loop.syslist)),
            tuple((m.shape, m.tobytes()) for m in maps),
            tuple(declaration(sys).feedthrough.tobytes()
                  for sys in loop.syslist))


def numpy_loop(loop):
    """An interconnected loop prepared for the numpy path.

    (Named ``compile_loop``/``CompiledLoop`` before: nothing here is
    compiled to machine code; that is `systems.simulation.compiled`.)

    Parameters
    ----------
    loop : InterconnectedSystem
        A continuous-time loop made by `control.interconnect` from
        `NonlinearIOSystem` (and linear) blocks.

    Returns
    -------
    NumpyLoop
        A new facade on the loop's analysis, which is made once per loop
        (and again if its blocks or maps change).

    Raises
    ------
    RouteNotApplicableError
        Where the numpy path cannot apply (not an interconnect, discrete
        time, a block with overridden internals); ``reason`` says which.
        Simulate such a loop with `control.input_output_response`.
    systems.errors.ScalarKernelError
        A `ValueError`, for a block whose kernel calls a function of
        ``math`` (which takes one number: the numpy path calls kernels on
        arrays), naming the block and the call
        (`systems.simulation.numpy_path.scalar_calls`).
    """
    try:
        analysis = _ANALYSED.get(loop)
    except TypeError:           # not weakly referenceable: not kept
        analysis = None
    maps = _maps(loop) if isinstance(loop, ct.InterconnectedSystem) \
        else None
    if analysis is None or analysis.maps != maps:
        diagram = Diagram.of(loop)
        check_kernels(loop)
        analysis = _Analysis(maps, diagram, structure(diagram))
        try:
            _ANALYSED[loop] = analysis
        except TypeError:
            pass
    return NumpyLoop(loop, analysis.diagram, analysis.structure)


def _with_events(fun, x0, options, schedule, samples, segment, step_check):
    """`hybrid.integrate_events`, the states not finite a failure (as
    `stepping.solve` has it)."""
    refused = sorted(SOLVE_IVP_ONLY & set(options.kwargs))
    if refused or options.t_eval is None:
        raise ValueError(
            f"solve_ivp options {refused or ['t_eval=None']} are not "
            "available where the run stops at events (a set-point given as "
            "steps, sampled blocks): the run is integrated piece by piece")
    result = integrate_events(fun, x0, options.t_eval, schedule, samples,
                              segment, options.method, options.kwargs,
                              step_check)
    if result.success and not np.all(np.isfinite(result.y)):
        result = result._replace(success=False,
                                 message=not_finite(result.t, result.y))
    return result


class NumpyLoop:
    """A loop prepared by `numpy_loop`: fast `simulate`, `simulate_batch`.

    Attributes
    ----------
    loop : InterconnectedSystem
        The loop prepared (its parameters are read at each simulation).
    diagram : Diagram
        Its analysis: blocks, evaluation order, cycles.
    order : list of str
        Names of the blocks in the order their outputs are evaluated.
    cycles : list of list of str
        The blocks of each cycle, evaluated by fixed-point sweeps.
    feedthrough : dict
        Block name to whether it has direct feedthrough (declared).
    pattern, bands
        The Jacobian's structure (`jacobian.Structure`).
    output_modes : dict
        After a simulation: block name to how its output function was
        evaluated to rebuild the outputs, 'vector' (one call over all
        time points) or 'column' (one call per time point).
    batch_log : list of dict
        After `simulate_batch`: the batches run (``variants``,
        ``outcome`` 'done' or 'failed', right-hand-side ``calls``).
    """

    def __init__(self, loop, diagram, shape):
        self.loop, self.diagram = loop, diagram
        self.order, self.cycles = diagram.order, diagram.cycles
        self.feedthrough = {b.name: b.feedthrough for b in diagram.blocks}
        self.pattern, self.bands = shape.pattern, shape.bands
        self._structure = shape
        self.nstates, self.ninputs = diagram.nstates, diagram.ninputs
        self.noutputs = diagram.noutputs
        self.output_modes, self.batch_log = {}, []

    def __repr__(self):
        cycles = '; '.join(', '.join(c) for c in self.cycles) or 'none'
        through = [n for n, f in self.feedthrough.items() if f]
        return (f"<NumpyLoop '{self.loop.name}': outputs in the order "
                f"{', '.join(self.order)}; feedthrough: "
                f"{', '.join(through) or 'none'}; cycles: {cycles}>")

    def block_params(self, params=None):
        """Each block's parameter dict, as python-control builds it.

        ``{**block.params, **loop.params, **params}`` for every block
        (`InterconnectedSystem._update_params`).
        """
        return merged(self.loop, params)

    def rhs(self, timepts, inputs, params=None):
        """The loop's right-hand side ``f(t, x)`` for `solve_ivp`.

        Parameters
        ----------
        timepts, inputs : array_like
            Time points and inputs (interpolated linearly, as by
            python-control).
        params : dict, optional
            Parameter overrides, as for `control.input_output_response`.

        Returns
        -------
        callable
            ``f(t, x) -> ndarray`` (a new array each call).
        """
        T = times(timepts)
        U = loop_inputs(inputs, self.loop.input_labels, T)
        return scalar_rhs(self.diagram, input_at(T, U),
                          packed(self.diagram, self.block_params(params)))

    def simulate(self, timepts, inputs=0., initial_state=0., params=None, *,
                 t_eval='T', solve_ivp_method='RK45', solve_ivp_kwargs=None,
                 ignore_errors=False, vectorized_jacobian=None,
                 step_check=None, steps=None, schedule=None):
        """Simulate the loop: `control.input_output_response`, faster.

        Same arguments and the same result as
        ``ct.input_output_response(loop, timepts, inputs, initial_state,
        params=params, t_eval=t_eval, solve_ivp_method=...,
        solve_ivp_kwargs=...)``: the same equations on the same solver,
        a `TimeResponseData` with the same labels, shapes and ``params``.

        Parameters
        ----------
        timepts : array_like
            Increasing time points; inputs are interpolated linearly
            between them.
        inputs : float or array_like
            Scalar, or of shape (ninputs, len(timepts)) ((len(timepts),)
            for one input).
        initial_state : float or array_like
            Scalar or a vector of all the loop's states.
        params : dict, optional
            Parameter overrides (python-control's flat namespace).
        t_eval : array_like or 'T', optional
            Times of the response (default `timepts`).
        solve_ivp_method : str, optional
            Method of `scipy.integrate.solve_ivp` (python-control's
            default, RK45, unless given).
        solve_ivp_kwargs : dict, optional
            Other options of `solve_ivp` (``rtol``, ``atol``, ...).
        ignore_errors : bool, optional
            Return an unsuccessful response instead of raising when the
            solver fails.
        vectorized_jacobian : bool, optional
            Give LSODA, BDF or Radau a finite-difference Jacobian computed
            in one broadcasting evaluation of the loop (n + 1 columns)
            instead of the solver's n calls.  By default where every block
            the right-hand side evaluates broadcasts.  False keeps the
            solver's own differences: then every call of the solver is
            python-control's, and the result equals its to rounding.
        step_check : callable, optional
            ``step_check(t, x)``, called with the loop's state at the start
            and after every accepted step (as solve_ivp calls an event,
            but without its bookkeeping); it stops the run by raising.
            `systems.simulate` passes its divergence guard here.
        steps : Steps, optional
            The input given as steps (its one input): `inputs` are then
            its samples, for the response; the integration takes its
            levels, piece by piece.
        schedule : systems.simulation.schedule.Schedule, optional
            The run's events (jumps of `steps`, sampled blocks): the
            integration stops at each (`hybrid`).  Without events (and
            without `steps`), as python-control integrates.

        Returns
        -------
        TimeResponseData

        Raises
        ------
        systems.errors.FeedthroughError
            For a block whose outputs read inputs it declares it does not
            (`probe.probe_feedthrough`, at the initial state).
        systems.errors.AlgebraicLoopError
            Where the signals of a cycle do not settle (python-control's
            "algebraic loop detected"); names the blocks.
        systems.errors.SimulationError
            If the solver fails (its message) and `ignore_errors` is
            False.
        """
        T = times(timepts)
        U = loop_inputs(inputs, self.loop.input_labels, T)
        x0 = one_state(initial_state, self.nstates)
        options = solver_options(solve_ivp_method, solve_ivp_kwargs, T,
                                 t_eval)
        dicts = self.block_params(params)
        probe_blocks(self.loop, x0, dicts, T[0])
        events = schedule is not None and (schedule.hybrid
                                           or steps is not None)
        at = input_at(T, U)
        if events:
            at = SegmentInput(at, steps)
            at.start(T[0])
        jac = jacobian_option(
            self.diagram, options.method, options.kwargs, T[0], x0[None],
            columns_of(self.diagram, [dicts]), vectorized_jacobian, at)
        kwargs = group_options(self._structure, options.method,
                               options.kwargs, 1, jac) if jac else \
            options.kwargs
        params_ = packed(self.diagram, dicts)
        fun = scalar_rhs(self.diagram, at, params_)
        if events:
            result = _with_events(
                fun, x0, options._replace(kwargs=kwargs), schedule,
                Samples(self.diagram, schedule, at, params_, dicts), at,
                step_check)
        else:
            result = solve(fun, T[0], T[-1], x0,
                           options._replace(kwargs=kwargs), step_check)
        message = None
        if not result.success:
            message = "solve_ivp failed: " + str(result.message)
            if not ignore_errors:
                raise SimulationError(message)
        u = interpolate(T, U, result.t) if steps is None else \
            steps.at(result.t)[None]
        (y,), self.output_modes = rebuild(self.diagram, result.t,
                                          [result.y], u, [dicts])
        return response(self.loop, result.t, result.y, u, y, params,
                        result.success, message)

    def simulate_batch(self, timepts, inputs=0., initial_state=0.,
                       params_list=(), *, t_eval='T', solve_ivp_method='RK45',
                       solve_ivp_kwargs=None, batch_size=None,
                       vectorized_jacobian=None, return_exceptions=False,
                       new_step_check=None):
        """Simulate many parameter variants, integrated together in batches.

        See `batch.simulate_batch` for the parameters; the batches run
        are recorded in `batch_log`.
        """
        results, self.batch_log = batch.simulate_batch(
            self, timepts, inputs, initial_state, params_list,
            t_eval=t_eval, solve_ivp_method=solve_ivp_method,
            solve_ivp_kwargs=solve_ivp_kwargs, batch_size=batch_size,
            vectorized_jacobian=vectorized_jacobian,
            return_exceptions=return_exceptions,
            new_step_check=new_step_check)
        return results
