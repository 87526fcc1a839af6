"""Figure 8: the Lyapunov function V2, where and by how much it rises."""

import numpy as np

from systems.analysis.metrics import lyapunov_rises
from systems.figures.style import colors as _colors
from systems.figures.style import figure as _figure
from systems.figures.style import finish as _finish
from systems.figures.style import signal as _signal

__all__ = ['plot_lyapunov']


def plot_lyapunov(responses, *, scale='linear'):
    """Figure 8: the Lyapunov function V2 of the interlaced design.

    With the current equal to its command (the design's assumption) V2 can
    only decrease, by exactly what it dissipates (text after eq. (10))::

        V2' = -(c1*z1^2 + c2*z2^2 + |eps|^2/d1)

    With the motor and the PI current loop in between neither is guaranteed: V2
    may rise, by ``(b0/d1) eps' P0 e2 (i - i_ref)``.  The figure shows where
    and by how much (`systems.analysis.metrics.lyapunov_rises`).

    Parameters
    ----------
    responses : dict
        Legend label -> `TimeResponseData` of adaptive loops with their
        monitor (outputs ``V`` and ``dissipated``).
    scale : {'linear', 'log'}, optional
        Upper panel: ``V2(t) - V2(0)`` on a linear axis (its changes are
        small against V2 itself when the estimates start wrong), or V2 on
        a log axis (for runs from V2(0) = 0 that span decades).

    Returns
    -------
    Figure
        Three panels against time [s]: V2 (see `scale`) with its rises
        marked; each stretch where V2 rises and by how much (log axis),
        the largest one annotated; the residual of the identity, ``V2(t)
        - V2(0) + integral of (c1*z1^2 + c2*z2^2 + |eps|^2/d1)``, zero
        when the design's assumption holds.
    """
    if scale not in ('linear', 'log'):
        raise ValueError(f"scale must be 'linear' or 'log', got {scale!r}")
    fig, axes = _figure('Lyapunov function $V_2$: the design says it never '
                        'rises with an ideal current', nrows=3, height=2.6)
    level, rises, residual = axes[:, 0]
    first = next(iter(responses.values()))
    largest, amounts = None, []
    # The loops' curves may coincide: the first is drawn widest.
    widths = np.linspace(3.0, 1.2, max(2, len(responses)))
    for (name, resp), color, width in zip(responses.items(), _colors(),
                                          widths, strict=False):
        t, V = np.asarray(resp.time), _signal(resp, 'V')
        stretches = lyapunov_rises(resp)
        amounts += [r.amount for r in stretches]
        shown = V if scale == 'log' else V - V[0]
        level.plot(t, shown, color=color, label=name, linewidth=width,
                   alpha=0.85)
        starts = np.searchsorted(t, [r.start for r in stretches])
        level.plot(t[starts], shown[starts], '^', color=color, mfc='none',
                   markersize=6)
        if stretches:
            rises.plot([r.start for r in stretches],
                       [r.amount for r in stretches], '^', color=color,
                       clip_on=False,
                       label=f'{name}: rises {len(stretches)} times')
            top = max(stretches, key=lambda r: r.amount)
            if largest is None or top.amount > largest[0].amount:
                largest = (top, color)
        else:
            rises.plot([], [], '^', color=color,
                       label=f'{name}: never rises')
        residual.plot(t, V - V[0] + _signal(resp, 'dissipated'),
                      color=color, label=name, linewidth=width, alpha=0.85)
    level.plot([], [], '^', color='k', mfc='none',
               label='where $V_2$ rises')
    if scale == 'log':
        level.set_yscale('log', nonpositive='mask')
    _finish(level, '$V_2$ (log scale)' if scale == 'log'
            else '$V_2(t) - V_2(0)$', first)
    if largest is not None:
        rises.set_yscale('log')
        top, color = largest
        rises.plot([top.start], [top.amount], 'o', color=color, mfc='none',
                   markersize=11, clip_on=False,
                   label=f'largest: {top.amount:.3g} over {top.start:g}-'
                   f'{top.end:g} s,\n{top.largest_step:.3g} of it in one '
                   'sample')
        rises.set_ylim(min(amounts) / 4, max(amounts) * 4)
    else:
        rises.set_yticks([])
        rises.text(0.5, 0.5, '$V_2$ never rises from one sample to the next',
                   transform=rises.transAxes, ha='center', va='center')
    _finish(rises, 'rise of $V_2$ over\neach rising stretch', first)
    residual.axhline(0, color='k', linewidth=0.6)
    _finish(residual, 'identity residual\n$V_2(t) - V_2(0)$ + dissipated',
            first)
    # A margin before t = 0, so that a rise marked there is whole.
    t = np.asarray(first.time)
    residual.set_xlim(t[0] - 0.015 * (t[-1] - t[0]), t[-1])
    return fig
