"""What a failed run's error says: its likely causes, and its type.

`likely_causes` reads what the loop's blocks declare
(`blocks.declaration(b).causes`), so that an error on the PID loop names
the PID's gains, not the adaptive law's.  The other functions turn a
failure into the toolbox's typed errors (`systems.errors`), by the type
of what failed and the loop's structure, never by reading a message.
"""

import control as ct
import numpy as np

import blocks
from systems.errors import AlgebraicLoopError, SimulationError
from systems.simulation.diagram import feedthrough_cycles

__all__ = ['likely_causes', 'with_causes', 'solver_failure',
           'control_failure', 'CAUSE_KINDS']


#: Causes any loop may have, by what went wrong.
_GENERIC_CAUSES = {
    'divergence': ("parameter overrides or an initial state far from "
                   "where the loop can recover",),
    'stall': ("a block that forces tiny solver steps (a quantizing "
              "sensor, a discontinuous or very fast block): raise "
              "step_budget for a run that is slow on purpose",),
    'solver': ("a discontinuous block, or tolerances (solve_ivp_kwargs) "
               "too tight for the method",),
}


#: What can go wrong, as `likely_causes` takes it.
CAUSE_KINDS = tuple(_GENERIC_CAUSES)


def _leaves(loop):
    if isinstance(loop, ct.InterconnectedSystem):
        return blocks.leaf_blocks(loop.syslist)
    return [loop]


def likely_causes(loop, kind='divergence'):
    """The likely causes of a failure of `loop`, for an error's message.

    Parameters
    ----------
    loop : NonlinearIOSystem
    kind : {'divergence', 'stall', 'solver'}
        What went wrong: a state left its bound, the steps collapsed, or
        the solver failed.

    Returns
    -------
    tuple of str
        What its blocks declare (`blocks.Declaration.causes`), the blocks
        that declare nothing (plain python-control blocks: their
        equations), then the causes any loop may have.
    """
    causes = []
    for block in _leaves(loop):
        declared = blocks.declaration(block)
        causes += declared.causes
        if not declared.declared:
            causes.append(f"the equations of block '{block.name}' (a plain "
                          "python-control block: it declares no causes)")
    return tuple(dict.fromkeys([*causes, *_GENERIC_CAUSES[kind]]))


def with_causes(error, loop, kind):
    """`error` (a `SimulationError`) with the likely causes of `loop`."""
    if not error.causes:
        error.causes = likely_causes(loop, kind)
    return error


def solver_failure(loop, message):
    """The `SimulationError` for a solver that gave up, with its message."""
    return SimulationError(f"simulation of '{loop.name}' failed: {message}",
                           causes=likely_causes(loop, 'solver'))


def _settles(loop, t, x, u, params):
    """Whether python-control's fixed-point sweeps settle at (t, x, u)."""
    try:
        with np.errstate(all='ignore'):
            loop.output(t, x, u, params=params)
    except RuntimeError:
        return False
    return True


def control_failure(loop, error, t, x, u, params):
    """The typed error for python-control's plain `RuntimeError`.

    python-control raises one for a solver that gave up and for
    fixed-point sweeps over the blocks' outputs that do not settle (an
    algebraic loop, or a signal that is not finite: NaN never equals
    itself) alike.  Decided from the loop's structure: with a
    direct-feedthrough cycle in its blocks' declarations
    (`fast.feedthrough_cycles`), and sweeps that do not settle at the last
    state the guard saw (`t`, `x`, input `u`), it is an
    `AlgebraicLoopError` naming the cycle's blocks; otherwise a solver
    failure, with python-control's message.
    """
    cycles = feedthrough_cycles(loop)
    if cycles and not _settles(loop, t, x, u, params):
        names = [name for cycle in cycles for name in cycle]
        return AlgebraicLoopError(
            f"signals of '{loop.name}' have no consistent values at t = "
            f"{t:.4g} s: python-control's fixed-point sweeps over the "
            f"cycle of direct-feedthrough blocks "
            f"{', '.join(map(repr, names))} do not settle ({error}); break "
            "the cycle with a block that has states, or declare the "
            "feedthrough a block lacks (blocks.Block(..., feedthrough=...))",
            names, causes=likely_causes(loop, 'solver'))
    why = ('its sweeps settle at the last step' if cycles else
           'its blocks form no direct-feedthrough cycle')
    return SimulationError(
        f"simulation of '{loop.name}' failed: {error} (python-control's "
        f"words; {why}, so it is no algebraic loop: the solver gave up, or "
        "a signal became non-finite (NaN), which python-control reports "
        "as an algebraic loop)", causes=likely_causes(loop, 'solver'))
