"""A loop on the compiled path: its generated module and its runs.

`kernel_loop(loop)` generates the loop's module (`codegen`), writes it
to the cache folder under a name that hashes its text, every kernel's
identity (`blocks.identity`) and the toolbox's compiled sources, imports
it (numba compiles it on the first import and loads it from its cache
afterwards, in any process) and keeps it per loop object
and per structure: new parameter values, set-points, time grids or
initial states never recompile.
"""

import ctypes
import weakref
from typing import NamedTuple

import control as ct
import numpy as np

import blocks
from blocks import identity
from systems.loops.signals import SLOPES_ATTRIBUTE, LeftLimits, Slopes
from systems.simulation.compiled import codegen, runtime
from systems.simulation.compiled.cache import cache_folder, module_for

__all__ = ['KernelLoop', 'kernel_loop', 'cache_folder', 'Run', 'Left',
           'merged']

_by_loop = weakref.WeakKeyDictionary()
_by_digest = {}


class Run(NamedTuple):
    """What one compiled run gives back, by name.

    Attributes
    ----------
    times : ndarray (m,)
        The times reached (all of `t_eval` unless the run stopped).
    states : ndarray (n, m)
    outputs : ndarray (noutputs, m)
    status : str
        A key of `runtime.STATUS`, or ``'solver'`` for a solver failure.
    flag : int
        The solver's flag for a solver failure, else 0.
    t : float
        Time of a failure.
    state : int
        Index of the state at fault (bounds, not finite).
    value : float
        Its value there.
    steps, rhs_calls, jacobians : int
        The steps taken and the solver's counters.
    not_finite : int
        Right-hand sides (or Jacobians) that were not finite.
    message : str
        The solver's own words on a failure ('' where it has none).
    slopes : ndarray (noutputs, m) or None
        The outputs' slopes at `times`, for a run reported at its solver's
        steps (None otherwise).
    left : Left or None
        For such a run, the outputs just before each restart.
    kinks : Left or None
        For such a run, the outputs' slopes just before each time point
        where an input given as samples turns (its ramp changes slope).
    """

    times: np.ndarray
    states: np.ndarray
    outputs: np.ndarray
    status: str
    flag: int
    t: float
    state: int
    value: float
    steps: int
    rhs_calls: int
    jacobians: int
    not_finite: int
    message: str = ''
    slopes: np.ndarray = None
    left: tuple = None
    kinks: tuple = None


class Left(NamedTuple):
    """A run's states just before each of its restarts, by name: the
    instants, the outputs and their slopes there (``slopes``)."""

    times: np.ndarray
    outputs: np.ndarray
    slopes: np.ndarray


_STATUS_NAMES = {value: key for key, value in runtime.STATUS.items()}


class KernelLoop:
    """A loop whose every block has a kernel, compiled with its diagram.

    What its runs share, whatever the solver (a compiled route of
    `systems.simulation.routes`): the packed parameters, the run's
    buffer, the outputs rebuilt and the response.

    Attributes
    ----------
    loop : InterconnectedSystem
    module : module
        The generated module (``evaluate``, ``rhs``, ``jacobian``,
        ``outputs``, ``odeint_rhs``, ``odeint_jacobian``).
    """

    def __init__(self, loop, plan, module):
        self.loop, self.plan, self.module = loop, plan, module
        self._discrete = None

    def packed(self, params=None):
        """The packed parameter vector, python-control's merge applied.

        Each block gets ``{**block.params, **loop.params, **params}`` (as
        `control.input_output_response` gives it), packed by its kernel.
        """
        shared = {**self.loop.params, **(params or {})}
        P = np.empty(self.plan.nparams)
        for block, offset in zip(self.loop.syslist, self.plan.offsets,
                                 strict=True):
            own = blocks.declaration(block)
            values = own.pack({**block.params, **shared})
            P[offset:offset + len(values)] = values
        return P

    def buffer(self, timepts, inputs, P, t_eval=None, addresses=None,
               steps=None):
        """The time grid, the report times and the run's buffer.

        `addresses` are the C functions CVODE's callbacks call (zeros for
        a solver that calls the module's njit functions instead); with
        `steps` (a `systems.loops.steps.Steps`, the one input) the buffer
        holds its times and levels, read as steps, and `inputs` serve only
        the response.
        """
        T = np.ascontiguousarray(timepts, dtype=float)
        t_eval = T if t_eval is None else np.ascontiguousarray(
            t_eval, dtype=float)
        addresses = addresses or {'N_VGetArrayPointer': 0,
                                  'SUNDenseMatrix_Data': 0}
        if steps is not None:
            return T, t_eval, runtime.pack_buffer(
                addresses, P, np.ascontiguousarray(steps.times),
                np.ascontiguousarray(steps.levels)[None], mode=1)
        U = np.ascontiguousarray(inputs, dtype=float).reshape(
            self.loop.ninputs, T.size)
        return T, t_eval, runtime.pack_buffer(addresses, P, T, U)

    @property
    def discrete(self):
        """The module's ``discrete_callback`` as a ctypes function (what
        CVODE's driver calls at a sample instant)."""
        if self._discrete is None:
            signature = ctypes.CFUNCTYPE(ctypes.c_int, ctypes.c_double,
                                         ctypes.c_void_p, ctypes.c_void_p,
                                         ctypes.c_void_p)
            self._discrete = signature(self.module.discrete_callback.address)
        return self._discrete

    def result(self, times, X, buffer, info, message='', steps=None):
        """The `Run` of states `X` (m, n) at `times`, info an `Info`.

        `steps` (rows ``[t, kind, *x]`` of `runtime.integrate`, the
        solver's accepted steps) are merged in: the run's times are then
        `times` and every step's time within them that is not one of them,
        in order, with the outputs' slopes there; the rows just before a
        restart give its `Left`.
        """
        if steps is None or not times.size:
            Y = np.empty((self.loop.noutputs, times.size))
            self.module.outputs(times, X, buffer, Y)
            return self._run(times, X, Y, buffer, info, message)
        kinds = steps[:, 1]
        times, X = merged(times, X, steps[kinds == runtime.STEP])
        Y, S = self.slopes(times, X, buffer)
        before = steps[(kinds == runtime.LEFT) & (steps[:, 0] <= times[-1])]
        instants = np.nextafter(before[:, 0], -np.inf)  # the inputs before
        left = Left(before[:, 0], *self.slopes(
            instants, np.ascontiguousarray(before[:, 2:]), buffer, -1))
        k = np.flatnonzero(np.isin(times, _kinks(buffer, self.plan.nparams)))
        kinks = Left(times[k], *self.slopes(
            times[k], np.ascontiguousarray(X[k]), buffer, -1))
        return self._run(times, X, Y, buffer, info, message, S, left,
                         kinks)

    def slopes(self, times, X, buffer, direction=1):
        """The outputs and their slopes at `times`, states `X` (m, n):
        from the right (`direction` 1) or from the left (-1)."""
        Y = np.empty((self.loop.noutputs, times.size))
        S = np.empty_like(Y)
        self.module.slopes(times, X, buffer, Y, S, float(direction))
        return Y, S

    def _run(self, times, X, Y, buffer, info, message, slopes=None,
             left=None, kinks=None):
        return Run(times, X.T, Y, _STATUS_NAMES.get(info.status, 'solver'),
                   info.status if info.status < 0 else 0, info.t,
                   info.state, info.value, info.steps, info.rhs_calls,
                   info.jacobians, int(buffer[runtime.NOT_FINITE]), message,
                   slopes, left, kinks)

    def response(self, run, inputs, params, timepts=None, steps=None,
                 resolution=None):
        """The `TimeResponseData` of a run, as python-control labels it.

        `inputs` are given at `timepts` (the run's own times where None);
        a run reported at other times (its solver's steps merged in) gets
        them as the run read them: `steps` (a `Steps`) at their levels,
        else linearly interpolated; with the signals' slopes
        (`systems.loops.signals.SLOPES_ATTRIBUTE`) where the run has them,
        and the `resolution` it was asked with (``resolve_extremes``).
        """
        loop = self.loop
        given = np.asarray(inputs, dtype=float).reshape(loop.ninputs, -1)
        U = given if run.slopes is None else _inputs_on(run.times, timepts,
                                                        given, steps)
        resp = ct.TimeResponseData(
            run.times, run.outputs, run.states, U[:, :run.times.size],
            params=params, issiso=loop.issiso(),
            output_labels=loop.output_labels, input_labels=loop.input_labels,
            state_labels=loop.state_labels, sysname=loop.name,
            title="Input/output response for " + loop.name,
            transpose=False, return_x=False, squeeze=None,
            success=run.status == 'done', message=run.status)
        if run.slopes is not None:
            setattr(resp, SLOPES_ATTRIBUTE,
                    _slopes(loop, run, timepts, given, steps)._replace(
                        resolution=resolution))
        return resp


def _kinks(buffer, nparams):
    """The time points where an input interpolated linearly (the
    buffer's mode 0) changes slope: none for inputs read as steps."""
    if buffer[runtime.MODE] != 0.0:
        return np.zeros(0)
    _, T, U = runtime.parts(buffer, nparams)
    if T.size < 3:
        return np.zeros(0)
    rates = np.diff(U.reshape(-1, T.size), axis=1) / np.diff(T)
    return T[1:-1][np.any(rates[:, 1:] != rates[:, :-1], axis=0)]


def _inputs_on(times, timepts, U, steps):
    """The inputs (given at `timepts`) at `times`, as a run reads them."""
    if steps is not None:
        return np.array([steps.at(times)])
    return np.array([np.interp(times, timepts, row) for row in U])


def _input_slopes(times, timepts, U, steps, side='right'):
    """The inputs' slopes at `times`, from the right (or the left, `side`
    'left'): zero for steps, else those of the linear interpolation
    between the time points."""
    if steps is not None or timepts.size < 2:
        return np.zeros((U.shape[0], times.size))
    k = np.clip(np.searchsorted(timepts, times, side=side) - 1, 0,
                timepts.size - 2)
    return (np.diff(U, axis=1) / np.diff(timepts))[:, k]


def _slopes(loop, run, timepts, U, steps):
    """The `Slopes` of a run reported at its solver's steps, its inputs
    `U` (ninputs, len(timepts)) given at `timepts`."""
    left = run.left
    before = np.nextafter(left.times, -np.inf)

    def named(outputs, input_values):
        return {**dict(zip(loop.output_labels, outputs, strict=True)),
                **dict(zip(loop.input_labels, input_values, strict=True))}

    kinks = run.kinks
    return Slopes(
        named(run.slopes, _input_slopes(run.times, timepts, U, steps)),
        LeftLimits(left.times,
                   named(left.outputs, _inputs_on(before, timepts, U, steps)),
                   named(left.slopes,
                         _input_slopes(before, timepts, U, steps))),
        LeftLimits(kinks.times,
                   named(kinks.outputs,
                         _inputs_on(kinks.times, timepts, U, steps)),
                   named(kinks.slopes, _input_slopes(
                       kinks.times, timepts, U, steps, side='left'))))


def merged(times, X, steps):
    """`times` and states `X` with the recorded `steps` (rows ``[t,
    kind, *x]``) merged in order: a step at one of `times`, or past the
    last, is left out (the state reported there stands)."""
    t = steps[:, 0]                          # increasing, as `times`
    k = np.minimum(np.searchsorted(times, t), times.size - 1)
    keep = (t < times[-1]) & (times[k] != t)
    order = np.argsort(np.concatenate([times, t[keep]]), kind='stable')
    return (np.concatenate([times, t[keep]])[order],
            np.ascontiguousarray(
                np.concatenate([X, steps[keep, 2:]])[order]))


def kernel_loop(loop):
    """The loop's `KernelLoop`, compiled once per loop structure.

    A loop compiled before is reused while its kernels' identity
    (`blocks.identity`: the values of their closure cells and of the
    globals they read included) is the one it was compiled with; after a
    change (a module constant set anew, say) it is planned again and its
    module found by its new name, never by its text.

    Raises
    ------
    RouteNotApplicableError
        Where a block has no kernel or the diagram has a cycle.
    blocks.KernelIdentityError
        Where a kernel reads a value that cannot be hashed faithfully.
    """
    found = _by_loop.get(loop)
    if found is not None:
        compiled, known = found
        functions = [f for _, f in compiled.plan.kernels]
        if identity.kernel_identity(functions) == known:
            return compiled
    plan = codegen.plan(loop)
    module = _by_digest.get(plan.digest)
    if module is None:
        module = _by_digest[plan.digest] = module_for(plan)
    compiled = KernelLoop(loop, plan, module)
    _by_loop[loop] = compiled, identity.kernel_identity(
        [f for _, f in plan.kernels])
    return compiled
