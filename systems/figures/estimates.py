"""Figure 6: the parameter estimates, with a caption from their data
(`systems.analysis.estimates`)."""

import numpy as np

from systems.analysis.estimates import (
    ESTIMATES,
    estimates_caption,
    true_values,
)
from systems.figures.style import TRUE_STYLE as _TRUE_STYLE
from systems.figures.style import figure as _figure
from systems.figures.style import finish as _finish
from systems.figures.style import signal as _signal

__all__ = ['plot_estimates']


def plot_estimates(resp, truth=None):
    """Figure 6: the parameter estimates against the true values.

    Parameters
    ----------
    resp : TimeResponseData
        Response of the adaptive loop (outputs ``a1_hat, a2_hat, b0_hat,
        p_hat``).
    truth : dict, optional
        True ``a1, a2, b0`` of the simulated plant (default
        `NOMINAL_PLANT`); the true ``p`` is ``1/b0``.

    Returns
    -------
    Figure
        Four panels (a1, a2, b0 and p = 1/b0), each with the estimate and
        the true value; the legend gives the estimate's start and end
        values and the true value in numbers.  The caption under the
        panels is `estimates_caption`: how far each estimate starts and
        ends from the true value, how much it moved, and what that shows.
    """
    true = true_values(truth)
    fig, axes = _figure('Parameter estimates against the true values',
                        nrows=2, ncols=2, height=3.2, width=10.0)
    fig.supxlabel(estimates_caption(resp, truth), fontsize='medium',
                  color='0.25')
    for ax, (key, signal, label, unit) in zip(axes.flat, ESTIMATES,
                                              strict=True):
        estimate = _signal(resp, signal)
        ax.plot(resp.time, estimate, linewidth=1.6,
                label=f'estimate: {estimate[0]:.4g} at start, '
                f'{estimate[-1]:.4g} at end')
        ax.axhline(true[key], label=f'true value {true[key]:.4g}',
                   **_TRUE_STYLE)
        ax.set_title(label, fontsize='medium')
        low = min(np.min(estimate), true[key])
        high = max(np.max(estimate), true[key])
        # Room above the curves for the legend; some span if all is flat.
        span = max(high - low, 0.05 * max(abs(high), abs(low), 1e-12))
        ax.set_ylim(low - 0.1 * span, high + 0.45 * span)
        _finish(ax, f'{label.split(" (")[0]} [{unit}]', resp, loc='best')
    return fig
