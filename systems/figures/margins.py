"""Heat maps of a requirement's margin over two plant factors."""

import numpy as np

from systems.errors import UnknownNameError
from systems.loops.variations import FACTORS

__all__ = ['margin_heatmap', 'factor_table']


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
        Blue where the requirement is met, red where violated, each cell
        with its margin; a black line where the margin changes sign
        (the zero contour between the cells); ``x`` marks a run that
        diverged (margin ``-inf``).
    """
    import matplotlib.pyplot as plt
    from matplotlib.colors import Normalize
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
    norm = Normalize(-limit, limit)
    if fig is None:
        fig = plt.figure(figsize=(3.2 * len(report.loops) + 1, 3.6))
    fig.clear()
    fig.set_layout_engine('constrained')
    axes = fig.subplots(1, len(report.loops), sharey=True, squeeze=False)[0]
    for ax, loop, values in zip(axes, report.loops, table, strict=True):
        shown = np.where(np.isneginf(values), -limit, values)
        image = ax.imshow(shown, origin='lower', cmap='RdBu', norm=norm,
                          aspect='auto')
        if min(shown.shape) >= 2 and np.nanmin(shown) < 0 < \
                np.nanmax(shown):
            ax.contour(np.ma.masked_invalid(shown), levels=[0.0],
                       colors='k', linewidths=2)
        for (row, col), value in np.ndenumerate(values):
            if np.isnan(value):
                continue
            text = 'x' if np.isneginf(value) else f'{value:.3g}'
            ax.text(col, row, text, ha='center', va='center', fontsize=8)
        ax.set_xticks(range(len(xs)), [f'{level:g}' for level in xs])
        ax.set_yticks(range(len(ys)), [f'{level:g}' for level in ys])
        ax.set_xlabel(f'{x} [x nominal]')
        ax.set_title(loop)
    axes[0].set_ylabel(f'{y} [x nominal]')
    fig.colorbar(image, ax=list(axes), label=f'margin [{unit}]')
    fig.suptitle(f"{requirement}: met (blue) or violated (red)")
    return fig
