"""A loop's sampled blocks and the order they run in at an instant.

At a sample instant every sampled block due gives its new outputs, then
computes its next state from its inputs as they then are (all outputs of
the instant written).  A block whose outputs read its inputs (its law's
feedthrough, without a computation delay) gives them after the blocks
whose outputs its inputs read (directly, or through blocks with direct
feedthrough), and sees their new outputs, as one program computes a
reference first and the command from it.  Such blocks that read each
other at the same instant have no order: refused, naming them.
"""

from typing import NamedTuple

from systems.errors import AlgebraicLoopError

__all__ = ['Sampled', 'sampled_blocks']


class Sampled(NamedTuple):
    """A sampled block of a diagram.

    Attributes
    ----------
    block : BlockSlice
    sampling : blocks.discrete.Sampling
    law : blocks.discrete.Law
    nlaw : int
        Its law's states (the first of its states); then its held
        outputs, then (with a delay) the outputs waiting.
    """

    block: object
    sampling: object
    law: object
    nlaw: int


def _producers(diagram):
    """Signal index -> (block index, output row) of the block giving it."""
    found = {}
    for b in diagram.blocks:
        for row, k in enumerate(range(b.outputs.start, b.outputs.stop)):
            found[k] = (b.index, row)
    return found


def _sources(diagram, b, producers, memo):
    """The sampled blocks whose outputs reach block b's inputs at the same
    instant (through blocks with direct feedthrough)."""
    found = set()
    for row in b.inputs.terms:
        for k, _ in row:
            if k not in producers:           # a loop input, the zero signal
                continue
            index, output = producers[k]
            source = diagram.blocks[index]
            if source.declaration.sampling is not None:
                found.add(index)
                continue
            key = (index, output)
            if key not in memo:
                memo[key] = set()            # a cycle reads nothing new
                reads = source.declaration.feedthrough[output]
                rows = [r for r, read in zip(source.inputs.terms, reads,
                                             strict=True) if read]
                memo[key] = _sources(diagram, _Reader(_Terms(tuple(rows))),
                                     producers, memo)
            found |= memo[key]
    return found


class _Terms(NamedTuple):
    terms: tuple


class _Reader(NamedTuple):
    """Rows of a block's input gathers, read as a block's inputs."""

    inputs: _Terms


def sampled_blocks(diagram):
    """The diagram's sampled blocks, in the order they run at an instant.

    Raises
    ------
    AlgebraicLoopError
        For sampled blocks that read each other's outputs at the same
        instant, naming them.
    """
    sampled = {b.index: b for b in diagram.blocks
               if b.declaration.sampling is not None}
    if not sampled:
        return ()
    producers, memo = _producers(diagram), {}
    after = {i: _sources(diagram, b, producers, memo) - {i}
             if b.declaration.law.feedthrough
             and not b.declaration.sampling.delay else set()
             for i, b in sampled.items()}
    order, done = [], set()
    while len(order) < len(sampled):
        ready = [i for i in sampled if i not in done and after[i] <= done]
        if not ready:
            names = [sampled[i].name for i in sampled if i not in done]
            raise AlgebraicLoopError(
                f"the sampled blocks {', '.join(map(repr, names))} read each "
                "other's outputs at the same sample instant, their outputs "
                "reading their inputs, so none can give its outputs first: "
                "make them one block, or give one a computation delay "
                "(blocks.sampled(..., delay=True))", names)
        for i in ready:
            order.append(i)
            done.add(i)
    return tuple(Sampled(sampled[i], sampled[i].declaration.sampling,
                         sampled[i].declaration.law,
                         sampled[i].declaration.law.nstates) for i in order)
