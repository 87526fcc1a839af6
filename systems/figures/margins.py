"""Heat maps of a requirement's margin over two plant factors.

The colours show the sign first: every violated check is red and every
met one blue, however small its margin (the white middle of the diverging
map is left out), on a symmetric-log scale, so that a failure by 0.7 V is
as red as one by 70 V is deep.  The pass/fail boundary runs along the
edges between a passing and a failing cell (`sign_edges`).
"""

import numpy as np

from systems.errors import UnknownNameError
from systems.loops.variations import FACTORS

__all__ = ['margin_heatmap', 'factor_table', 'sign_edges', 'margin_colours',
           'margin_norm']


def factor_table(report, requirement, x, y):
    """The margins of each loop on the ``x`` by ``y`` factor levels.

    The levels are those the runs used (`VerifyReport.values`: a factor a
    variant does not set is nominal, 1, where its run's plant is the one
    its other factors make).  Only the runs whose other factors are
    nominal take part (a run of a loop whose own plant is not nominal has
    no known levels, and none); a level pair given by several variants
    keeps the least margin.

    Returns
    -------
    xs, ys : list of float
        The levels of `x` and `y`, increasing.
    table : ndarray
        ``table[loop, y level, x level]``, nan where no run is.
    """
    r = report.names.index(requirement)
    points = []
    for k, row in enumerate(report.values):
        for j, used in enumerate(row):
            fx, fy = float(used.get(x, 1.0)), float(used.get(y, 1.0))
            others = [used[name] for name in used
                      if name in FACTORS and name not in (x, y)]
            if np.isfinite([fx, fy]).all() and all(
                    value == 1 for value in others):
                points.append((k, j, fx, fy))
    xs = sorted({p[2] for p in points})
    ys = sorted({p[3] for p in points})
    table = np.full((len(report.loops), len(ys), len(xs)), np.nan)
    for k, j, fx, fy in points:
        cell = table[k, ys.index(fy), xs.index(fx)]
        table[k, ys.index(fy), xs.index(fx)] = np.fmin(
            cell, report.margins[k, j, r])
    return xs, ys, table


def sign_edges(values):
    """The cell edges between a check that passes and one that fails.

    Parameters
    ----------
    values : array_like
        Margins on a grid, ``values[row, col]`` (nan: no run; ``-inf``
        fails).

    Returns
    -------
    list of ((x0, y0), (x1, y1))
        Segments in the coordinates of ``imshow`` (cell centres on the
        integers): each the edge shared by two neighbouring cells, one
        with margin ``>= 0``, the other below; none next to a nan cell.
    """
    values = np.asarray(values, dtype=float)
    known, passes = ~np.isnan(values), values >= 0
    segments = []
    # Neighbours in a row: the vertical edge between columns c and c + 1.
    across = known[:, 1:] & known[:, :-1] & (passes[:, 1:] != passes[:, :-1])
    for row, col in zip(*np.nonzero(across), strict=True):
        segments.append(((col + 0.5, row - 0.5), (col + 0.5, row + 0.5)))
    # Neighbours in a column: the horizontal edge between rows.
    up = known[1:] & known[:-1] & (passes[1:] != passes[:-1])
    for row, col in zip(*np.nonzero(up), strict=True):
        segments.append(((col - 0.5, row + 0.5), (col + 0.5, row + 0.5)))
    return segments


def margin_colours():
    """Matplotlib's ``RdBu`` without its white middle: below the centre
    red, from light to deep; from the centre up blue."""
    import matplotlib
    from matplotlib.colors import ListedColormap
    base = matplotlib.colormaps['RdBu']
    return ListedColormap(np.vstack([base(np.linspace(0.0, 0.35, 128)),
                                     base(np.linspace(0.65, 1.0, 128))]),
                          name='margin')


def margin_norm(largest, decades=3):
    """A symmetric-log scale centred at 0, over ``+-largest``: linear
    within `decades` decades below `largest`, logarithmic beyond.  With
    `margin_colours`, a margin of 0 (met) is the first blue and any
    negative margin red."""
    from matplotlib.colors import SymLogNorm
    return SymLogNorm(largest * 10.0 ** -decades, vmin=-largest,
                      vmax=largest, base=10)


def margin_heatmap(report, requirement=None, x='payload', y='friction', *,
                   fig=None):
    """One panel per loop: the margin over two factors, sign boundary drawn.

    Parameters
    ----------
    report : VerifyReport
    requirement : str, optional
        A requirement's name (by default the first).
    x, y : str
        Factors of the variants (`systems.FACTORS`) on the axes.
    fig : matplotlib Figure, optional
        Drawn into (cleared first); a new one by default.

    Returns
    -------
    matplotlib.figure.Figure
        Blue where the requirement is met, red where violated, however
        small the margin, deeper as it grows (`margin_colours` on the
        symmetric-log `margin_norm`); each cell with its margin; a black
        line along the cell edges between met and violated
        (`sign_edges`); ``x`` marks a run that diverged (margin ``-inf``).
    """
    import matplotlib.pyplot as plt
    from matplotlib.collections import LineCollection
    requirement = report.names[0] if requirement is None else requirement
    if requirement not in report.names:
        raise UnknownNameError('requirement', [requirement], report.names)
    xs, ys, table = factor_table(report, requirement, x, y)
    if len(xs) < 1 or len(ys) < 1:
        raise ValueError(f"no variant varies only {x!r} and {y!r}")
    unit = dict(report.requirements)[requirement].unit
    finite = table[np.isfinite(table)]
    limit = float(np.max(np.abs(finite))) if finite.size else 1.0
    limit = limit if limit > 0 else 1.0
    norm, colours = margin_norm(limit), margin_colours()
    if fig is None:
        fig = plt.figure(figsize=(3.2 * len(report.loops) + 1, 3.6))
    fig.clear()
    fig.set_layout_engine('constrained')
    axes = fig.subplots(1, len(report.loops), sharey=True, squeeze=False)[0]
    for ax, loop, values in zip(axes, report.loops, table, strict=True):
        shown = np.where(np.isneginf(values), -limit, values)
        image = ax.imshow(shown, origin='lower', cmap=colours, norm=norm,
                          aspect='auto')
        edges = sign_edges(values)
        if edges:
            ax.add_collection(LineCollection(edges, colors='k',
                                             linewidths=2.5))
        for (row, col), value in np.ndenumerate(values):
            if np.isnan(value):
                continue
            text = 'x' if np.isneginf(value) else f'{value:.3g}'
            deep = abs(float(norm(shown[row, col])) - 0.5) > 0.35
            ax.text(col, row, text, ha='center', va='center', fontsize=8,
                    color='white' if deep else 'black')
        ax.set_xticks(range(len(xs)), [f'{level:g}' for level in xs])
        ax.set_yticks(range(len(ys)), [f'{level:g}' for level in ys])
        ax.set_xlabel(f'{x} [x nominal]')
        ax.set_title(loop)
    axes[0].set_ylabel(f'{y} [x nominal]')
    fig.colorbar(image, ax=list(axes), ticks=_ticks(norm),
                 label=f'margin [{unit}], symmetric log scale')
    fig.suptitle(f"{requirement}: met (blue) or violated (red), the black "
                 "line between them")
    return fig


def _ticks(norm):
    """0 and the powers of ten from the first full decade of the log part
    of `norm` (`margin_norm`) up: ticks that do not crowd 0."""
    powers = 10.0 ** np.arange(np.floor(np.log10(norm.linthresh)) + 1,
                               np.floor(np.log10(norm.vmax)) + 1)
    return np.concatenate([-powers[::-1], [0.0], powers])
