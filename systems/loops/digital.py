"""Digital controllers: a loop's controller blocks and its reference
model sampled at one period (`blocks.sampled`), and the computation delay.

A digital controller reads its inputs at the sample instants, computes,
and holds its outputs until the next instant; with a computation delay
of one period its command waits one more period (`computation_delay`),
while its other outputs (the law's filter corrections, its estimates)
go on within the sample, as in a program that writes its command at the
next tick.
"""

import control as ct
import numpy as np

import blocks

__all__ = ['digital_blocks', 'computation_delay']


def digital_blocks(controller, reference, digital):
    """The controller's blocks and the reference model sampled as
    `digital` says (`blocks.Digital`), with a `computation_delay` block
    on the command where it asks for a delay."""
    digital = blocks.Digital.of(digital)

    def made(block):
        if blocks.is_sampled(block):
            return [block]
        out = blocks.sampled(block, digital.period, method=digital.method,
                             phase=digital.phase)
        return out if isinstance(out, list) else [out]

    sampled = [b for block in controller for b in made(block)]
    if digital.delay:
        sampled = [_commanding(b) for b in sampled] + [
            computation_delay(digital.period, digital.phase)]
    return sampled, made(reference)


def _commanding(block):
    """`block` with its output ``i_ref`` renamed ``i_ref_computed``, and
    the state that holds it (a copy; any other block as it is)."""
    if 'i_ref' not in block.output_labels:
        return block
    renamed = block.copy(name=block.name, use_prefix_suffix=False)
    renamed.set_outputs(['i_ref_computed' if y == 'i_ref' else y
                         for y in block.output_labels])
    renamed.set_states(['i_ref_computed_held' if x == 'i_ref_held' else x
                        for x in block.state_labels])
    return renamed


def computation_delay(period, phase=0.0, name='computation_delay'):
    """A computation delay of one sample period on the current command.

    A digital controller that writes at each sample the command it
    computed at the one before: ``i_ref`` at sample k is
    ``i_ref_computed`` of sample k-1, held between samples (a sampled
    unit gain, `blocks.sampled` with ``delay=True``).  Only the command
    waits: the controller's other outputs (the law's filter corrections,
    its estimates) go on within the sample, as in a program that applies
    its command at the next tick.

    Parameters
    ----------
    period : float
        The sample period [s].
    phase : float, optional
        Offset of the first sample [s].
    name : str, optional

    Returns
    -------
    Block
        Input ``i_ref_computed``, output ``i_ref``.
    """
    gain = ct.ss(np.zeros((0, 0)), np.zeros((0, 1)), np.zeros((1, 0)),
                 [[1.0]], inputs='i_ref_computed', outputs='i_ref',
                 name=name)
    return blocks.sampled(gain, period, phase=phase, delay=True)
