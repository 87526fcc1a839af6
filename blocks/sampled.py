"""Digital blocks: any block, or python-control discrete system, sampled.

`sampled` turns a continuous block into a digital one that reads its
inputs at the sample instants, runs its own equations once a sample and
holds its outputs in between (`blocks.discrete`), and a python-control
discrete-time system (``ct.c2d(...)``, ``ct.nlsys(..., dt=...)``) into the
same kind of block at its own period, so that it joins a continuous loop
(python-control refuses to interconnect two timebases).  The result is a
`blocks.Block` whose declaration carries its `Sampling` and its law; its
equations stay the original's.
"""

from typing import NamedTuple

import control as ct
import numpy as np

from .discrete import EulerLaw, LinearLaw, PlainLaw, sampling
from .protocol import Block, declaration

__all__ = ['sampled', 'METHODS', 'is_sampled', 'Digital']

#: The methods of `sampled`: for a block with a kernel or a plain
#: continuous block, 'euler' (its equations stepped once a sample) and
#: 'hold' (its equations integrated over the sample with the inputs held);
#: for a linear block, python-control's ``ct.c2d`` methods.
METHODS = ('euler', 'hold', 'zoh', 'foh', 'tustin', 'bilinear',
           'backward_diff', 'impulse', 'matched')


class Digital(NamedTuple):
    """How a loop's controller runs digitally (the loop builders'
    ``digital``): every block of the controller, and the reference model,
    `sampled` at one period.

    Attributes
    ----------
    period : float
        The sample period [s].
    method : str or None
        `sampled`'s method (None: its default for each block).
    phase : float
        Offset of the first sample [s].
    delay : bool
        A computation delay of one period on the controller's command
        only: the loop builders add a block that applies at each sample
        the command computed at the one before (the controller's other
        outputs go on within the sample).
    """

    period: float
    method: str = None
    phase: float = 0.0
    delay: bool = False

    @classmethod
    def of(cls, value):
        """A `Digital` from itself or a period (a number)."""
        if isinstance(value, cls):
            return value
        if isinstance(value, bool) or not isinstance(
                value, int | float | np.integer | np.floating):
            raise TypeError(f"digital must be a sample period [s] or a "
                            f"blocks.Digital, got {value!r:.60}")
        return cls(float(value))


def is_sampled(block):
    """Whether `block` is a sampled block (its declaration's sampling)."""
    return declaration(block).sampling is not None


def _discrete_period(system, period):
    """The period of a discrete python-control system (`period` checked
    against it where given)."""
    dt = system.dt
    if dt is True:
        raise TypeError(
            f"block '{system.name}' is discrete time without a period "
            "(dt=True): give it one (e.g. ct.c2d(sys, 0.001) or "
            "ct.nlsys(..., dt=0.001)), or blocks.sampled(block, period)")
    if period is not None and not np.isclose(period, dt, rtol=1e-12,
                                             atol=0.0):
        raise ValueError(f"block '{system.name}' is discrete with period "
                         f"{dt:g} s, not {period:g} s: sample it at its own "
                         "period (period=None)")
    return dt


def _as_state_space(system):
    if isinstance(system, ct.TransferFunction):
        return ct.ss(system, inputs=system.input_labels,
                     outputs=system.output_labels, name=system.name)
    return system


def _linear(system, law, timing, name):
    system = _as_state_space(system)
    states = list(system.state_labels)
    return Block(inputs=system.input_labels, outputs=system.output_labels,
                 states=states, params={}, name=name or system.name,
                 period=timing.period, phase=timing.phase,
                 delay=timing.delay, law=law)


def _copied(block, law, timing, name):
    own = declaration(block)
    return Block(inputs=block.input_labels, outputs=block.output_labels,
                 states=block.state_labels, params=dict(block.params),
                 name=name or block.name, rules=own.rules,
                 state_bounds=own.state_bounds, shared=own.shared,
                 construction=own.construction, causes=own.causes,
                 period=timing.period, phase=timing.phase,
                 delay=timing.delay, law=law)


def _held_inputs(block, timing, name):
    """'hold': the inputs sampled and held, the block reading them, its
    outputs sampled and held (three blocks, the middle one continuous)."""
    base = name or block.name
    held = [f'{base}_{u}_held' for u in block.input_labels]
    now = [f'{base}_{y}_now' for y in block.output_labels]
    wires = Block(inputs=block.input_labels, outputs=held, states=[],
                  params={}, name=f'{base}_sample',
                  period=timing.period, phase=timing.phase,
                  law=LinearLaw(np.zeros((0, 0)),
                                np.zeros((0, len(held))),
                                np.zeros((len(held), 0)),
                                np.eye(len(held))))
    inner = block.copy(name=f'{base}_between_samples') \
        if hasattr(block, 'copy') else block
    inner.set_inputs(held)
    inner.set_outputs(now)
    out = Block(inputs=now, outputs=block.output_labels, states=[],
                params={}, name=base, period=timing.period,
                phase=timing.phase, delay=timing.delay,
                law=LinearLaw(np.zeros((0, 0)), np.zeros((0, len(now))),
                              np.zeros((len(now), 0)), np.eye(len(now))))
    return [wires, inner, out]


def sampled(block, period=None, *, method=None, phase=0.0, delay=False,
            name=None):
    """A digital form of `block`: run once a sample, its outputs held.

    At each sample instant ``phase + k * period`` the block reads its
    inputs, computes its outputs and its next state, and holds the
    outputs until the next instant (a zero-order hold; with `delay`, the
    outputs computed at a sample are applied at the next one).  Its
    outputs read no input between samples, so a sampled block never
    closes an algebraic loop.

    Parameters
    ----------
    block : InputOutputSystem or list of them
        A `blocks.Block` with a kernel, a linear python-control system
        (``ct.ss``, ``ct.tf``), a plain ``ct.nlsys``, or a python-control
        discrete-time system (``ct.c2d(...)``, ``ct.nlsys(..., dt=T)``),
        which runs at its own period; a list: each of them (`method`
        'hold' gives three blocks for one).
    period : float, optional
        The sample period [s]; a discrete system's own by default (and
        required otherwise).
    method : str, optional
        How a continuous block becomes digital (`METHODS`): 'euler' (the
        default for a block with a kernel or a plain block: forward Euler
        of its own equations once a sample, the usual embedded
        implementation), 'hold' (its equations integrated over the sample
        with its inputs held: the block stays continuous between a sample
        and hold of its inputs and of its outputs), or for a linear block
        a method of ``ct.c2d`` ('zoh', its default: exact for inputs held
        over the sample; 'tustin', ...).
    phase : float, optional
        Offset of the first sample [s], in ``[0, period)``.
    delay : bool, optional
        A computation delay of one period on every output of the block:
        the outputs computed at a sample are applied at the next one.
    name : str, optional
        The sampled block's name (the block's own by default).

    Returns
    -------
    Block or list of Block

    Raises
    ------
    TypeError, ValueError
        For a period that is not positive and finite (``dt=True`` has
        none), a phase outside ``[0, period)``, an unknown method or one
        that does not apply to the block, a block sampled already, or a
        discrete system asked for another period than its own.
    """
    if isinstance(block, list | tuple):
        out = []
        for one in block:
            made = sampled(one, period, method=method, phase=phase,
                           delay=delay)
            out += made if isinstance(made, list) else [made]
        return out
    if not isinstance(block, ct.InputOutputSystem):
        raise TypeError(f"sampled() takes a python-control system, got "
                        f"{type(block).__name__} {block!r:.60}")
    if is_sampled(block):
        raise ValueError(f"block '{block.name}' is sampled already")
    if method is not None and method not in METHODS:
        raise ValueError(f"method must be one of {METHODS}, got {method!r}")
    if ct.isdtime(block, strict=True):
        if method is not None:
            raise ValueError(f"block '{block.name}' is discrete already: "
                             "it runs its own equations (no method)")
        timing = sampling(_discrete_period(block, period), phase, delay,
                          block.name)
        if isinstance(block, ct.StateSpace | ct.TransferFunction) and \
                not isinstance(block, ct.InterconnectedSystem):
            ss = _as_state_space(block)
            return _linear(ss, LinearLaw(*(np.asarray(m, dtype=float) for m
                                           in (ss.A, ss.B, ss.C, ss.D))),
                           timing, name)
        if isinstance(block, ct.InterconnectedSystem):
            raise TypeError(f"block '{block.name}': a discrete interconnect "
                            "cannot be sampled as one block: give its "
                            "blocks")
        return _copied(block, PlainLaw(block.updfcn, block.outfcn,
                                       block.nstates, block.noutputs,
                                       name or block.name), timing, name)
    if period is None:
        raise TypeError(f"block '{block.name}' is continuous: give the "
                        "sample period")
    timing = sampling(period, phase, delay, block.name)
    linear = isinstance(block, ct.StateSpace | ct.TransferFunction) and \
        not isinstance(block, ct.InterconnectedSystem)
    if linear:
        method = method or 'zoh'
        if method in ('euler', 'hold'):
            if method == 'hold':
                return _held_inputs(_as_state_space(block), timing, name)
            method = 'euler'
        ss = ct.c2d(_as_state_space(block), timing.period, method=method)
        return _linear(ss, LinearLaw(*(np.asarray(m, dtype=float) for m in
                                       (ss.A, ss.B, ss.C, ss.D))),
                       timing, name or block.name)
    method = method or 'euler'
    if method not in ('euler', 'hold'):
        raise ValueError(f"method {method!r} discretizes a linear block "
                         f"(ct.c2d); block '{block.name}' is not linear: "
                         "use 'euler' or 'hold'")
    if isinstance(block, ct.InterconnectedSystem):
        raise TypeError(f"block '{block.name}': sample an interconnect's "
                        "blocks, not the interconnect")
    if method == 'hold':
        return _held_inputs(block, timing, name)
    own = declaration(block)
    if own.kernel is not None:
        law = EulerLaw(own.kernel, own.kernel_params, block.nstates,
                       block.noutputs, name or block.name, timing.period)
    else:
        law = PlainLaw(block.updfcn, block.outfcn, block.nstates,
                       block.noutputs, name or block.name, timing.period)
    return _copied(block, law, timing, name)
