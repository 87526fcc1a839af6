"""A run's outputs, rebuilt from its states, and its `TimeResponseData`.

python-control rebuilds the outputs after the integration with one
evaluation of the loop per time point; here all time points (and the
variants of a batch) are evaluated over columns at once
(`columns.ColumnEvaluator`), in passes of at most `REBUILD_COLUMNS`
columns, on a copy of the states.
"""

import control as ct
import numpy as np

from systems.simulation.diagram.params import columns_of
from systems.simulation.numpy_path.columns import ColumnEvaluator

__all__ = ['rebuild', 'response', 'REBUILD_COLUMNS']

#: Columns (variants x time points) per vectorized pass rebuilding outputs.
REBUILD_COLUMNS = 20000


def rebuild(diagram, t, Y, U, dicts_list):
    """The loop's outputs along solutions, in vectorized passes.

    Parameters
    ----------
    diagram : Diagram
    t : ndarray (K,)
        Times, shared by the solutions.
    Y : list of ndarray (nstates, K)
        One solution per variant (not modified).
    U : ndarray (ninputs, K)
        The inputs at `t`.
    dicts_list : list of list of dict
        Each variant's block parameter dicts.

    Returns
    -------
    outputs : list of ndarray (noutputs, K)
    modes : dict
        Block name to how its outputs were evaluated.
    """
    K, n = t.size, diagram.nstates
    step = max(1, REBUILD_COLUMNS // max(K, 1))
    outputs, modes = [], {}
    for first in range(0, len(Y), step):
        part = range(first, min(first + step, len(Y)))
        X = np.hstack([Y[v] for v in part]).reshape(n, len(part) * K)
        evaluator = ColumnEvaluator(
            diagram, columns_of(diagram, [dicts_list[v] for v in part],
                                repeat=K), needed_only=False)
        sig, _ = evaluator(np.tile(t, len(part)), X, np.tile(U, len(part)),
                           derivatives=False)
        rows = diagram.outputs
        all_y = sig[rows.index] if rows.index is not None \
            else rows.matrix @ sig
        outputs += [all_y[:, k * K:(k + 1) * K].copy()
                    for k in range(len(part))]
        modes.update(evaluator.modes)
    return outputs, modes


def response(loop, t, x, u, y, params, success, message):
    """The `TimeResponseData` python-control gives."""
    return ct.TimeResponseData(
        t, y, x, u, params=params, issiso=loop.issiso(),
        output_labels=loop.output_labels, input_labels=loop.input_labels,
        state_labels=loop.state_labels, sysname=loop.name,
        title="Input/output response for " + loop.name,
        transpose=False, return_x=False, squeeze=None,
        success=success, message=message)
