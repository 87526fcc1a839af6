"""Block evaluation over columns: many time points or variants at once.

The signals of K instants (a solution's time points, the variants of a
batch, the perturbed points of a finite-difference Jacobian) are the
columns of arrays of shape ``(n, K)``; `ColumnEvaluator` evaluates the
loop on all of them, stage by stage as `evaluate.scalar_rhs` does.

* A kernel broadcasts by its declaration (`blocks.Kernel`): one call per
  block over all columns, its parameters as `params.Columns` (a scalar
  that differs between variants is an array along the columns).
* A linear block: ``C X + D U``, ``A X + B U``.
* Any other block is called once over all columns (``'vector'``) only
  where it declares that its functions broadcast
  (`blocks.Declaration.vectorized`) and its parameters are the same in
  every column; otherwise column by column (``'column'``), as it would
  be called alone: nothing is inferred from trying.

A cycle stage sweeps until every column's inputs repeat exactly.  The
caller passes a copy of the states: blocks may write into them.
"""

import numpy as np

from blocks.kernel import KernelError, returned
from systems.simulation.diagram.graph import python_control_functions
from systems.simulation.numpy_path.evaluate import evaluated, kind, unsettled

__all__ = ['ColumnEvaluator', 'put']


def put(out, result):
    """Store a block function's result in `out` (m, K); rows may be scalars.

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


def _gather(gather, sig):
    if gather.index is not None:
        return sig[gather.index]
    return gather.matrix @ sig


def _named(block, error):
    return type(error)(f"block '{block.name}': {error}")


class _Plain:
    """A plain python-control function over columns, vector or per column.

    'vector' (one call over all columns) where the block declares that it
    broadcasts and the parameters are shared; 'column' otherwise.
    """

    def __init__(self, fn, P, vectorized):
        self.fn, self.P = fn, P
        self.mode = 'vector' if vectorized and P.shared is not None \
            else 'column'

    def __call__(self, t, X, U, out):
        fn, P = self.fn, self.P
        if self.mode == 'vector':
            put(out, fn(t, X, U, P.shared))
            return
        for k in range(X.shape[1]):
            tk = t if np.ndim(t) == 0 else float(t[k])
            out[:, k] = np.asarray(fn(tk, X[:, k], U[:, k], P.column(k)),
                                   dtype=float).reshape(-1)


class ColumnEvaluator:
    """The loop's signals and derivatives over columns.

    Parameters
    ----------
    diagram : Diagram
    params : list of params.Columns
        Per block.
    needed_only : bool
        Evaluate only what a right-hand side evaluates (`evaluated`);
        otherwise every block's outputs (to rebuild the loop's outputs).

    Attributes
    ----------
    modes : dict
        Block name to 'vector' or 'column', for the blocks with an output
        function, once evaluated.
    """

    def __init__(self, diagram, params, needed_only):
        self.diagram, self.params = diagram, params
        kinds = [kind(b) for b in diagram.blocks]
        self.kinds = kinds
        self.stages = [stage for stage in diagram.stages
                       if not needed_only or any(
                           evaluated(diagram, diagram.blocks[i], kinds)
                           for i in stage.blocks)]
        self.plain = {}
        for b in diagram.blocks:
            if kinds[b.index] == 'plain':
                upd, out = python_control_functions(b.system)
                vectorized = b.declaration.vectorized
                self.plain[b.index] = (
                    _Plain(upd, params[b.index], vectorized)
                    if upd and b.nstates else None,
                    _Plain(out, params[b.index], vectorized)
                    if out else None)

    @property
    def modes(self):
        modes = {}
        for b in self.diagram.blocks:
            k = self.kinds[b.index]
            if k == 'plain' and self.plain[b.index][1] is not None:
                mode = self.plain[b.index][1].mode
                if mode is not None:
                    modes[b.name] = mode
            elif k in ('linear', 'sampled') or (k == 'kernel' and (
                    b.declaration.kernel.output is not None
                    or b.declaration.kernel.output_and_update is not None)):
                modes[b.name] = 'vector'
        return modes

    @property
    def broadcasts(self):
        """After an evaluation: no block was evaluated column by column."""
        return all(fn is None or fn.mode != 'column'
                   for pair in self.plain.values() for fn in pair)

    def _output(self, b, t, X, sig, U, dX):
        """Block b's outputs (and a fused kernel's derivative) from U."""
        k, ys, xs = self.kinds[b.index], b.outputs, b.states
        if k == 'sampled':          # between samples: the held outputs
            start = xs.start + b.declaration.law.nstates
            sig[ys] = X[start:start + b.noutputs]
        elif k == 'kernel':
            kernel, kp = b.declaration.kernel, self.params[b.index].kernel
            both, out = kernel.output_and_update, kernel.output
            try:
                if both is not None:
                    y, dxb = both(t, *X[xs], *U, *kp)
                    put(sig[ys], returned(y, b.noutputs, b.name, both,
                                          'outputs'))
                    if dX is not None and b.feedthrough:
                        put(dX[xs], returned(dxb, b.nstates, b.name, both,
                                             'derivatives'))
                elif out is None:
                    sig[ys] = X[xs][:b.noutputs]
                else:
                    put(sig[ys], returned(
                        out(t, *X[xs], *U, *kp) if kernel.feedthrough
                        else out(t, *X[xs], *kp), b.noutputs, b.name, out,
                        'outputs'))
            except KernelError:
                raise
            except ValueError as error:
                raise _named(b, error) from error
        elif k == 'linear':
            sys = b.system
            sig[ys] = np.asarray(sys.C, dtype=float) @ X[xs] + np.asarray(
                sys.D, dtype=float) @ U
        elif self.plain[b.index][1] is None:
            sig[ys] = X[xs][:b.noutputs]
        else:
            self.plain[b.index][1](t, X[xs], U, sig[ys])

    def _update(self, b, t, X, sig, dX):
        k, xs = self.kinds[b.index], b.states
        if k == 'sampled':          # its states stand still between samples
            dX[xs] = 0.0
            return
        U = _gather(b.inputs, sig)
        if k == 'kernel':
            kernel, kp = b.declaration.kernel, self.params[b.index].kernel
            function = kernel.output_and_update or kernel.update
            try:
                if kernel.output_and_update is None:
                    put(dX[xs], returned(function(t, *X[xs], *U, *kp),
                                         b.nstates, b.name, function,
                                         'derivatives'))
                elif not b.feedthrough:
                    put(dX[xs], returned(function(t, *X[xs], *U, *kp)[1],
                                         b.nstates, b.name, function,
                                         'derivatives'))
            except KernelError:
                raise
            except ValueError as error:
                raise _named(b, error) from error
        elif k == 'linear':
            sys = b.system
            dX[xs] = np.asarray(sys.A, dtype=float) @ X[xs] + np.asarray(
                sys.B, dtype=float) @ U
        else:
            self.plain[b.index][0](t, X[xs], U, dX[xs])

    def __call__(self, t, X, Uext, derivatives=True):
        """Signals ``sig`` (nsignals, K) and derivatives (n, K) or None.

        `t` is a float or one time per column; `X` (nstates, K) a copy
        the blocks may write into; `Uext` the loop inputs, (ninputs, K)
        or (ninputs, 1).
        """
        diagram, K = self.diagram, X.shape[1]
        sig = np.zeros((diagram.nsignals, K))
        sig[diagram.inputs] = Uext
        dX = np.empty((diagram.nstates, K)) if derivatives else None
        blocks = diagram.blocks
        for stage in self.stages:
            if not stage.cycle:
                b = blocks[stage.blocks[0]]
                U = _gather(b.inputs, sig) if b.feedthrough else np.zeros(
                    (b.ninputs, K))
                self._output(b, t, X, sig, U, dX)
                continue
            members = [blocks[i] for i in stage.blocks]
            inputs = [_gather(b.inputs, sig) for b in members]
            for _ in range(diagram.sweeps):
                for b, U in zip(members, inputs, strict=True):
                    self._output(b, t, X, sig, U, dX)
                new = [_gather(b.inputs, sig) for b in members]
                if all(np.array_equal(a, b)
                       for a, b in zip(new, inputs, strict=True)):
                    break
                inputs = new
            else:
                raise unsettled(diagram, stage, t, inputs)
        if derivatives:
            for b in blocks:
                if b.nstates:
                    self._update(b, t, X, sig, dX)
        return sig, dX
