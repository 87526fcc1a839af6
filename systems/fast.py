"""Fast simulation of interconnected loops: one pass per right-hand side.

python-control evaluates an `InterconnectedSystem` by sweeping every
block's output function until the internal signals stop changing (four
sweeps on the adaptive loop), on every right-hand-side call, and rebuilds
the outputs afterwards with one such evaluation per time point.
`compile_loop` reads the same interconnect (its blocks, connection, input
and output maps: the interconnect stays the one description of the
diagram) and derives, once, an order in which one evaluation of each block
per call suffices.  `CompiledLoop.simulate` then integrates with
`scipy.integrate.solve_ivp` exactly the equations python-control
integrates, and `CompiledLoop.simulate_batch` integrates many parameter
variants together as one system.

Evaluation order
----------------
A block's outputs can depend on its inputs only if it has direct
feedthrough.  python-control does not record which blocks have; the rule
here is conservative and proves, never guesses:

* a block without an output function (outputs = states) has none;
* a linear block (`StateSpace`) has feedthrough where its ``D`` is nonzero;
* a block whose output function never reads its ``u`` argument (checked in
  its bytecode: the name is not loaded, not captured by an inner function,
  and there is no ``locals()``/``vars()``/``eval``) has none;
* every other block is taken to have feedthrough.

Blocks without feedthrough are evaluated first (from their states), then
the others in a topological order of the connections (ties in the order of
the interconnect's block list).  If the connections form a cycle through
blocks that may have feedthrough, the loop is `NotCompilableError` and callers
fall back to `control.input_output_response`.  Within a right-hand side
only the outputs some block reads are computed; all outputs are rebuilt
after the integration.

Parameters follow python-control exactly: each block sees its own
``params``, updated with the interconnect's ``params``, updated with the
simulation's.

Vectorized evaluation
---------------------
To rebuild outputs, and to integrate variants together, block functions
are called with arrays of shape ``(n, K)`` (a time or variant axis last)
and, where they broadcast, once per block; each result is checked against
per-column calls at a few columns, and a block that does not broadcast
(or gives a different answer) is evaluated column by column instead.
Once every block is found to broadcast, a batch's right-hand side takes
the same direct path as a single run's, over all columns at once.
Shared float parameters reach a broadcasting call as 0-d arrays (numpy
multiplies an array by one in half the time it takes with a Python
float).

Batches
-------
Variants are stored contiguously (state vector ``[x_0, x_1, ...]``), so
the batch's Jacobian is block diagonal: LSODA gets the band widths of one
variant's Jacobian (at most ``n - 1``; its finite-difference Jacobian then
costs one right-hand-side call per band diagonal for any number of
variants), BDF and Radau a block-diagonal ``jac_sparsity``.  Both come from
`CompiledLoop.pattern`, the states each derivative can depend on, derived
from the diagram.  LSODA's error test uses the weighted
max norm, so every variant passes the test it would pass alone; the other
solvers use an RMS norm over the whole batch, so their tolerances are
divided by ``sqrt(B)``.  See `CompiledLoop.simulate_batch` for how the
batch size is chosen: a batch found to cost more than running its
variants apart is stopped early, and its variants go on from its last
step (what it integrated passed each variant's error test).
"""

import bisect
import dis
import math
import time

import control as ct
import numpy as np
import scipy.integrate
import scipy.sparse

from blocks import declaration
from blocks.protocol import entries

__all__ = ['NotCompilableError', 'VariantsFailedError', 'CompiledLoop',
           'compile_loop', 'with_step_check', 'OUTPUT_AND_UPDATE',
           'SOLVE_IVP_ONLY']

#: Name of an optional block attribute: a function ``(t, x, u, params) ->
#: (outputs, state derivative)`` equal to the block's outfcn and updfcn
#: together.  A right-hand side then calls it once where it would call
#: both (the adaptive law's terms cost most of a call).
OUTPUT_AND_UPDATE = 'output_and_update'

#: Methods of `solve_ivp` whose error test is an RMS norm over all states.
_RMS_METHODS = ('RK23', 'RK45', 'DOP853', 'Radau', 'BDF')

#: Options of `solve_ivp` that its driver handles, not the solver classes:
#: given one, `CompiledLoop.simulate` calls `solve_ivp` itself.
SOLVE_IVP_ONLY = {'events', 'dense_output', 'args', 'vectorized'}

#: Columns (variants x time points) per vectorized pass rebuilding outputs.
_REBUILD_COLUMNS = 20000

#: Names in an output function that could read ``u`` without naming it.
_INTROSPECTION = {'locals', 'vars', 'eval', 'exec'}


class VariantsFailedError(Exception):
    """Raised in a batch: the variants at `columns` (positions in it) failed.

    A batch step check raises it to name the variants at fault; those
    then run alone, where their own error is raised.
    """

    def __init__(self, columns, message=None):
        super().__init__(message or f"variants {columns} failed")
        self.columns = list(columns)


class _NonFiniteError(VariantsFailedError):
    """Variants (columns) of a batch whose derivatives are not finite."""

    def __init__(self, columns):
        super().__init__(columns, "non-finite derivatives")


class NotCompilableError(Exception):
    """The fast path does not apply to a loop; `reason` says why."""

    def __init__(self, reason):
        super().__init__(reason)
        self.reason = reason


def _reads_input(outfcn):
    """Whether an output function may read its ``u`` argument.

    True unless the function's bytecode proves that it does not (see the
    module docstring); any callable that cannot be inspected may.
    """
    code = getattr(outfcn, '__code__', None)
    if code is None or code.co_argcount < 3 or \
            code.co_flags & (0x04 | 0x08):      # *args, **kwargs
        return True
    name = code.co_varnames[2]
    if name in code.co_cellvars or _INTROSPECTION & set(code.co_names):
        return True
    for instruction in dis.get_instructions(code):
        value = instruction.argval
        if value == name or (isinstance(value, tuple) and name in value):
            return True
    return False


def _fused(sys):
    """``(t, x, u, params) -> (outputs, derivatives)`` from a fused kernel."""
    own = declaration(sys)
    kernel = own.kernel
    if kernel is None or kernel.output_and_update is None:
        return None
    both, pack = kernel.output_and_update, own.pack

    def fused(t, x, u, params):
        return both(t, *entries(x), *entries(u), *pack(params))

    return fused


class _Block:
    """One block of the loop: its slices, functions and wiring."""

    def __init__(self, index, sys, xa, ua, ya):
        self.index, self.sys, self.name = index, sys, sys.name
        self.nx, self.nu, self.ny = sys.nstates, sys.ninputs, sys.noutputs
        self.xs = slice(xa, xa + self.nx)
        self.us = slice(ua, ua + self.nu)
        self.ys = slice(ya, ya + self.ny)
        self.linear = isinstance(sys, ct.StateSpace) and not isinstance(
            sys, ct.InterconnectedSystem)
        if self.linear:
            A, B, C, D = (np.asarray(m, dtype=float)
                          for m in (sys.A, sys.B, sys.C, sys.D))
            self.upd = (lambda t, x, u, p: A @ x + B @ u) if self.nx else None
            self.out = lambda t, x, u, p: C @ x + D @ u
            self.feedthrough = bool(np.any(D != 0))
        else:
            self.upd = sys.updfcn if self.nx else None
            # python-control: no output function means outputs = states.
            self.out = sys.outfcn
            self.feedthrough = declaration(sys).has_feedthrough
        # Outputs and state derivative from one call, for a block whose
        # kernel computes both together (it has feedthrough, so it is
        # called once its inputs are final); python-control never calls it.
        self.both = _fused(sys) if not self.linear and self.nx else None
        self.source = None      # (rows, None) or (None, matrix), by `_source`


def _check_block(sys):
    if not isinstance(sys, ct.NonlinearIOSystem):
        raise NotCompilableError(
            f"block '{sys.name}' is a {type(sys).__name__}, not a "
            "python-control NonlinearIOSystem")
    if not sys.isctime(strict=False) or sys.isdtime(strict=True):
        raise NotCompilableError(f"block '{sys.name}' is discrete time")
    if isinstance(sys, ct.InterconnectedSystem | ct.StateSpace):
        return      # their updfcn/outfcn do what their _rhs/_out do
    for method in ('_rhs', '_out'):
        if getattr(type(sys), method) is not getattr(ct.NonlinearIOSystem,
                                                     method):
            raise NotCompilableError(
                f"block '{sys.name}' ({type(sys).__name__}) overrides "
                f"{method}: its equations are not its updfcn/outfcn")


def _gather(source, sig):
    """``rows @ sig`` for a source made by `_source`."""
    rows, matrix = source
    return sig[rows] if matrix is None else matrix @ sig


def _source(rows, zero):
    """How to compute ``rows @ sig``: a gather where rows pick one entry.

    Returns ``(indices, None)`` for a gather, ``(None, rows)`` otherwise.
    """
    nonzero = rows != 0
    if np.all(nonzero.sum(axis=1) <= 1) and np.all(rows[nonzero] == 1):
        return (np.where(nonzero.any(axis=1), nonzero.argmax(axis=1), zero),
                None)
    return (None, rows)


def _sources(loop, blocks):
    """Gather indices (or matrices) giving each block's inputs from `sig`.

    ``sig = [block outputs, loop inputs, 0]``; the final zero feeds
    unconnected inputs, as python-control's zero-filled signal list does.
    """
    wiring = np.hstack([loop.connect_map, loop.input_map,
                        np.zeros((loop.connect_map.shape[0], 1))])
    zero = wiring.shape[1] - 1
    for block in blocks:
        block.source = _source(wiring[block.us], zero)


def _order(blocks, connect_map):
    """Evaluation order of the outputs; NotCompilableError on a cycle."""
    owner = np.empty(connect_map.shape[1], dtype=int)
    for block in blocks:
        owner[block.ys] = block.index
    feeds = {}      # block -> blocks whose outputs it reads
    for block in blocks:
        columns = np.flatnonzero(np.any(connect_map[block.us] != 0, axis=0))
        feeds[block.index] = sorted(set(owner[columns].tolist()))
    through = [b.index for b in blocks if b.feedthrough]
    waiting = {i: {j for j in feeds[i] if blocks[j].feedthrough}
               for i in through}
    ordered = [b.index for b in blocks if not b.feedthrough]
    while waiting:
        ready = sorted(i for i, deps in waiting.items() if not deps)
        if not ready:
            names = ', '.join(f"'{blocks[i].name}'" for i in sorted(waiting))
            raise NotCompilableError(
                f"the connections form a cycle through blocks that may have "
                f"direct feedthrough ({names}): their output functions read "
                "their inputs, so no single evaluation order exists; "
                "python-control resolves such a loop by repeated sweeps")
        first = ready[0]
        ordered.append(first)
        del waiting[first]
        for deps in waiting.values():
            deps.discard(first)
    return ordered, feeds


def compile_loop(loop):
    """Compile an interconnected loop for fast simulation.

    Parameters
    ----------
    loop : InterconnectedSystem
        A continuous-time loop made by `control.interconnect` from
        `NonlinearIOSystem` (and linear) blocks.

    Returns
    -------
    CompiledLoop

    Raises
    ------
    NotCompilableError
        Where the fast path cannot apply (not an interconnect, discrete
        time, a block with overridden internals, or a cycle through blocks
        that may have direct feedthrough); ``reason`` says which.  Simulate
        such a loop with `control.input_output_response`.
    """
    if not isinstance(loop, ct.InterconnectedSystem):
        raise NotCompilableError(f"{type(loop).__name__} is not an "
                            "InterconnectedSystem made by ct.interconnect")
    if not loop.isctime(strict=False) or loop.isdtime(strict=True):
        raise NotCompilableError(f"loop '{loop.name}' is discrete time")
    blocks = []
    for index, sys in enumerate(loop.syslist):
        _check_block(sys)
        blocks.append(_Block(index, sys, loop.state_offset[index],
                             loop.input_offset[index],
                             loop.output_offset[index]))
    if sum(b.nx for b in blocks) != loop.nstates:
        raise NotCompilableError(
            "the blocks' states do not add up to the loop's")
    _sources(loop, blocks)
    order, feeds = _order(blocks, loop.connect_map)
    return CompiledLoop(loop, blocks, order, feeds)


def _put(out, result):
    """Store a block function's result in `out` (m, K), rows may be scalars.

    Raises ValueError for a result that is not m rows of K values (or
    scalars), rather than broadcasting it along the wrong axis.
    """
    m, K = out.shape
    try:
        array = np.asarray(result, dtype=float)
    except ValueError:          # rows of mixed shapes: one by one
        array = None
    if array is not None and array.shape == (m, K):
        out[...] = array
        return
    rows = list(result)
    if len(rows) != m:
        raise ValueError(f"{len(rows)} rows, expected {m}")
    for r, value in enumerate(rows):
        if np.ndim(value) not in (0, 1) or np.size(value) not in (1, K):
            raise ValueError(f"row of shape {np.shape(value)}, expected "
                             f"({K},)")
        out[r] = value


def _joined(both):
    """An ``output_and_update`` function giving one list of rows."""

    def joined(t, x, u, params):
        outputs, derivative = both(t, x, u, params)
        return [*outputs, *derivative]

    return joined


def _flat(result):
    return np.asarray(result, dtype=float).reshape(-1)


def _agrees(result, expected):
    """A broadcast result equals the per-column one to rounding."""
    scale = np.max(np.abs(np.nan_to_num(expected)), initial=1.0)
    return np.allclose(result, expected, rtol=1e-9, atol=1e-12 * scale,
                       equal_nan=True)


def _check_columns(K, rng):
    if K <= 8:
        return np.arange(K)
    return np.unique(np.concatenate([[0, K - 1], rng.choice(K, 6)]))


def _same(a, b):
    if a is b:
        return True
    try:
        return np.shape(a) == np.shape(b) and bool(np.array_equal(a, b))
    except (TypeError, ValueError):
        return False


class _Params:
    """One block's parameters over K columns: shared values and arrays.

    ``vector`` is the dict a broadcasting call gets (a value that differs
    between columns becomes an array of shape (K,)), or None where that is
    impossible (a non-scalar value that differs); ``column(k)`` is column
    k's own dict.  A shared float becomes a 0-d array: numpy multiplies an
    array by a 0-d array in half the time it takes with a Python float
    (which it converts on every operation), and a 0-d array is still a
    scalar to the block (``np.ndim`` 0).
    """

    def __init__(self, dicts, repeat=1):
        self.dicts, self.repeat = dicts, repeat
        first = dicts[0]
        self.vector = dict(first)
        if any(d.keys() != first.keys() for d in dicts):
            self.vector = None
            return
        for key, value in first.items():
            values = [d[key] for d in dicts]
            if all(_same(value, v) for v in values[1:]):
                if isinstance(value, float):
                    self.vector[key] = np.array(value)
                continue
            if all(np.ndim(v) == 0 for v in values):
                try:
                    array = np.array(values, dtype=float)
                except (TypeError, ValueError):
                    self.vector = None
                    return
                self.vector[key] = np.repeat(array, repeat)
            else:
                self.vector = None
                return

    def column(self, k):
        return self.dicts[k // self.repeat]


class CompiledLoop:
    """A loop compiled by `compile_loop`: fast `simulate`, `simulate_batch`.

    Attributes
    ----------
    loop : InterconnectedSystem
        The loop compiled (its parameters are read at each simulation).
    order : list of str
        Names of the blocks in the order their outputs are evaluated.
    feedthrough : dict
        Block name to whether it is treated as having direct feedthrough.
    output_modes : dict
        After a simulation: block name to how its output function was
        evaluated to rebuild the outputs, 'vector' (one broadcasting call)
        or 'column' (one call per time point).
    batch_log : list of dict
        After `simulate_batch`: the batches run, their outcome, time and
        number of right-hand-side calls.
    """

    def __init__(self, loop, blocks, order, feeds):
        self.loop, self._blocks = loop, blocks
        self._order = order
        self.order = [blocks[i].name for i in order]
        self.feedthrough = {b.name: b.feedthrough for b in blocks}
        self.nstates, self.ninputs = loop.nstates, loop.ninputs
        self.noutputs = loop.noutputs
        self._ny = loop.connect_map.shape[1]
        self._nsig = self._ny + loop.ninputs + 1
        self._uext = slice(self._ny, self._ny + loop.ninputs)
        # Outputs that a right-hand side needs: those read by a block with
        # states, and, through feedthrough blocks, what those read.
        needed, stack = set(), [b.index for b in blocks if b.nx]
        while stack:
            for j in feeds[stack.pop()]:
                if j not in needed:
                    needed.add(j)
                    if blocks[j].feedthrough:
                        stack.append(j)
        self._rhs_outputs = [i for i in order if i in needed]
        self._stateful = [b.index for b in blocks if b.nx]
        self.output_modes, self.batch_log = {}, []
        # Loop outputs from `sig`: python-control's output_map applies to
        # [block outputs, block inputs], and the inputs are W @ sig.
        ny = self._ny
        wiring = np.hstack([loop.connect_map, loop.input_map,
                            np.zeros((loop.connect_map.shape[0], 1))])
        direct = np.zeros((self.noutputs, self._nsig))
        direct[:, :ny] = loop.output_map[:, :ny]
        rows = direct + loop.output_map[:, ny:] @ wiring
        self._output_source = _source(rows, self._nsig - 1)
        self.pattern = self._dependencies()
        i, j = np.nonzero(self.pattern)
        self.bands = (int(max(0, (i - j).max(initial=0))),
                      int(max(0, (j - i).max(initial=0))))

    def _dependencies(self):
        """Which states each state's derivative may depend on (n, n) bool.

        Derived from the diagram alone, conservatively: a block's outputs
        depend on all its states (on one state each where the outputs are
        the states) and, with feedthrough, on what its inputs depend on;
        its derivatives depend on its states and its inputs.  Entries that
        are False are zero in the Jacobian at every point.
        """
        n, blocks = self.nstates, self._blocks
        signal = np.zeros((self._nsig, n), dtype=bool)  # signal -> states

        def inputs_of(block):
            rows, matrix = block.source
            if matrix is None:
                return signal[rows]
            return (matrix != 0).astype(int) @ signal.astype(int) > 0

        for i in self._order:
            b = blocks[i]
            if b.out is None:
                for k in range(b.ny):
                    signal[b.ys.start + k, b.xs.start + k] = True
                continue
            depends = np.zeros(n, dtype=bool)
            depends[b.xs] = True
            if b.feedthrough:
                depends |= inputs_of(b).any(axis=0)
            signal[b.ys] = depends
        pattern = np.zeros((n, n), dtype=bool)
        for i in self._stateful:
            b = blocks[i]
            depends = inputs_of(b).any(axis=0)
            depends[b.xs] = True
            pattern[b.xs] = depends
        return pattern

    def __repr__(self):
        lazy = [self._blocks[i].name for i in self._order
                if i not in self._rhs_outputs]
        return (f"<CompiledLoop '{self.loop.name}': outputs in the order "
                f"{', '.join(self.order)}; "
                f"feedthrough: {', '.join(n for n, f in self.feedthrough.items() if f) or 'none'}"  # noqa: E501
                f"; outputs only rebuilt: {', '.join(lazy) or 'none'}>")

    # -- parameters, inputs, initial state ---------------------------------

    def block_params(self, params=None):
        """Each block's parameter dict, as python-control builds it.

        ``{**block.params, **loop.params, **params}`` for every block
        (`InterconnectedSystem._update_params`).
        """
        shared = {**self.loop.params, **(params or {})}
        return [{**b.sys.params, **shared} for b in self._blocks]

    def _inputs(self, inputs, T):
        U = np.asarray(inputs, dtype=float)
        if U.ndim == 0:
            return np.full((self.ninputs, T.size), float(U))
        if U.ndim == 1 and self.ninputs == 1 and U.size == T.size:
            return U.reshape(1, -1)
        if U.shape == (self.ninputs, T.size):
            return U
        raise ValueError(f"inputs must be a scalar or of shape "
                         f"({self.ninputs}, {T.size}), got {U.shape}")

    def _initial(self, initial_state):
        x0 = np.asarray(initial_state, dtype=float).reshape(-1)
        if x0.size == 1:
            return np.full(self.nstates, x0[0])
        if x0.size != self.nstates:
            raise ValueError(f"initial_state must have {self.nstates} "
                             f"entries, got {x0.size}")
        return x0

    @staticmethod
    def _times(timepts):
        T = np.asarray(timepts, dtype=float)
        if T.ndim != 1 or T.size < 2 or np.any(np.diff(T) <= 0):
            raise ValueError("timepts must be a 1-D array of at least two "
                             "strictly increasing times")
        return T

    @staticmethod
    def _interpolate(T, U, t):
        """python-control's linear interpolation of the inputs, vectorized.

        The same operations as ``input_output_response``'s ``ufun``, so the
        values are the same to the last bit.
        """
        idx = np.clip(np.searchsorted(T, t, side='left'), 1, len(T) - 1)
        dt = (t - T[idx - 1]) / (T[idx] - T[idx - 1])
        return U[..., idx - 1] * (1. - dt) + U[..., idx] * dt

    @staticmethod
    def _input_at(T, U):
        """`_interpolate` at one time, without numpy's per-call overhead.

        Returns ``at(t) -> list of floats``: Python float arithmetic is the
        same IEEE arithmetic as numpy's, so the values are the same bits.
        """
        Tlist, Ucols, last = T.tolist(), U.T.tolist(), T.size - 1

        def at(t):
            k = min(max(bisect.bisect_left(Tlist, t), 1), last)
            dt = (t - Tlist[k - 1]) / (Tlist[k] - Tlist[k - 1])
            return [a * (1. - dt) + b * dt
                    for a, b in zip(Ucols[k - 1], Ucols[k], strict=True)]

        return at

    # -- the right-hand side -----------------------------------------------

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
        T = self._times(timepts)
        return self._direct_rhs(T, self._inputs(inputs, T),
                                self.block_params(params))

    def _direct_rhs(self, T, U, bparams, columns=None):
        """`rhs` with checked arrays and the blocks' parameter dicts.

        Built for as little Python work per call as possible: the outputs
        that are states are copied in one gather, and each block call is
        a precomputed tuple (slices, function, parameters, input gather).

        With `columns` K, the function takes states of shape (n, K) and
        every block is called once on all K columns (`bparams` then holds
        the broadcasting dicts, `_Params.vector`); `_batch_rhs` uses it
        where every block has been found to broadcast.
        """
        input_at = self._input_at(T, U)
        blocks = self._blocks
        uext, n = self._uext, self.nstates
        shape = () if columns is None else (columns,)
        sig = np.zeros((self._nsig, *shape))
        inputs = sig[uext].T        # a view: assigning a list broadcasts

        copied = [blocks[i] for i in self._rhs_outputs
                  if blocks[i].out is None]
        copy_to = np.array([k for b in copied
                            for k in range(b.ys.start, b.ys.stop)], dtype=int)
        copy_from = np.array([k for b in copied
                              for k in range(b.xs.start, b.xs.start + b.ny)],
                             dtype=int)
        outputs = []
        for i in self._rhs_outputs:
            b = blocks[i]
            if b.out is None:
                continue
            # A block without feedthrough gets zeros (its function does
            # not read them; python-control passes the current inputs).
            rows, matrix = b.source if b.feedthrough else (
                np.full(b.nu, self._nsig - 1), None)
            outputs.append((b.ys, b.xs, b.both or b.out, b.both is not None,
                            bparams[i], rows, matrix))
        joint = {i for i in self._rhs_outputs if blocks[i].both is not None}
        updates = [(b.xs, b.upd, bparams[b.index], *b.source)
                   for b in (blocks[i] for i in self._stateful)
                   if b.index not in joint]

        def f(t, x):
            inputs[...] = input_at(t)
            sig[copy_to] = x[copy_from]
            xdot = np.empty((n, *shape))
            for ys, xs, fn, both, p, rows, matrix in outputs:
                value = fn(t, x[xs], sig[rows] if matrix is None
                           else matrix @ sig, p)
                if both:
                    # Its inputs are final here (topological order), so
                    # the derivative is the one its update would give.
                    value, derivative = value
                    try:
                        xdot[xs] = derivative
                    except ValueError:
                        xdot[xs] = _flat(derivative)
                try:
                    sig[ys] = value
                except ValueError:
                    sig[ys] = _flat(value)
            for xs, upd, p, rows, matrix in updates:
                value = upd(t, x[xs], sig[rows] if matrix is None
                            else matrix @ sig, p)
                try:
                    xdot[xs] = value
                except ValueError:
                    xdot[xs] = _flat(value)
            return xdot

        return f

    # -- vectorized evaluation ---------------------------------------------

    @staticmethod
    def _call(fn, t, X, Ub, P, out, mode, rng):
        """``fn`` over K columns into `out`: once if it broadcasts.

        `mode` None: try the broadcasting call and check it at a few
        columns against per-column calls; 'vector' or 'column': as decided
        before (a vector call that raises is redone per column, so that a
        genuine error is raised as the scalar call raises it).  Returns
        the mode used.
        """
        K = X.shape[1]

        def column(k):
            tk = t if np.ndim(t) == 0 else float(t[k])
            return _flat(fn(tk, X[:, k], Ub[:, k], P.column(k)))

        if mode == 'vector':
            try:
                _put(out, fn(t, X, Ub, P.vector))
                return mode
            except Exception:       # redone per column below
                pass
        elif mode is None and P.vector is not None:
            try:
                with np.errstate(all='ignore'):
                    _put(out, fn(t, X, Ub, P.vector))
                ok = True
            except Exception:       # does not broadcast: per column
                ok = False
            if ok and all(_agrees(out[:, k], column(k))
                          for k in _check_columns(K, rng)):
                return 'vector'
        for k in range(K):
            out[:, k] = column(k)
        return 'column'

    def _evaluate(self, t, X, Uext, params, *, derivatives=False,
                  only_needed=False, modes=None, rng=None):
        """Signals (and optionally state derivatives) at K columns.

        Parameters
        ----------
        t : float or ndarray of shape (K,)
        X : ndarray of shape (nstates, K)
        Uext : ndarray of shape (ninputs, K) or (ninputs, 1)
        params : list of _Params, one per block
        derivatives : bool
            Also evaluate the update functions.
        only_needed : bool
            Evaluate only the outputs the update functions need.
        modes : dict, optional
            (block, 'out'/'upd') -> 'vector'/'column', filled on first use.
        rng : numpy.random.Generator, optional
            Picks the columns checked.

        Returns
        -------
        sig : ndarray of shape (nsig, K)
            Block outputs, loop inputs and a zero row.
        dX : ndarray of shape (nstates, K) or None
        """
        K = X.shape[1]
        rng = np.random.default_rng(0) if rng is None else rng
        modes = {} if modes is None else modes
        call = self._call
        sig = np.zeros((self._nsig, K))
        sig[self._uext] = Uext
        blocks = self._blocks
        dX = np.empty((self.nstates, K)) if derivatives else None
        joint = set()
        for i in self._rhs_outputs if only_needed else self._order:
            b = blocks[i]
            if b.out is None:
                sig[b.ys] = X[b.xs][:b.ny]
                continue
            Ub = (_gather(b.source, sig) if b.feedthrough
                  else sig[np.full(b.nu, -1)])
            if derivatives and b.both is not None:
                # Outputs and derivative in one call, as the scalar path.
                both = np.empty((b.ny + b.nx, K))
                modes[i, 'both'] = call(_joined(b.both), t, X[b.xs], Ub,
                                        params[i], both,
                                        modes.get((i, 'both')), rng)
                sig[b.ys], dX[b.xs] = both[:b.ny], both[b.ny:]
                joint.add(i)
                continue
            modes[i, 'out'] = call(b.out, t, X[b.xs], Ub, params[i],
                                   sig[b.ys], modes.get((i, 'out')), rng)
        if not derivatives:
            return sig, None
        for i in self._stateful:
            if i in joint:
                continue
            b = blocks[i]
            modes[i, 'upd'] = call(
                b.upd, t, X[b.xs], _gather(b.source, sig), params[i],
                dX[b.xs], modes.get((i, 'upd')), rng)
        return sig, dX

    def _outputs(self, t, X, Uext, params):
        """The loop's outputs at K columns (python-control's ``_out``)."""
        modes = {}
        sig, _ = self._evaluate(t, X, Uext, params, modes=modes)
        self.output_modes = {self._blocks[i].name: mode
                             for (i, _), mode in modes.items()}
        return _gather(self._output_source, sig)

    # -- simulation ----------------------------------------------------------

    @staticmethod
    def _solver_options(solve_ivp_method, solve_ivp_kwargs, T, t_eval):
        kwargs = dict(solve_ivp_kwargs or {})
        method = kwargs.pop('method', None) or solve_ivp_method
        if 't_eval' in kwargs:
            t_eval = kwargs.pop('t_eval')
        if isinstance(t_eval, str) and t_eval == 'T':
            t_eval = T
        if t_eval is not None:
            # solve_ivp's own checks, for the stepping loop that replaces it.
            t_eval = np.asarray(t_eval, dtype=float)
            if t_eval.ndim != 1:
                raise ValueError("`t_eval` must be 1-dimensional.")
            if np.any(t_eval < T[0]) or np.any(t_eval > T[-1]):
                raise ValueError("Values in `t_eval` are not within `t_span`.")
            if np.any(np.diff(t_eval) <= 0):
                raise ValueError("Values in `t_eval` are not properly sorted.")
        return method, kwargs, t_eval

    def _response(self, t, y, u, outputs, params, success, message):
        loop = self.loop
        return ct.TimeResponseData(
            t, outputs, y, u, params=params, issiso=loop.issiso(),
            output_labels=loop.output_labels, input_labels=loop.input_labels,
            state_labels=loop.state_labels, sysname=loop.name,
            title="Input/output response for " + loop.name,
            transpose=False, return_x=False, squeeze=None,
            success=success, message=message)

    def simulate(self, timepts, inputs=0., initial_state=0., params=None, *,
                 t_eval='T', solve_ivp_method='RK45', solve_ivp_kwargs=None,
                 ignore_errors=False, vectorized_jacobian=None,
                 step_check=None):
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
            python-control's, and the result equals its to the last bit.
        step_check : callable, optional
            ``step_check(t, x)``, called with the loop's state at the start
            and after every accepted step (as solve_ivp calls an event,
            but without its bookkeeping); it stops the run by raising.
            `systems.simulate` passes its divergence guard here.

        Returns
        -------
        TimeResponseData

        Raises
        ------
        RuntimeError
            If the solver fails and `ignore_errors` is False.
        """
        T = self._times(timepts)
        U = self._inputs(inputs, T)
        x0 = self._initial(initial_state)
        method, kwargs, t_eval = self._solver_options(
            solve_ivp_method, solve_ivp_kwargs, T, t_eval)
        bparams = self.block_params(params)
        if vectorized_jacobian is None:
            vectorized_jacobian = (
                method in ('LSODA', 'BDF', 'Radau') and 'jac' not in kwargs
                and self._probe(T[0], x0[None], self._interpolate(T, U, T[0]),
                                [_Params([p]) for p in bparams],
                                self.nstates + 1, {}))
        if vectorized_jacobian:
            kwargs = self._group_options(
                method, kwargs, 1, T, U, [_Params([p]) for p in bparams], {},
                True)
        fun = self._direct_rhs(T, U, bparams)
        if SOLVE_IVP_ONLY & set(kwargs):
            # Options only solve_ivp's driver knows: use it, the step
            # check then runs as an event (evaluated after every step).
            if step_check is not None:
                kwargs['events'] = with_step_check(step_check,
                                                   kwargs.get('events'))
            soln = scipy.integrate.solve_ivp(
                fun, (T[0], T[-1]), x0, t_eval=t_eval, method=method,
                **kwargs)
            ts, ys, success, reason = soln.t, soln.y, soln.success, \
                soln.message
        else:
            status, ts, ys, reason, _, _ = _integrate(
                fun, T[0], T[-1], x0, t_eval, method, kwargs,
                step_check=step_check)
            success = status == 'done'
        message = None
        if success and not np.all(np.isfinite(ys)):
            success, reason = False, _not_finite(ts, ys)
        if not success:
            message = "solve_ivp failed: " + reason
            if not ignore_errors:
                raise RuntimeError(message)
        u = self._interpolate(T, U, ts)
        bparams = [_Params([p], repeat=ts.size) for p in bparams]
        outputs = self._outputs(ts, ys, u, bparams)
        return self._response(ts, ys, u, outputs, params, success, message)

    # -- vectorized Jacobian -------------------------------------------------

    def _jacobian_function(self, T, U, params, B, rtol, atol, modes):
        """Finite-difference Jacobian of B variants in one broadcasting call.

        Perturbs state j of every variant at once (variants do not
        interact): one evaluation over ``B*(n+1)`` columns gives every
        variant's n-by-n Jacobian.  Returns ``jac(t, z) -> (B, n, n)``.
        """
        n = self.nstates
        width = n + 1
        wide = [_Params(P.dicts, repeat=P.repeat * width) for P in params]
        floor = np.broadcast_to(np.asarray(atol, dtype=float), (B * n,)) \
            / max(float(np.max(rtol)), np.finfo(float).eps)
        floor = np.maximum(floor.reshape(B, n), 1e-12)
        root_eps = np.sqrt(np.finfo(float).eps)
        eye = np.eye(n)
        evaluate = self._columns_rhs(T, U, wide, B * width, modes)

        def jac(t, z):
            X = z.reshape(B, n)
            step = root_eps * np.maximum(np.abs(X), floor)
            step = (X + step) - X           # exactly representable steps
            # Columns per variant: the point, then the n perturbed points.
            cols = np.repeat(X[:, :, None], width, axis=2)  # (B, n, n+1)
            cols[:, :, 1:] += step[:, :, None] * eye
            wideX = cols.transpose(1, 0, 2).reshape(n, B * width)
            dX = evaluate(t, wideX).reshape(n, B, width).transpose(1, 0, 2)
            return (dX[:, :, 1:] - dX[:, :, :1]) / step[:, None, :]

        return jac

    # -- batches -----------------------------------------------------------

    def _columns_rhs(self, T, U, params, K, modes):
        """Derivatives over K columns, ``evaluate(t, X (n, K)) -> dX``.

        The first call decides with `_evaluate` which blocks broadcast
        (`modes`); if all do, later calls take the direct path of
        `_direct_rhs` over K columns (one call per block, no checks), and
        return to `_evaluate` for a call where that raises.
        """
        input_at = self._input_at(T, U)
        direct = []

        def evaluate(t, X):
            if direct:
                try:
                    return direct[0](t, X)
                except Exception:       # redone block by block below
                    pass
            _, dX = self._evaluate(t, X, np.array(input_at(t))[:, None],
                                   params, derivatives=True,
                                   only_needed=True, modes=modes)
            if not direct and all(m == 'vector' for m in modes.values()) \
                    and all(P.vector is not None for P in params):
                direct.append(self._direct_rhs(
                    T, U, [P.vector for P in params], columns=K))
            return dX

        return evaluate

    def _batch_rhs(self, T, U, params, B, modes):
        """Right-hand side of B variants stored contiguously (B*n,)."""
        n = self.nstates
        evaluate = self._columns_rhs(T, U, params, B, modes)

        def f(t, z):
            dX = evaluate(t, np.ascontiguousarray(z.reshape(B, n).T))
            finite = np.isfinite(dX)
            if not finite.all():    # such variants run alone instead
                raise _NonFiniteError(
                    np.flatnonzero(~finite.all(axis=0)).tolist())
            return dX.T.ravel()

        return f

    def _group_options(self, method, kwargs, B, T, U, params, modes,
                       vectorized_jacobian):
        """Solver options for a group of B variants, and the jac used."""
        kwargs = dict(kwargs)
        n = self.nstates
        rms = method in _RMS_METHODS
        if rms and B > 1:
            # An RMS norm over B variants is sqrt(B) looser for each one.
            for key, default in (('rtol', 1e-3), ('atol', 1e-6)):
                kwargs[key] = np.asarray(kwargs.get(key, default)) \
                    / math.sqrt(B)
        implicit = method in ('LSODA', 'BDF', 'Radau')
        lower, upper = self.bands
        if not implicit or 'jac' in kwargs or vectorized_jacobian is False:
            if B > 1 and method == 'LSODA':
                kwargs.setdefault('lband', lower)
                kwargs.setdefault('uband', upper)
            elif B > 1 and method in ('BDF', 'Radau'):
                kwargs.setdefault('jac_sparsity', scipy.sparse.block_diag(
                    [self.pattern] * B, format='csc'))
            return kwargs
        jac = self._jacobian_function(
            T, U, params, B, kwargs.get('rtol', 1e-3),
            kwargs.get('atol', 1e-6), modes)
        if B == 1:
            kwargs['jac'] = lambda t, z: jac(t, z)[0]
        elif method == 'LSODA':
            kwargs['lband'], kwargs['uband'] = lower, upper
            # Packed band storage: packed[upper + i - j, j] = J[i, j], for
            # the entries in the band (outside it J is zero, see pattern).
            local_i, local_j = np.nonzero(
                (np.subtract.outer(np.arange(n), np.arange(n)) <= lower)
                & (np.subtract.outer(np.arange(n), np.arange(n)) >= -upper))
            offsets = np.arange(B)[:, None] * n
            target = ((upper + local_i - local_j) * (B * n)
                      + local_j + offsets).ravel()
            source = (np.arange(B)[:, None] * n * n + local_i * n
                      + local_j).ravel()
            shape = (lower + upper + 1, B * n)

            def banded(t, z):
                packed = np.zeros(shape)
                packed.flat[target] = jac(t, z).ravel()[source]
                return packed

            kwargs['jac'] = banded
        else:
            indices, indptr = np.arange(B), np.arange(B + 1)
            kwargs['jac'] = lambda t, z: scipy.sparse.bsr_matrix(
                (jac(t, z), indices, indptr), shape=(B * n, B * n))
        return kwargs

    def _probe(self, t, x0s, Uext, params, width, modes):
        """Decide the broadcasting modes on a first evaluation; all vector?"""
        B = x0s.shape[0]
        X = np.repeat(x0s.T, width, axis=1)
        wide = [_Params(P.dicts, repeat=P.repeat * width) for P in params]
        with np.errstate(all='ignore'):
            self._evaluate(t, X, np.repeat(Uext[:, None], B * width, axis=1),
                           wide, derivatives=True, only_needed=True,
                           modes=modes)
        return all(mode == 'vector' for mode in modes.values())

    def _run_group(self, group, T, U, t0, X0, params_list, t_eval, method,
                   kwargs, vectorized_jacobian, budget, new_step_check):
        """Integrate the variants `group` together from `t0`, states `X0`.

        Returns ``('done', (t, y, stats))``, ``('aborted', stats, (t, y,
        (t, y) last accepted))`` when `budget` says running them apart
        would be cheaper (the solution so far is kept), or ``('failed',
        message, suspects)``.
        """
        B, n = len(group), self.nstates
        params = [_Params([params_list[v][b] for v in group])
                  for b in range(len(self._blocks))]
        z0 = X0.ravel()
        modes, jac_modes = {}, {}
        if B == 1:
            fun = self._direct_rhs(T, U, params_list[group[0]])
        else:
            fun = self._batch_rhs(T, U, params, B, modes)
        use_jac = vectorized_jacobian
        if use_jac is None and method in ('LSODA', 'BDF', 'Radau') \
                and 'jac' not in kwargs:
            use_jac = self._probe(t0, X0, self._interpolate(T, U, t0),
                                  params, n + 1, jac_modes)
        options = self._group_options(method, kwargs, B, T, U, params,
                                      jac_modes, use_jac)
        cost = _call_cost(fun, t0, z0)
        limit = pace = None
        if budget is not None:
            # In calls of the batch: running apart costs the pilot's calls
            # per variant, and a batched call costs `ratio` single calls
            # (both measured now, so that the machine's load cancels).
            ratio = cost / max(_call_cost(
                self._direct_rhs(T, U, params_list[group[0]]), t0,
                X0[0]), 1e-9)
            pilot_t, pilot_calls = budget['history']
            done = np.interp(t0, pilot_t, pilot_calls)   # before t0
            remaining = 1 - done / max(budget['calls'], 1)
            limit = B * (budget['calls'] - done) / ratio

            def pace(t):
                """The calls from t0 to t at which apart costs as much."""
                return B * (np.interp(t, pilot_t, pilot_calls) - done) / ratio

            # A batch takes at least the step calls of a run alone, and
            # with the solver's differences one call per band diagonal per
            # Jacobian (n alone): if that reaches the limit it is not
            # started.
            steps = budget['calls'] - (n * budget['njev']
                                       if budget['jacobian'] == 'solver'
                                       else 0)
            jacobians = 0 if 'jac' in options else \
                (sum(self.bands) + 1) * budget['njev']
            if (steps + jacobians) * remaining >= limit:
                return 'aborted', {'elapsed': 0.0, 'calls': 0,
                                   'progress': 0.0, 'call': cost}, None
        calls, history = [0], [(t0, 0)]

        def counted(t, z):
            calls[0] += 1
            return fun(t, z)

        check = None
        if new_step_check is not None:
            inner = new_step_check()

            def check(t, z):
                inner(t, z.reshape(B, n))

        start = time.perf_counter()
        try:
            status, ts, ys, message, last, njev = _integrate(
                counted, t0, T[-1], z0, t_eval, method, options, limit,
                calls, step_check=check, pace=pace, history=history)
        except VariantsFailedError as error:
            if B == 1 and not isinstance(error, _NonFiniteError):
                raise
            return ('failed', str(error), [group[k] for k in error.columns])
        except Exception as error:       # a block raised: which variant?
            if B == 1:
                raise
            return 'failed', f"{type(error).__name__}: {error}", []
        stats = {'elapsed': time.perf_counter() - start, 'calls': calls[0],
                 'progress': (last[0] - t0) / (T[-1] - t0), 'call': cost,
                 'njev': njev,
                 'jacobian': 'vectorized' if 'jac' in options and
                 'jac' not in kwargs else 'solver',
                 'history': (np.array([t for t, _ in history]),
                             np.array([c for _, c in history]))}
        if status == 'aborted':
            # Calls a whole run would have taken, at the pilot's pace.
            stats['projected'] = calls[0] * budget['calls'] / max(
                np.interp(last[0], pilot_t, pilot_calls) - done, 1.0)
            return 'aborted', stats, (ts, ys, last)
        if status == 'done' and not np.all(np.isfinite(ys)):
            status, message = 'failed', _not_finite(ts, ys)
        if status == 'failed':
            suspects = []
            if B > 1:
                with np.errstate(all='ignore'):
                    z = last[1].reshape(B, n)
                    dz = fun(last[0], last[1]).reshape(B, n)
                bad = ~np.all(np.isfinite(z) & np.isfinite(dz), axis=1)
                suspects = [group[k] for k in np.flatnonzero(bad)]
            return 'failed', message, suspects
        return 'done', (ts, ys, stats)

    def _responses(self, group, ts, ys, T, U, params_list, variants):
        """Rebuild the outputs of a group in one vectorized pass."""
        n, K = self.nstates, ts.size
        u = self._interpolate(T, U, ts)
        step = max(1, _REBUILD_COLUMNS // K)    # variants per pass
        responses = []
        for first in range(0, len(group), step):
            part = group[first:first + step]
            b = len(part)
            X = ys[first * n:(first + b) * n].reshape(b, n, K) \
                .transpose(1, 0, 2).reshape(n, b * K)
            params = [_Params([params_list[v][i] for v in part], repeat=K)
                      for i in range(len(self._blocks))]
            Y = self._outputs(np.tile(ts, b), X, np.tile(u, (1, b)), params)
            responses += [self._response(
                ts, ys[(first + k) * n:(first + k + 1) * n].copy(), u,
                Y[:, k * K:(k + 1) * K].copy(), variants[v], True, None)
                for k, v in enumerate(part)]
        return responses

    def _initial_states(self, initial_state, N):
        x0 = np.asarray(initial_state, dtype=float)
        if x0.ndim == 2:
            if x0.shape != (N, self.nstates):
                raise ValueError(f"initial_state must be one state or of "
                                 f"shape ({N}, {self.nstates}), got "
                                 f"{x0.shape}")
            return x0.copy()
        return np.tile(self._initial(x0), (N, 1))

    def simulate_batch(self, timepts, inputs=0., initial_state=0.,
                       params_list=(), *, t_eval='T', solve_ivp_method='RK45',
                       solve_ivp_kwargs=None, batch_size=None,
                       max_batch=64, vectorized_jacobian=None,
                       return_exceptions=False, new_step_check=None):
        """Simulate many parameter variants, integrated together in batches.

        Each response is the one `simulate` gives for that variant, to the
        solver's tolerance (each variant passes an error test at least as
        strict as alone; the step sequence is the batch's).

        Parameters
        ----------
        timepts, inputs, initial_state : array_like
            As for `simulate`, shared by all variants; `initial_state` may
            also be of shape (len(params_list), nstates).
        params_list : sequence of dict
            Parameter overrides of each variant.
        t_eval, solve_ivp_method, solve_ivp_kwargs
            As for `simulate`.
        batch_size : int, optional
            Variants per integration.  By default chosen by measurement:
            the first variant runs alone (its time is the cost of a run
            apart), the others together in batches of up to `max_batch`.
            A batch whose one call costs as much as its variants' calls
            alone (blocks that do not broadcast) is not started; a batch
            is stopped as soon as its calls so far cost a quarter more
            than its variants' calls apart would have by then (at the
            first variant's pace, past the first 2 % of the span), or
            more than their whole runs apart.  Either way the batch size
            is cut to what the measured call counts and costs say is
            best, down to 1 (apart).
        max_batch : int, optional
            Largest batch the automatic choice tries.
        vectorized_jacobian : bool, optional
            Give LSODA, BDF and Radau a finite-difference Jacobian from one
            broadcasting evaluation.  By default where every block
            broadcasts; otherwise the solver's own finite differences over
            the band (LSODA) or the block-diagonal sparsity (BDF, Radau).
        return_exceptions : bool, optional
            Put a failed variant's exception in its place in the result
            instead of raising it.  A failure never stops other variants:
            a failing batch is split until the failing variant runs alone.
        new_step_check : callable, optional
            Called with no arguments before each integration, it returns a
            fresh ``check(t, X)``, which is then called after every step
            with the states of the B variants integrated together, ``X``
            of shape (B, nstates).  The check stops a run by raising: a
            `VariantsFailedError` names the variants at fault (they then run
            alone), anything else fails the batch (it is then split); in a
            run alone, what it raises is that variant's error.

        Returns
        -------
        list of TimeResponseData (or exceptions)
            One per variant, in order; ``params`` is that variant's dict.
            `batch_log` records the batches run.
        """
        T = self._times(timepts)
        U = self._inputs(inputs, T)
        variants = [dict(p or {}) for p in params_list]
        N = len(variants)
        x0s = self._initial_states(initial_state, N)
        method, kwargs, t_eval = self._solver_options(
            solve_ivp_method, solve_ivp_kwargs, T, t_eval)
        params_list = [self.block_params(v) for v in variants]
        results = [None] * N
        auto = batch_size is None
        size = 1 if auto else max(1, int(batch_size))
        queue = [list(range(N))[k:k + size] for k in range(0, N, size)]
        if auto and N > 1:
            queue = [[0], *[list(range(1, N))[k:k + max_batch]
                            for k in range(0, N - 1, max_batch)]]
        single = None           # measured cost of a run apart
        # Where each variant's run stands: a batch stopped for its cost
        # leaves its variants at its last step, from which they go on
        # (what it integrated passed each variant's error test).
        starts = {v: _Start(T[0], x0s[v]) for v in range(N)}
        self.batch_log = []
        while queue:
            group = queue.pop(0)
            if auto and single is None and len(group) > 1:
                # No run apart measured yet (the pilot failed): one first.
                queue.insert(0, group[1:])
                group = group[:1]
            start = starts[group[0]]
            budget = (single if auto and single and len(group) > 1
                      else None)
            segment = t_eval if t_eval is None or start.t == T[0] \
                else t_eval[t_eval > start.t]
            try:
                outcome = self._run_group(
                    group, T, U, start.t, np.array([starts[v].x
                                                    for v in group]),
                    params_list, segment, method, kwargs,
                    vectorized_jacobian, budget, new_step_check)
            except Exception as error:      # a block raised, run alone
                outcome = ('error', error)
            kind = outcome[0]
            entry = {'variants': list(group), 'outcome': kind,
                     'start': start.t}
            if kind == 'done':
                ts, ys, stats = outcome[1]
                entry.update(stats)
                ts, ys = _stitch(group, starts, ts, ys, self.nstates,
                                 t_eval is None)
                for v, resp in zip(group, self._responses(
                        group, ts, ys, T, U, params_list, variants),
                        strict=True):
                    results[v] = resp
                if len(group) == 1 and single is None and start.t == T[0]:
                    single = stats
            elif kind == 'aborted':
                stats, partial = outcome[1], outcome[2]
                entry.update(stats)
                if partial is not None and partial[2][0] > start.t:
                    _keep(group, starts, partial, self.nstates,
                          t_eval is None)
                size = _smaller_batch(len(group), stats, single)
                queue = _chunks(group + [v for g in queue for v in g],
                                starts, size)
            elif len(group) > 1:            # failed: isolate the culprit
                entry['message'] = outcome[1]
                suspects = outcome[2]
                others = [v for v in group if v not in suspects]
                half = len(group) // 2
                queue[:0] = ([[v] for v in suspects] + [others]
                             if suspects and others else
                             [group[:half], group[half:]])
            else:
                error = (outcome[1] if kind == 'error'
                         else RuntimeError("solve_ivp failed: " + outcome[1]))
                entry['message'] = str(error)
                if not return_exceptions:
                    raise error
                results[group[0]] = error
            self.batch_log.append(entry)
        return results


class _Start:
    """Where a variant's run stands: time, state, solution pieces so far."""

    def __init__(self, t, x, pieces=()):
        self.t, self.x, self.pieces = t, x, list(pieces)


def _keep(group, starts, partial, n, steps):
    """Let the variants of a stopped batch go on from its last step.

    `partial` is ``(t, y, (t, y) last)`` of the batch; with `steps` (no
    time points asked) a continuation's first point repeats the last one.
    """
    ts, ys, (t_last, z_last) = partial
    Z = z_last.reshape(len(group), n)
    for k, v in enumerate(group):
        piece_t, piece_y = ts, ys[k * n:(k + 1) * n]
        if steps and starts[v].pieces:
            piece_t, piece_y = piece_t[1:], piece_y[:, 1:]
        starts[v] = _Start(t_last, Z[k].copy(),
                           [*starts[v].pieces, (piece_t, piece_y)])


def _stitch(group, starts, ts, ys, n, steps):
    """The whole solution of a group: its pieces so far, then `ts`, `ys`.

    The variants of a group share their start, hence their pieces' times.
    """
    pieces = starts[group[0]].pieces
    if not pieces:
        return ts, ys
    if steps:
        ts, ys = ts[1:], ys[:, 1:]
    full_t = np.concatenate([t for t, _ in pieces] + [ts])
    full_y = np.vstack([
        np.hstack([starts[v].pieces[i][1] for i in range(len(pieces))]
                  + [ys[k * n:(k + 1) * n]])
        for k, v in enumerate(group)])
    return full_t, full_y


def _chunks(variants, starts, size):
    """Batches of up to `size` variants that start at the same time.

    Variants are integrated together only from a common start; the order
    is kept within each start time.
    """
    by_start = {}
    for v in variants:
        by_start.setdefault(starts[v].t, []).append(v)
    return [same[k:k + size] for same in by_start.values()
            for k in range(0, len(same), size)]


def _not_finite(t, y):
    """Message for a solution whose states stopped being finite.

    python-control reports such a run as an algebraic loop (NaN signals
    never settle in its sweeps); here it is a failure saying what it is.
    """
    first = np.flatnonzero(~np.all(np.isfinite(y), axis=0))[0]
    return (f"the states are not finite from t = {t[first]:g} on (a block "
            "returned NaN or inf)")


def _smaller_batch(b, stats, single):
    """Best batch size after a batch of `b` was stopped for its cost.

    Model, from the measurements: a batch of s variants needs
    ``(1 + (s - 1)*rho)`` times the calls of one run (``rho`` from the
    stopped batch's projected call count, ``projected`` in `stats` or
    else linear in its progress: 0 if the variants share their steps, 1
    if none does), each costing ``w(s)`` times a single call
    (linear between 1 and the stopped batch's measured ratio).  Returns
    the s < b with the least cost per variant, 1 if none beats a run apart.
    """
    if stats['calls'] == 0:         # stopped before it started
        return 1
    projected = stats.get('projected',
                          stats['calls'] / max(stats['progress'], 1e-3))
    rho = max(0.0, (projected / single['calls'] - 1) / (b - 1))
    w_b = (stats['elapsed'] / stats['calls']) / (
        single['elapsed'] / single['calls'])
    best, best_cost = 1, 1.0
    for s in range(2, b):
        w = 1 + (w_b - 1) * (s - 1) / (b - 1)
        cost = (1 + (s - 1) * rho) * w / s
        if cost < best_cost:
            best, best_cost = s, cost
    return best


def _call_cost(fun, t, z, repeat=3):
    """Best time of one call of `fun` (after one call deciding its modes)."""
    with np.errstate(all='ignore'):
        try:
            fun(t, z)
        except Exception:       # the integration will say what is wrong
            return 0.0
        best = np.inf
        for _ in range(repeat):
            start = time.perf_counter()
            fun(t, z)
            best = min(best, time.perf_counter() - start)
    return best


def _integrate(fun, t0, tf, y0, t_eval, method, options, limit=None,
               calls=None, step_check=None, pace=None, history=None):
    """`solve_ivp`'s stepping loop, with a step check and a call limit.

    The same calls as ``solve_ivp(fun, (t0, tf), y0, t_eval=t_eval,
    method=method, **options)``, and the same solution at `t_eval` (the
    solver's own steps if None).  ``step_check(t, y)`` is called at the
    start and after every step (as solve_ivp calls an event; it may raise
    to stop the run).  With a `limit`, the run is stopped once
    ``calls[0]`` (its right-hand-side calls, counted by the caller)
    exceeds it, or, past the first 2 % of the span, exceeds 1.25 times
    ``pace(t)`` (the calls allowed by time t).  `history`, a list, gets
    ``(t, calls[0])`` after every step.

    Returns ``(status, t, y, message, (t, y) last accepted, Jacobian
    evaluations)``, with status 'done', 'failed' or 'aborted' and the
    solution up to where it stopped.
    """
    solver_class = getattr(scipy.integrate, method) \
        if isinstance(method, str) else method
    solver = solver_class(fun, t0, y0, tf, vectorized=False, **options)
    if t_eval is None:
        ts, ys = [np.array([t0])], [np.asarray(y0, dtype=float)[:, None]]
    else:
        ts, ys = [], []
    first, status, message = 0, 'done', None
    if step_check is not None:
        step_check(t0, solver.y)        # as solve_ivp evaluates events
    while True:
        message = solver.step()
        if solver.status == 'failed':
            status = 'failed'
            break
        t = solver.t
        if step_check is not None:
            step_check(t, solver.y)
        if t_eval is None:
            ts.append(np.array([t]))
            ys.append(solver.y[:, None].copy())
        else:
            stop = np.searchsorted(t_eval, t, side='right')
            if stop > first:
                ts.append(t_eval[first:stop])
                ys.append(solver.dense_output()(t_eval[first:stop]))
                first = stop
        if history is not None:
            history.append((t, calls[0]))
        if solver.status == 'finished':
            break
        if limit is not None:
            early = (t - t0) < 0.005 * (tf - t0)
            if calls[0] > limit or (not early and
                                    calls[0] > 1.25 * pace(t)):
                status = 'aborted'
                break
    t_out = np.hstack(ts) if ts else np.empty(0)
    y_out = np.hstack(ys) if ys else np.empty((np.size(y0), 0))
    return (status, t_out, y_out, message, (solver.t, solver.y),
            solver.njev)


class _StepCheckEvent:
    """A step check run as a solve_ivp event (never a sign change)."""

    terminal = False

    def __init__(self, step_check):
        self.step_check = step_check

    def __call__(self, t, y):
        self.step_check(t, y)
        return 1.0


def with_step_check(step_check, events=None):
    """solve_ivp's ``events``: `step_check` first, then the given ones.

    solve_ivp evaluates every event at the start and once after every step
    (within a step only to locate a sign change, which this one never has),
    so the check runs where the fast path's own stepping loop runs it.
    """
    events = events or []
    return [_StepCheckEvent(step_check),
            *(events if isinstance(events, list | tuple) else [events])]
