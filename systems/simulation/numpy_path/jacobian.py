"""The Jacobian's structure and a finite-difference Jacobian over columns.

`structure` derives from the diagram alone which states each state's
derivative may depend on (entries outside this pattern are zero at every
point) and the band widths of that pattern.  Variants integrated together
are stored contiguously (state vector ``[x_0, x_1, ...]``), so a batch's
Jacobian is block diagonal: LSODA gets the band widths of one variant's
Jacobian (its own finite differences then cost one right-hand-side call
per band diagonal for any number of variants), BDF and Radau a
block-diagonal ``jac_sparsity``.  `finite_differences` instead computes
every variant's Jacobian from one evaluation over ``B*(n + 1)`` columns
(each variant's point and its n perturbed points).
"""

import math
from typing import NamedTuple

import numpy as np
import scipy.sparse

from systems.simulation.diagram.graph import python_control_functions
from systems.simulation.numpy_path.columns import ColumnEvaluator
from systems.simulation.numpy_path.evaluate import kind
from systems.simulation.numpy_path.stepping import (
    IMPLICIT_METHODS,
    RMS_METHODS,
)

__all__ = ['Structure', 'structure', 'finite_differences', 'group_options',
           'jacobian_option']


class Structure(NamedTuple):
    """Which states each derivative may depend on.

    Attributes
    ----------
    pattern : ndarray of bool, shape (n, n)
        ``pattern[i, j]``: derivative i may depend on state j.
    bands : tuple of int
        ``(lower, upper)`` band widths of `pattern`.
    """

    pattern: np.ndarray
    bands: tuple


def _outputs_are_states(block):
    k = kind(block)
    if k == 'kernel':
        kernel = block.declaration.kernel
        return kernel.output is None and kernel.output_and_update is None
    return k == 'plain' and python_control_functions(block.system)[1] is None


def structure(diagram):
    """The `Structure` of a loop's Jacobian, derived from its diagram.

    Conservative: a block's outputs depend on all its states (on one
    state each where the outputs are the states) and on what the inputs
    its declaration says they read depend on; its derivatives on its
    states and on everything its inputs depend on.
    """
    n = diagram.nstates
    signal = np.zeros((diagram.nsignals, n), dtype=bool)  # signal -> states

    def inputs_of(b):
        return (b.inputs.matrix != 0).astype(int) @ signal.astype(int) > 0

    def evaluate(b):
        ys, xs = b.outputs, b.states
        if _outputs_are_states(b):
            for k in range(b.noutputs):
                signal[ys.start + k, xs.start + k] = True
            return
        inputs = inputs_of(b)
        through = b.declaration.feedthrough.astype(int) @ inputs.astype(
            int) > 0
        through[:, xs] = True
        signal[ys] = through

    for stage in diagram.stages:
        while True:
            before = signal.copy()
            for i in stage.blocks:
                evaluate(diagram.blocks[i])
            if not stage.cycle or np.array_equal(before, signal):
                break
    pattern = np.zeros((n, n), dtype=bool)
    for b in diagram.blocks:
        if b.nstates:
            depends = inputs_of(b).any(axis=0)
            depends[b.states] = True
            pattern[b.states] = depends
    i, j = np.nonzero(pattern)
    bands = (int(max(0, (i - j).max(initial=0))),
             int(max(0, (j - i).max(initial=0))))
    return Structure(pattern, bands)


def finite_differences(evaluate, n, B, rtol, atol):
    """Finite-difference Jacobians of B variants from one evaluation.

    `evaluate(t, X)` gives the derivatives (n, K) at the columns of X (n,
    K), K = B*(n + 1), column ``b*(n + 1)`` being variant b's point and
    the next n its perturbed points.  Returns ``jac(t, z) -> (B, n, n)``
    for the contiguous batch state z.  Steps as solve_ivp's own
    differences choose them: ``sqrt(eps)*max(|x|, atol/rtol)``.
    """
    width = n + 1
    floor = np.broadcast_to(np.asarray(atol, dtype=float), (B * n,)) \
        / max(float(np.max(rtol)), np.finfo(float).eps)
    floor = np.maximum(floor.reshape(B, n), 1e-12)
    root_eps = np.sqrt(np.finfo(float).eps)
    eye = np.eye(n)

    def jac(t, z):
        X = z.reshape(B, n)
        step = root_eps * np.maximum(np.abs(X), floor)
        step = (X + step) - X           # exactly representable steps
        cols = np.repeat(X[:, :, None], width, axis=2)  # (B, n, n+1)
        cols[:, :, 1:] += step[:, :, None] * eye
        wide = cols.transpose(1, 0, 2).reshape(n, B * width)
        dX = evaluate(t, wide).reshape(n, B, width).transpose(1, 0, 2)
        return (dX[:, :, 1:] - dX[:, :, :1]) / step[:, None, :]

    return jac


def _banded(jac, n, B, lower, upper):
    """LSODA's packed band storage of a block-diagonal Jacobian."""
    rows = np.subtract.outer(np.arange(n), np.arange(n))
    local_i, local_j = np.nonzero((rows <= lower) & (rows >= -upper))
    offsets = np.arange(B)[:, None] * n
    target = ((upper + local_i - local_j) * (B * n)
              + local_j + offsets).ravel()
    source = (np.arange(B)[:, None] * n * n + local_i * n + local_j).ravel()
    shape = (lower + upper + 1, B * n)

    def banded(t, z):
        packed = np.zeros(shape)
        packed.flat[target] = jac(t, z).ravel()[source]
        return packed

    return banded


def group_options(structure, method, kwargs, B, jac=None):
    """solve_ivp options for B variants integrated together.

    An RMS error norm over B variants is ``sqrt(B)`` looser for each, so
    those methods get their tolerances divided by ``sqrt(B)``; LSODA's
    max norm needs nothing.  `jac` (from `finite_differences`) replaces
    the solver's own differences; without it LSODA gets the band widths
    and BDF, Radau the block-diagonal sparsity.
    """
    kwargs = dict(kwargs)
    n = structure.pattern.shape[0]
    if method in RMS_METHODS and B > 1:
        for key, default in (('rtol', 1e-3), ('atol', 1e-6)):
            kwargs[key] = np.asarray(kwargs.get(key, default)) / math.sqrt(B)
    lower, upper = structure.bands
    if method not in IMPLICIT_METHODS or jac is None:
        if B > 1 and method == 'LSODA':
            kwargs.setdefault('lband', lower)
            kwargs.setdefault('uband', upper)
        elif B > 1 and method in ('BDF', 'Radau'):
            kwargs.setdefault('jac_sparsity', scipy.sparse.block_diag(
                [structure.pattern] * B, format='csc'))
        return kwargs
    if B == 1:
        kwargs['jac'] = lambda t, z: jac(t, z)[0]
    elif method == 'LSODA':
        kwargs['lband'], kwargs['uband'] = lower, upper
        kwargs['jac'] = _banded(jac, n, B, lower, upper)
    else:
        indices, indptr = np.arange(B), np.arange(B + 1)
        kwargs['jac'] = lambda t, z: scipy.sparse.bsr_matrix(
            (jac(t, z), indices, indptr), shape=(B * n, B * n))
    return kwargs


def jacobian_option(diagram, method, kwargs, t0, X0, params,
                    vectorized_jacobian, input_at_t):
    """The broadcast finite-difference Jacobian for B variants, or None.

    Used where asked (`vectorized_jacobian` True), or by default for
    LSODA, BDF and Radau without a ``jac`` where one evaluation at the
    initial states shows every block evaluated broadcasting.
    """
    if vectorized_jacobian is False or method not in IMPLICIT_METHODS \
            or 'jac' in kwargs:
        return None
    n, B = diagram.nstates, X0.shape[0]
    evaluator = ColumnEvaluator(diagram, [p.widened(n + 1) for p in params],
                                needed_only=True)

    def evaluate(t, X):
        return evaluator(t, X, np.array(input_at_t(t))[:, None])[1]

    if vectorized_jacobian is None:
        with np.errstate(all='ignore'):
            evaluate(t0, np.repeat(X0.T, n + 1, axis=1))
        if not evaluator.broadcasts:
            return None
    return finite_differences(evaluate, n, B, kwargs.get('rtol', 1e-3),
                              kwargs.get('atol', 1e-6))
