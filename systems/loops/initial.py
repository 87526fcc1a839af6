"""A loop's initial state: states by label and the adaptive law's estimates.

`initial_state` gives the state vector that `simulate` starts from, so
that ``ct.input_output_response(loop, timepts, v,
systems.initial_state(loop, estimates))`` starts where ``simulate(loop,
timepts, v, estimates=estimates)`` does.
"""

from collections.abc import Mapping

import control as ct
import numpy as np

import blocks
from blocks.checks import check_finite, check_nonzero
from systems.errors import UnknownNameError
from systems.loops.parameters import NOMINAL_ESTIMATES

__all__ = ['initial_state', 'takes_estimates', 'estimates_dict',
           'ESTIMATE_KEYS']

#: Keys of the initial estimates, in the order of the law's states.
ESTIMATE_KEYS = ('a1', 'a2', 'b0', 'p')


def _law_state_offset(loop):
    """Index of ``a1_hat`` in the loop's state vector, or None (a sampled
    law's estimates are its law's states, the first of its states)."""
    if not isinstance(loop, ct.InterconnectedSystem):
        return None
    for block, offset in zip(loop.syslist, loop.state_offset, strict=True):
        law = blocks.declaration(block).law
        own = list(block.state_labels)[:law.nstates] if law is not None \
            else list(block.state_labels)
        if own == blocks.ESTIMATE_SIGNALS:
            return offset
    return None


def takes_estimates(loop):
    """Whether `loop` has an adaptive law, whose initial estimates are set."""
    return _law_state_offset(loop) is not None


def _by_label(loop, initial_state):
    """The states given by label, checked: known labels, finite values."""
    if initial_state is None:
        return {}
    if not isinstance(initial_state, dict):
        raise TypeError(f"initial_state must be a dict of values by state "
                        f"label (e.g. {{'arm_theta': 0.3}}), got "
                        f"{initial_state!r:.60}")
    unknown = sorted(set(initial_state) - set(loop.state_labels))
    if unknown:
        raise UnknownNameError('state', unknown, loop.state_labels)
    return {label: check_finite(f'initial_state[{label!r}]', value)
            for label, value in initial_state.items()}


def estimates_dict(estimates):
    """`estimates` as a dict (None: empty), or a TypeError naming it."""
    if estimates is None:
        return {}
    if not isinstance(estimates, Mapping):
        raise TypeError(
            f"estimates must be a dict of initial estimates by name (keys "
            f"{', '.join(ESTIMATE_KEYS)}, e.g. {{'a1': 0.14, 'a2': 17.8, "
            f"'b0': 7.8}}), got {type(estimates).__name__} "
            f"{estimates!r:.60}")
    return dict(estimates)


def _estimates(loop, estimates):
    """The initial estimates, checked, with p = 1/b0 unless given."""
    estimates = estimates_dict(estimates)
    unknown = sorted(set(estimates) - set(ESTIMATE_KEYS))
    if unknown:
        raise UnknownNameError('estimate', unknown, ESTIMATE_KEYS)
    estimates = {key: check_finite(f'estimates[{key!r}]', value)
                 for key, value in estimates.items()}
    # Nothing in the law divides by b0_hat: an estimate starting at zero
    # is fine once p_hat (the estimate of 1/b0) is given; its default
    # 1/b0 needs b0 nonzero.
    if 'b0' in estimates and 'p' not in estimates:
        estimates['p'] = 1 / check_nonzero(
            "estimates['b0']", estimates['b0'],
            ": p defaults to 1/b0 (give estimates['p'] to start b0 at 0)")
    return estimates


def initial_state(loop, estimates=None, initial_state=None):
    """The state vector a simulation of `loop` starts from.

    Parameters
    ----------
    loop : InterconnectedSystem
        A loop from `adaptive_loop`, `pid_loop` or `closed_loop`.
    estimates : dict, optional
        Initial estimates of the adaptive law with any of the keys ``a1,
        a2, b0, p``.  Missing ones default to the nominal model's values
        (`NOMINAL_ESTIMATES`), except ``p`` which defaults to ``1/b0`` of
        a given ``b0``.  ``b0`` may start at 0 only with ``p`` given
        (nothing in the law divides by ``b0_hat``; ``1/b0`` needs it
        nonzero).
    initial_state : dict, optional
        Initial values by the loop's state labels (e.g. ``'arm_theta'``);
        all other states start at zero (the estimates at `estimates`).  An
        estimate given here by label (``'adaptive_law_a1_hat'``) takes
        precedence over `estimates`.

    Returns
    -------
    ndarray, shape (loop.nstates,)

    Raises
    ------
    UnknownNameError
        For a state label or an estimate key the loop does not have.
    ValueError
        For a value that is not finite, ``b0 == 0`` without ``p``, or
        estimates given to a loop without an adaptive law.
    TypeError
        For a value that is not a real number, or `estimates` or
        `initial_state` that is not a dict.
    """
    estimates = estimates_dict(estimates)
    given = _by_label(loop, initial_state)
    x0 = np.zeros(loop.nstates)
    for label, value in given.items():
        x0[loop.state_labels.index(label)] = value
    offset = _law_state_offset(loop)
    if offset is None:
        if estimates:
            raise ValueError(f"loop '{loop.name}' has no adaptive law: "
                             "it takes no initial estimates")
        return x0
    estimates = _estimates(loop, estimates)
    for k, key in enumerate(ESTIMATE_KEYS):
        if loop.state_labels[offset + k] not in given:
            x0[offset + k] = estimates.get(key, NOMINAL_ESTIMATES[key])
    return x0
