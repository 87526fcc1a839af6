"""The probe of declared feedthrough: a declaration the run relies on.

The numpy path evaluates a block declared without feedthrough before its
inputs are known (`graph`).  A block whose output function reads an input
it declares it does not read would then silently get the wrong answer;
`probe_feedthrough` finds such a block before a run, from two evaluations
of its output function.
"""

import weakref

import numpy as np

from blocks import declaration
from systems.errors import FeedthroughError
from systems.simulation.diagram.graph import python_control_functions
from systems.simulation.diagram.params import merged

__all__ = ['probe_feedthrough', 'probe_blocks']

#: Kernel blocks already probed, by (state, packed parameters, time): the
#: same probe gives the same answer (a sweep's variants mostly share them).
_probed = weakref.WeakKeyDictionary()


def _structural(kernel):
    """Whether a kernel's own signature proves it reads no input.

    Outputs that are the states, or an output function that does not take
    the inputs, cannot read them: there is nothing to probe.
    """
    if kernel.output_and_update is not None:
        return False
    return kernel.output is None or not kernel.feedthrough


def _quoted(names):
    return ', '.join(f"'{n}'" for n in names)


def _probe_block(sys, x, params, t0):
    """Raise FeedthroughError if `sys` reads inputs it declares it does not.

    Outputs are grouped by the inputs their declaration says they do not
    read; for each group the output function is evaluated with zero
    inputs and with those inputs set to other values (0.5 to 1.5); an
    output of the group that differs reads them.  A block whose output
    function raises on these inputs is not judged.
    """
    own = declaration(sys)
    _, outfcn = python_control_functions(sys)
    if outfcn is None or own.feedthrough.all() or sys.ninputs == 0:
        return
    memo = None
    if own.kernel is not None:
        if _structural(own.kernel):
            return
        memo = (x.tobytes(), own.pack(params), float(t0))
        if memo in _probed.get(sys, ()):
            return
    unread = ~own.feedthrough
    groups = {}
    for j in range(sys.noutputs):
        if unread[j].any():
            groups.setdefault(tuple(np.flatnonzero(unread[j])), []).append(j)
    zero = np.zeros(sys.ninputs)
    values = np.linspace(0.5, 1.5, sys.ninputs)
    try:
        with np.errstate(all='ignore'):
            base = np.asarray(outfcn(t0, x.copy(), zero.copy(), params),
                              dtype=float).reshape(-1)
            for inputs, outputs in groups.items():
                moved = zero.copy()
                moved[list(inputs)] = values[list(inputs)]
                other = np.asarray(outfcn(t0, x.copy(), moved, params),
                                   dtype=float).reshape(-1)
                changed = [j for j in outputs if not np.array_equal(
                    base[j], other[j], equal_nan=True)]
                if changed:
                    break
            else:
                if memo is not None:
                    _probed.setdefault(sys, set()).add(memo)
                return
    except Exception:       # cannot be evaluated there: not judged
        return
    out_names = [sys.output_labels[j] for j in changed]
    in_names = [sys.input_labels[k] for k in inputs]
    example = {name: list(sys.input_labels) for name in out_names}
    raise FeedthroughError(
        f"block '{sys.name}' is declared without feedthrough from inputs "
        f"{_quoted(in_names)} to outputs {_quoted(out_names)}, but those "
        f"outputs changed with those inputs (at t = {t0:g}, its initial "
        "state and the run's parameters): declare the inputs each output "
        f"reads, e.g. blocks.Block(..., feedthrough={example!r}), or "
        "feedthrough=True", sys.name)


def probe_blocks(loop, x0, dicts, t0=0.0):
    """`probe_feedthrough` with each block's parameter dict given."""
    x0 = np.asarray(x0, dtype=float).reshape(-1)
    for sys, offset, params in zip(loop.syslist, loop.state_offset, dicts,
                                   strict=True):
        _probe_block(sys, x0[offset:offset + sys.nstates], params, t0)


def probe_feedthrough(loop, x0, params=None, t0=0.0):
    """Check the blocks' declared feedthrough at the start of a run.

    Each block of `loop` with an output function that its declaration
    (`blocks.declaration(block).feedthrough`, per output and input) says
    does not read some of its inputs is evaluated at its initial state,
    with the run's parameters, once with zero inputs and once with those
    inputs set to other values.  The numpy path calls this at the start of
    every simulation; `systems.simulate` may call it for any loop.

    Parameters
    ----------
    loop : InterconnectedSystem
        The loop (its top-level blocks are probed).
    x0 : array_like
        The loop's initial state (nstates,).
    params : dict, optional
        The run's parameter overrides (python-control's flat merge:
        ``{**block.params, **loop.params, **params}`` for each block).
    t0 : float, optional
        The initial time.

    Raises
    ------
    systems.errors.FeedthroughError
        For the first block whose outputs change with inputs it declares
        it does not read; names the block (attribute ``block``), the
        signals, and how to declare it.
    """
    probe_blocks(loop, x0, merged(loop, params), t0)
