"""The block diagram of a closed loop, drawn from the loop object itself."""

import matplotlib.pyplot as plt
import numpy as np

__all__ = ['signal_edges', 'plot_block_diagram']

_INPUT = 'v (input)'


def signal_edges(loop):
    """Who feeds whom: the loop's signal connections by name.

    Parameters
    ----------
    loop : InterconnectedSystem
        A loop whose blocks connect by signal name (as `closed_loop`
        builds them).

    Returns
    -------
    dict
        ``(source, destination) -> [signal names]``; the source is a block
        name or ``'v (input)'`` for the loop's external inputs.
    """
    produced = {_INPUT: list(loop.input_labels)}
    produced.update({b.name: list(b.output_labels) for b in loop.syslist})
    consumed = {b.name: list(b.input_labels) for b in loop.syslist}
    edges = {}
    for source, signals in produced.items():
        for destination, inputs in consumed.items():
            shared = [s for s in signals if s in inputs]
            if shared and source != destination:
                edges[(source, destination)] = shared
    return edges


def _columns(edges):
    """Column of each block: how many arrows it lies from the input."""
    column, front = {_INPUT: 0}, [_INPUT]
    while front:
        front = [d for (s, d) in edges if s in front and d not in column]
        column.update({d: max(column.values()) + 1 for d in front})
    return column


def plot_block_diagram(loop, ax=None, curvature=0.25):
    """Draw a loop's blocks and the named signals between them.

    Blocks stand in columns by their distance (in arrows) from the input
    ``v``; each arrow carries the names of the signals it connects (the
    first and last of a long list).

    Parameters
    ----------
    loop : InterconnectedSystem
        The loop to draw.
    ax : matplotlib.axes.Axes, optional
        Where to draw; a new wide figure by default.
    curvature : float, optional
        Bend of the arrows, so that a pair of opposite arrows stays apart.

    Returns
    -------
    matplotlib.figure.Figure
    """
    edges = signal_edges(loop)
    column = _columns(edges)
    position = {}
    for name, c in column.items():
        row = sum(column[other] == c for other in position)
        position[name] = (3.0 * c, -2.0 * row)
    if ax is None:
        ax = plt.subplots(figsize=(14, 4.5))[1]
    for (source, destination), signals in edges.items():
        text = (', '.join(signals) if len(signals) <= 4 else
                f'{signals[0]}, ..., {signals[-1]} ({len(signals)})')
        (xs, ys), (xd, yd) = position[source], position[destination]
        ax.annotate('', (xd, yd), (xs, ys), arrowprops=dict(
            arrowstyle='-|>', shrinkA=30, shrinkB=30, color='tab:blue',
            connectionstyle=f'arc3,rad={curvature}'))
        ax.text((xs + xd) / 2 + curvature / 2 * (yd - ys),
                (ys + yd) / 2 - curvature / 2 * (xd - xs), text, fontsize=8,
                ha='center', va='center', color='tab:blue',
                bbox=dict(fc='white', ec='none', pad=0.3))
    for name, xy in position.items():
        ax.text(*xy, name, ha='center', va='center', fontsize=11,
                bbox=dict(boxstyle='round', fc='lightyellow', ec='black'))
    xy = np.array(list(position.values()))
    ax.set(xlim=(xy[:, 0].min() - 1, xy[:, 0].max() + 1),
           ylim=(xy[:, 1].min() - 1.2, xy[:, 1].max() + 1.2),
           aspect='equal', title=f"block diagram of '{loop.name}'")
    ax.axis('off')
    return ax.figure
