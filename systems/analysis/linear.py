"""python-control's linear tools on the loops: rest points, loop gains.

A loop of this toolbox is nonlinear, but at rest at an angle ``theta0``
(set-point ``v = theta0``, the arm still, every state constant) it has a
linearization, and python-control's tools apply to it:

    >>> L = systems.loop_gain(systems.pid_loop(), 'i_ref')
    >>> ct.margin(L), ct.bode_plot(L)
    >>> ct.step_info(systems.linearize_loop(systems.pid_loop())['theta', 'v'])

`rest_point` finds the state at rest, `linearize_loop` linearizes the
closed loop there (input ``v``, the loop's outputs; names kept), and
`loop_gain` opens the loop at a named signal and returns the loop gain
there in python-control's sign convention: the loop closes with negative
feedback, ``s = -L s``, so ``ct.margin(L)``, ``ct.nyquist_plot(L)`` and
``ct.feedback(L, 1)`` mean what they do for a plant and controller in
series.  Blocks that only observe the loop (outputs nothing in it reads:
the adaptive loop's monitor) are left out: they change nothing in its
dynamics, and a pure integral such as the monitor's has no rest value.

An adaptive loop has two linearizations at rest.  By default its four
estimates are states like any other: their update law integrates the
tracking errors, so they are integrators at s = 0 (and ``ct.step_info``
of ``linearize_loop(...)['theta', 'v']`` finds no final value: nan and
inf).  With ``hold_estimates=True`` they are held at their rest values,
as constants of the law: the linear loop of a controller with those
parameters fixed, which is what a linear design would have, and which
``ct.step_info`` measures.  Either describes small deviations from rest
only; neither promises anything about a set-point move of the nonlinear
loop, during which the estimates move and the arm crosses the gravity
curve.
"""

from typing import NamedTuple

import control as ct
import numpy as np
from scipy.optimize import root

import blocks
from systems.errors import UnknownNameError
from systems.loops.checks import validate_params
from systems.loops.initial import initial_state

__all__ = ['rest_point', 'linearize_loop', 'loop_gain', 'RestPoint',
           'REST_TOLERANCE']

#: Largest state derivative accepted at a rest point (scaled by the size
#: of the states): what the root finder must reach.
REST_TOLERANCE = 1e-9


class RestPoint(NamedTuple):
    """A loop at rest.

    Attributes
    ----------
    system : InterconnectedSystem
        The loop without its observing blocks (see `linearize_loop`).
    states : ndarray
        The state at rest, in the order of ``system.state_labels``.
    v : float
        The set-point [rad], equal to the rest angle.
    """

    system: object
    states: np.ndarray
    v: float


def _acting_blocks(loop):
    """The loop's blocks without those whose outputs nothing reads."""
    kept = list(loop.syslist)
    while True:
        read = {label for block in kept for label in block.input_labels}
        acting = [block for block in kept
                  if read & set(block.output_labels)]
        if len(acting) == len(kept):
            return kept
        kept = acting


def _outputs_of(parts, wanted):
    produced = {label for block in parts for label in block.output_labels}
    return [label for label in wanted if label in produced]


def rest_point(loop, theta0=0.0, *, estimates=None, params=None):
    """The state in which the loop rests at the angle `theta0`.

    The set-point is ``v = theta0`` and every state derivative is zero
    (`scipy.optimize.root` on the loop's right-hand side).  The adaptive
    law's estimates rest wherever they are: they are held at `estimates`,
    and the other states solved for.

    Parameters
    ----------
    loop : InterconnectedSystem
        A loop of `systems.closed_loop` (any of the toolbox's loops).
    theta0 : float, optional
        The rest angle [rad].
    estimates : dict, optional
        For a loop with an adaptive law: its estimates, as for
        `systems.simulate` (default the nominal model's).  An adaptive
        loop rests at `theta0` only where its estimates hold the arm
        there (the nominal ones do, for the nominal plant).
    params : dict, optional
        Parameter overrides, as for `systems.simulate`.

    Returns
    -------
    RestPoint

    Raises
    ------
    ValueError
        When no rest state is found, or the loop rests at another angle
        (a loop without integral action), with the angle and the residual.
    """
    params = dict(params or {})
    validate_params(loop, params)
    system = ct.interconnect(
        _acting_blocks(loop), inputs=['v'],
        outputs=_outputs_of(_acting_blocks(loop), loop.output_labels),
        params={}, name=loop.name)
    start = dict(zip(loop.state_labels, initial_state(loop, estimates),
                     strict=True))
    x = np.array([start[label] for label in system.state_labels])
    # The estimates: the states of the block whose states they are (the
    # adaptive law), as systems.simulate finds them.
    held = _estimate_states(system)
    free = np.array([label not in held for label in system.state_labels],
                    dtype=bool)

    def residual(z):
        x[free] = z
        return np.asarray(system.dynamics(0.0, x, [theta0], params))[free]

    solution = root(residual, x[free], method='hybr',
                    options={'xtol': 1e-14})
    x[free] = solution.x
    scale = 1.0 + np.max(np.abs(x))
    worst = float(np.max(np.abs(residual(solution.x)), initial=0.0))
    if not np.isfinite(worst) or worst > REST_TOLERANCE * scale:
        raise ValueError(
            f"loop '{loop.name}' has no rest state at theta0 = {theta0} rad "
            f"(largest derivative {worst:.3g} after {solution.nfev} "
            f"evaluations: {solution.message}); for an adaptive loop give "
            "estimates that hold the arm there, e.g. the true values")
    angle = float(np.asarray(system.output(0.0, x, [theta0], params))[
        system.output_labels.index('theta')])
    if abs(angle - theta0) > 1e-6 * (1 + abs(theta0)):
        raise ValueError(f"loop '{loop.name}' rests at theta = {angle:.6g} "
                         f"rad for v = {theta0}, not at theta0: it has no "
                         "integral action")
    return RestPoint(system, x.copy(), float(theta0))


def _estimate_states(system):
    """Labels of the adaptive law's estimate states in `system`."""
    return {f'{block.name}_{state}' for block in system.syslist
            if list(block.state_labels) == list(blocks.ESTIMATE_SIGNALS)
            for state in block.state_labels}


def _without_states(sys, drop, name):
    """`sys` with the states `drop` removed (held at their rest value)."""
    keep = [j for j, label in enumerate(sys.state_labels)
            if label not in drop]
    return ct.ss(sys.A[np.ix_(keep, keep)], sys.B[keep], sys.C[:, keep],
                 sys.D, inputs=sys.input_labels, outputs=sys.output_labels,
                 states=[sys.state_labels[j] for j in keep], name=name)


def linearize_loop(loop, theta0=0.0, *, estimates=None, params=None,
                   hold_estimates=False):
    """The closed loop linearized at rest at `theta0`.

    Parameters
    ----------
    loop, theta0, estimates, params
        As for `rest_point`.
    hold_estimates : bool, optional
        False (default): the linearization of the whole loop, the adaptive
        law's estimates among its states; they are integrators at s = 0
        (poles at 0), so the set-point has no steady-state response and
        ``ct.step_info`` gives nan and inf.  True: the estimates held at
        their rest values (the law with fixed parameters) and left out of
        the states; the outputs that are the estimates then stay at 0
        (zero rows of ``C``).  Loops without an adaptive law are the same
        either way.

    Returns
    -------
    StateSpace
        Input ``v``, the loop's outputs (those of its acting blocks) and
        states by name (``ct.linearize(..., copy_names=True)``), so that
        ``sys['theta', 'v']`` is the linear response of the angle to the
        set-point, for ``ct.step_info`` or ``ct.bode_plot``.  It describes
        small deviations from rest, not a set-point move of the nonlinear
        loop (see the module's docstring).
    """
    rest = rest_point(loop, theta0, estimates=estimates, params=params)
    name = f'{loop.name}_linearized'
    linear = ct.linearize(rest.system, rest.states, [rest.v],
                          params=dict(params or {}), copy_names=True,
                          name=name)
    if not hold_estimates:
        return linear
    return _without_states(linear, _estimate_states(rest.system),
                           f'{name}_estimates_held')


def loop_gain(loop, at='i_ref', theta0=0.0, *, estimates=None, params=None,
              hold_estimates=False):
    """The loop gain at a named signal, at rest at `theta0`.

    The loop is cut at `at`: every block that reads it reads an injected
    signal instead, and the signal its producer computes comes back round
    the loop.  Linearized at rest, the return is ``G`` times the
    injection; python-control's tools (``margin``, ``nyquist_plot``,
    ``feedback``) assume a negative-feedback loop, so the loop gain is
    ``L = -G`` and the loop closes as ``s = -L s``.  For the PID loop cut
    at ``i_ref``, ``L = C P``: the PID ``C(s)`` (from ``-theta`` to
    ``i_ref``) after the plant ``P(s)`` (current loop, motor and arm,
    from ``i_ref`` to ``theta``).

    Parameters
    ----------
    loop : InterconnectedSystem
        A loop of the toolbox.
    at : str, optional
        The signal to cut: ``'i_ref'`` (the current command, the plant's
        input; default) or ``'theta'`` (the angle), or any signal that one
        block of the loop outputs and others read.
    theta0, estimates, params
        As for `rest_point`.
    hold_estimates : bool, optional
        False (default): the estimates are states of the loop gain where
        the cut signal's return depends on them (at ``theta0 = 1`` with
        the nominal model, for instance, where their integrators lower the
        gain margin).  True: they are held at their rest values, the loop
        gain of the law with fixed parameters (see `linearize_loop`).

    Returns
    -------
    StateSpace
        SISO, input and output both named `at`, states named as in the
        loop.  States off the loop are dropped (the reference model's),
        and so are states the return does not see at this rest point (no
        path of nonzero entries of ``A`` from them to ``C``): dropping
        them leaves the transfer function exactly as it is.  At
        ``theta0 = 0`` the adaptive law's estimates are such states (its
        output does not depend on them to first order there).  Kept,
        they would put a factor ``s**4`` into the numerator and the
        denominator of the transfer function that ``ct.margin`` makes
        of ``L``, which evaluates to 0/0 at ``w = 0`` where it looks
        for phase crossovers (``stability_margins`` in
        ``control/margins.py``): the margins come out right, but numpy
        warns "invalid value encountered in less_equal".

    Raises
    ------
    UnknownNameError
        When no acting block outputs `at`, listing the signals it can be.
    ValueError
        When more than one block outputs it, or nothing reads it.
    """
    rest = rest_point(loop, theta0, estimates=estimates, params=params)
    parts = list(rest.system.syslist)
    producers = [k for k, block in enumerate(parts)
                 if at in block.output_labels]
    readers = [block for block in parts if at in block.input_labels]
    if not producers:
        signals = sorted({label for block in parts
                          for label in block.output_labels
                          if any(label in other.input_labels
                                 for other in parts)})
        raise UnknownNameError('signal to cut', [at], signals)
    if len(producers) > 1 or not readers:
        raise ValueError(f"signal {at!r} must be the output of one block "
                         f"and read by others to cut the loop there")
    k, = producers
    returned = f'{at}_returned'
    producer = parts[k].copy(name=parts[k].name)
    producer.set_outputs([returned if label == at else label
                          for label in parts[k].output_labels])
    parts[k] = producer
    others = [label for label in rest.system.output_labels if label != at]
    opened = ct.interconnect(parts, inputs=['v', at],
                             outputs=[returned, *others], params={},
                             name=f'{loop.name}_cut_at_{at}')
    params = dict(params or {})
    value = float(opened.output(0.0, rest.states, [rest.v, 0.0],
                                params)[0])
    again = float(opened.output(0.0, rest.states, [rest.v, value],
                                params)[0])
    if abs(again - value) > 1e-9 * (1 + abs(value)):
        raise ValueError(f"signal {at!r} reads itself through blocks with "
                         "feedthrough (an algebraic loop): cut the loop at a "
                         "signal with dynamics in between")
    linear = ct.linearize(opened, rest.states, [rest.v, value],
                          params=params, copy_names=True)
    G = linear[returned, at]
    # The states of blocks off the loop (the reference model, which only
    # feeds it) are neither reached by the cut nor seen at its return:
    # dropped, exactly, so that feedback(L, 1) has the loop's poles only.
    on_loop = _on_loop(parts, parts[k], readers)
    kept = {f'{block.name}_{state}' for block in parts
            if block.name in on_loop for state in block.state_labels}
    if hold_estimates:
        kept -= _estimate_states(rest.system)
    keep = [j for j, label in enumerate(linear.state_labels)
            if label in kept]
    keep = [keep[j] for j in _seen(G.A[np.ix_(keep, keep)], G.C[:, keep])]
    return ct.ss(G.A[np.ix_(keep, keep)], G.B[keep], -G.C[:, keep], -G.D,
                 inputs=[at], outputs=[at],
                 states=[linear.state_labels[j] for j in keep],
                 name=f'loop_gain_{at}_{loop.name}')


def _seen(A, C):
    """Indices of the states that the output sees through nonzero entries.

    A state is seen if the output reads it (a nonzero entry of ``C``) or
    a seen state's derivative does (a nonzero entry of ``A``); the others
    never reach the output, whatever their values.
    """
    seen = set(np.flatnonzero(np.any(C != 0, axis=0)))
    todo = list(seen)
    while todo:
        row = todo.pop()
        for j in np.flatnonzero(A[row] != 0):
            if j not in seen:
                seen.add(j)
                todo.append(j)
    return sorted(int(j) for j in seen)


def _on_loop(parts, producer, readers):
    """Names of the blocks on a path from the readers to the producer."""
    def reach(start, forward):
        seen, todo = set(), list(start)
        while todo:
            block = todo.pop()
            if block.name in seen:
                continue
            seen.add(block.name)
            for other in parts:
                sends, gets = (block, other) if forward else (other, block)
                if set(sends.output_labels) & set(gets.input_labels):
                    todo.append(other)
        return seen
    return reach(readers, True) & reach([producer], False)
