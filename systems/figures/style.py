"""What the figure functions share: styles, axes, labels, signals.

Every module of `systems.figures` draws with these, so that every figure
has the same time axis, styles and messages; a figure reads a response's
signals by name (`signal`, of `systems.loops.signals`).
"""

import matplotlib.pyplot as plt
import numpy as np

from systems.loops.signals import signal

__all__ = ['signal', 'figure', 'finish', 'setpoint', 'colors',
           'legend_above', 'TIME_LABEL',
           'SETPOINT_STYLE', 'REFERENCE_STYLE', 'TRUE_STYLE']

TIME_LABEL = 'time $t$ [s]'
SETPOINT_STYLE = {'color': '0.55', 'linestyle': ':', 'linewidth': 1.2}
REFERENCE_STYLE = {'color': 'k', 'linestyle': '--', 'linewidth': 1.0}
TRUE_STYLE = {'color': 'k', 'linestyle': '--', 'linewidth': 1.2}


def figure(title, nrows=1, ncols=1, height=3.6, width=8.0, sharex=True):
    """A figure with a title and a grid of axes sharing the time axis.

    The title is wrapped to the figure's width; the x axis of the last row
    is labelled time [s] (of every axes, without `sharex`).
    """
    fig, axes = plt.subplots(nrows, ncols, sharex=sharex, squeeze=False,
                             figsize=(width, height * nrows),
                             layout='constrained')
    # Wrapped to the figure's width: a long title (long legend labels in
    # it, say) takes two lines rather than running off both sides.
    fig.suptitle(title, wrap=True)
    for ax in axes.flat:
        ax.grid(True, alpha=0.3)
    for ax in axes[-1] if sharex else axes.flat:
        ax.set_xlabel(TIME_LABEL)
    return fig, axes


def finish(ax, ylabel, resp, legend=True, loc='best'):
    """Label an axis, fit it to the record's time span, add the legend."""
    ax.set_ylabel(ylabel)
    ax.set_xlim(resp.time[0], resp.time[-1])
    if legend:
        ax.legend(loc=loc, fontsize='small')


def setpoint(ax, resp, label='set-point $v$'):
    """Draw the set-point ``v`` of `resp`."""
    v = np.broadcast_to(resp.inputs['v'], np.shape(resp.time))
    ax.plot(resp.time, v, label=label, **SETPOINT_STYLE)


def colors():
    """matplotlib's colour cycle."""
    return plt.rcParams['axes.prop_cycle'].by_key()['color']


def legend_above(ax, handles=None):
    """A legend over the axes, outside them: it hides no curve."""
    ax.legend(handles=handles, loc='lower left', fontsize='small',
              bbox_to_anchor=(0, 1.01, 1, 0.1), mode='expand', ncols=2,
              borderaxespad=0, frameon=False)
