"""Ideal current source: the design's assumption that i follows i_ref."""

from .kernel import Kernel
from .protocol import Block

__all__ = ['ideal_current_source', 'IDEAL_CURRENT_KERNEL']


def _pass_through(t, i_ref):
    return (i_ref,)


#: ``i = i_ref``: a static block with feedthrough.
IDEAL_CURRENT_KERNEL = Kernel(output=_pass_through)


def ideal_current_source(*, name='ideal_current'):
    """Static block ``i = i_ref``: a current loop of infinite bandwidth.

    Put in place of the motor and its PI current loop, it realises the
    assumption under which the adaptive law was designed (the arm is driven
    by the command u_c itself), and under which the Lyapunov identity of
    the design holds exactly.

    Returns
    -------
    Block
        Input ``i_ref`` [A]; output ``i`` [A] (direct feedthrough); no
        states, no parameters.
    """
    return Block(IDEAL_CURRENT_KERNEL, inputs=['i_ref'], outputs=['i'],
                 name=name)
