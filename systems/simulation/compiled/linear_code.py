"""Source text of a loop's linear blocks (``ct.ss``, ``ct.tf``, a summing
junction), for its generated module.

A linear block has no kernel, but its equations are its matrices: its
outputs ``C x + D u`` and its derivatives ``A x + B u``, written out with
the entries as constants of the text (they are the block's structure, as
the connections' gains are the loop's; python-control's parameters do
not reach them).
"""

import control as ct
import numpy as np

from systems.simulation.compiled.expressions import expression

__all__ = ['is_linear', 'linear_lines']


def is_linear(block):
    """Whether a `BlockSlice` is a linear python-control block."""
    return isinstance(block.system, ct.StateSpace) and not isinstance(
        block.system, ct.InterconnectedSystem)


def _sum(matrix_row, names, vector_row, inputs):
    terms = [f"{value!r} * {name}" for value, name in zip(
        matrix_row, names, strict=True) if value != 0]
    terms += [f"{value!r} * {name}" for value, name in zip(
        vector_row, inputs, strict=True) if value != 0]
    return ' + '.join(terms).replace('+ -', '- ') or '0.0'


def linear_lines(block, names, lines, updates):
    """A linear block's outputs into `lines`, its derivatives into
    `updates`."""
    sys = block.system
    A, B, C, D = (np.asarray(m, dtype=float) for m in (sys.A, sys.B, sys.C,
                                                      sys.D))
    states = [f"x[{k}]" for k in range(block.states.start,
                                       block.states.stop)]
    reading = [expression(terms, names) for terms in block.inputs.terms]
    lines.append(f"# block {block.index}: '{block.name}' (linear)")
    for j, signal in enumerate(names[block.outputs]):
        lines.append(f"{signal} = {_sum(C[j], states, D[j], reading)}")
    for k in range(block.states.start, block.states.stop):
        row = k - block.states.start
        updates.append(f"dx[{k}] = {_sum(A[row], states, B[row], reading)}")
