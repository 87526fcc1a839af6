"""Block parameters as python-control builds them, packed for evaluation.

python-control gives each block ``{**block.params, **loop.params,
**params}`` (`InterconnectedSystem._update_params`: the block's own
values, updated with the interconnect's, updated with the simulation's);
`merged` builds exactly that.  A block with a kernel gets its parameters
as the kernel's scalar arguments, packed once per run
(`blocks.Declaration.pack`); a plain block gets its dict.

Over columns (variants integrated together, or a variant over time
points), `Columns` holds one block's parameters for every column: each
packed scalar that differs between variants becomes an array with one
entry per column (the variant axis is the last axis of every signal, and
a kernel's arguments are scalars, so a batch of three variants of a 3x3
gain is nine arrays of three entries, never one 3-vector); a plain block
gets its variants' dicts, shared where they are all the same.
"""

from typing import NamedTuple

import numpy as np

__all__ = ['merged', 'packed', 'Columns', 'columns_of']


def merged(loop, params=None):
    """Each block's parameter dict, as python-control builds it."""
    shared = {**loop.params, **(params or {})}
    return [{**sys.params, **shared} for sys in loop.syslist]


def packed(diagram, dicts):
    """Per block: the kernel's packed scalars, else the dict itself."""
    return [b.declaration.pack(p) if b.declaration.kernel is not None else p
            for b, p in zip(diagram.blocks, dicts, strict=True)]


def _same(a, b):
    if a is b:
        return True
    try:
        return np.shape(a) == np.shape(b) and bool(np.array_equal(a, b))
    except (TypeError, ValueError):
        return False


class Columns(NamedTuple):
    """One block's parameters over the columns of an evaluation.

    Column ``c`` belongs to variant ``c // repeat``.

    Attributes
    ----------
    kernel : tuple or None
        For a kernel block: its packed scalars, each a 0-d array (the same
        in every variant: numpy multiplies an array by a 0-d array in
        about half the time it takes with a Python float, which it
        converts on every operation) or an array with one entry per
        column.
    dicts : tuple of dict
        Each variant's dict (python-control's).
    shared : dict or None
        The one dict where every variant has the same values, else None
        (a plain block is then evaluated column by column: it cannot tell
        a variant axis from a parameter's own shape).
    repeat : int
        Columns per variant.
    """

    kernel: tuple
    dicts: tuple
    shared: dict
    repeat: int

    def column(self, k):
        """The dict of column k."""
        return self.dicts[k // self.repeat]

    def widened(self, repeat):
        """The same variants, each over `repeat` times as many columns."""
        kernel = self.kernel
        if kernel is not None:
            kernel = tuple(np.repeat(v, repeat) if np.ndim(v) else v
                           for v in kernel)
        return Columns(kernel, self.dicts, self.shared, self.repeat * repeat)


def columns_of(diagram, variants, repeat=1):
    """Per block, its `Columns` for `variants` (each a list of dicts).

    Parameters
    ----------
    diagram : Diagram
    variants : sequence of list of dict
        For each variant, every block's dict (`merged`).
    repeat : int, optional
        Columns per variant.
    """
    result = []
    for b in diagram.blocks:
        dicts = tuple(v[b.index] for v in variants)
        first = dicts[0]
        shared = first if all(
            d.keys() == first.keys() and all(_same(first[k], d[k])
                                             for k in first)
            for d in dicts[1:]) else None
        kernel = None
        if b.declaration.kernel is not None:
            slots = zip(*(b.declaration.pack(d) for d in dicts), strict=True)
            kernel = tuple(
                np.array(values[0]) if all(v == values[0] for v in values[1:])
                else np.repeat(np.array(values, dtype=float), repeat)
                for values in slots)
        result.append(Columns(kernel, dicts, shared, repeat))
    return result
