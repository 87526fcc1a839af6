"""Ideal current source: the design's assumption that i follows i_ref."""

import control as ct

__all__ = ['ideal_current_source']


def _pass_through(t, x, u, params):
    return u


def ideal_current_source(*, name='ideal_current'):
    """Static block ``i = i_ref``: a current loop of infinite bandwidth.

    Put in place of the motor and its PI current loop, it realises the
    assumption under which the adaptive law was designed (the arm is driven
    by the command u_c itself), and under which the Lyapunov identity of
    the design holds exactly.

    Returns
    -------
    NonlinearIOSystem
        Input ``i_ref`` [A]; output ``i`` [A]; no states, no parameters.
    """
    return ct.nlsys(None, _pass_through, inputs=['i_ref'],
                    outputs=['i'], name=name)
