"""The evaluation order of a loop's blocks, and its cycles.

Ordering is by block, not by signal (each block is evaluated once per
right-hand side, and a fused kernel gives its outputs and its derivative
in one call, which needs all its inputs final): a block whose declaration
says that
no output reads any input (outputs from its states alone) is evaluated
first; a block with feedthrough on some output is evaluated, once, after
every block whose outputs it reads.  Where blocks with feedthrough read
each other's outputs in a cycle (with python-control's conservative
reading, any plain output function has feedthrough: a vehicle whose
output function returns its state closes a cycle with its controller),
the blocks of that cycle form one `Stage` with ``cycle`` True, evaluated
as python-control evaluates the whole loop: fixed-point sweeps over those
blocks, at most ``sweeps`` of them, until their inputs repeat exactly;
otherwise the loop has no consistent signals there (an algebraic loop).
A cycle of blocks need not be one of signals (a block whose output from
its state feeds a block that feeds another of its outputs): its sweeps
then settle within as many sweeps as the chain is long, and
`graph.feedthrough_cycles` (signal by signal) does not list it.  Ties are
broken by the interconnect's block order.
"""

from typing import NamedTuple

import numpy as np

__all__ = ['Stage', 'stages', 'needed']


class Stage(NamedTuple):
    """A step of the evaluation order.

    Attributes
    ----------
    blocks : tuple of int
        Block indices: one block, or the blocks of a cycle.
    cycle : bool
        True for a cycle of feedthrough blocks, evaluated by fixed-point
        sweeps over its blocks (python-control's way).
    """

    blocks: tuple
    cycle: bool


def _reach(slices):
    """``reach[i, j]``: block i's outputs depend on block j's, at once.

    Through chains of blocks with feedthrough only (a block without
    feedthrough stops a chain: its outputs come from its states).
    """
    n = len(slices)
    reach = np.zeros((n, n), dtype=bool)
    for b in slices:
        if b.feedthrough:
            for j in b.reads:
                if slices[j].feedthrough:
                    reach[b.index, j] = True
    while True:
        wider = reach | (reach.astype(int) @ reach.astype(int) > 0)
        if np.array_equal(wider, reach):
            return reach
        reach = wider


def stages(slices):
    """The evaluation order: blocks without feedthrough, then the rest.

    Kahn's algorithm on the cycles (strongly connected sets) of the
    feedthrough graph, the lowest block index first among those ready.
    """
    reach = _reach(slices)
    stages = [Stage((b.index,), False) for b in slices if not b.feedthrough]
    groups, seen = [], set()
    for b in slices:
        if not b.feedthrough or b.index in seen:
            continue
        members = tuple(j for j in range(len(slices))
                        if j == b.index or (reach[b.index, j]
                                            and reach[j, b.index]))
        seen.update(members)
        groups.append(Stage(members, len(members) > 1
                            or bool(reach[b.index, b.index])))
    waiting = {g.blocks: {j for i in g.blocks for j in slices[i].reads
                          if slices[j].feedthrough and j not in g.blocks}
               for g in groups}
    by_blocks = {g.blocks: g for g in groups}
    while waiting:
        ready = min(key for key, deps in waiting.items() if not deps)
        stages.append(by_blocks[ready])
        del waiting[ready]
        for deps in waiting.values():
            deps.difference_update(ready)
    return stages


def needed(slices):
    """Blocks whose outputs an update reads, directly or via feedthrough."""
    needed, stack = set(), [b.index for b in slices if b.nstates]
    while stack:
        for j in slices[stack.pop()].reads:
            if j not in needed:
                needed.add(j)
                if slices[j].feedthrough:
                    stack.append(j)
    return [b.index in needed for b in slices]
