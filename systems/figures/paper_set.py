"""The paper's set of figures: all eight, by file name, from the runs.

`paper_figures` makes them from the runs of the paper's scenario
(`systems.studies.paper.PaperRuns`); `FIGURE_NAMES` are their file stems,
as ``interlaced`` writes them.

The README's picture, ``docs/tracking.png``, is figure 1 as ``interlaced``
writes it (the paper's scenario, 120 dpi); after a change to the figure,
regenerate it with::

    interlaced --out /tmp/figures
    cp /tmp/figures/1_tracking.png docs/tracking.png
"""

from systems.figures.estimates import plot_estimates
from systems.figures.lyapunov import plot_lyapunov
from systems.figures.responses import (
    plot_comparison,
    plot_current,
    plot_observer_error,
    plot_tracking,
    plot_tracking_error,
)
from systems.figures.voltage import DRIVE_LIMIT, plot_voltage

__all__ = ['paper_figures', 'FIGURE_NAMES']


#: File stems of the figures of `paper_figures`, in order.
FIGURE_NAMES = ('1_tracking', '2_tracking_error', '3_current', '4_voltage',
                '5_observer_error', '6_estimates', '7_adaptive_vs_pid',
                '8_lyapunov')


def paper_figures(adaptive, pid, adaptive_ideal, step_detail=None,
                  truth=None, drive_limit=DRIVE_LIMIT):
    """All eight figures of the simulation section.

    Parameters
    ----------
    adaptive : TimeResponseData
        The adaptive loop with the motor and PI current loop, and its
        monitor (`systems.adaptive_loop()`), without a voltage limit.
    pid : TimeResponseData
        The PID baseline on the same scenario (`systems.pid_loop()`).
    adaptive_ideal : TimeResponseData
        The adaptive loop with an ideal current
        (`systems.adaptive_loop(ideal_current=True)`).
    step_detail : systems.studies.paper.StepDetail, optional
        A step of `adaptive` on a fine grid, for figure 4's lower panels.
    truth : dict, optional
        True ``a1, a2, b0`` (default `NOMINAL_PLANT`).
    drive_limit : float or None, optional
        The voltage limit drawn on figure 4 (not simulated), default
        `DRIVE_LIMIT`; None draws none.

    Returns
    -------
    dict
        `FIGURE_NAMES` -> Figure, in order: figures 1-6 of the paper
        (tracking, tracking error, current, voltage, observer error,
        estimates) for `adaptive`, 7 `adaptive` against `pid`, 8 V2 of
        `adaptive_ideal` and `adaptive`.  ``systems.studies.paper.PaperRuns``
        holds the arguments: ``paper_figures(**runs._asdict())``.
    """
    figures = [
        plot_tracking(adaptive), plot_tracking_error(adaptive),
        plot_current(adaptive),
        plot_voltage(adaptive, step_detail, drive_limit=drive_limit),
        plot_observer_error(adaptive), plot_estimates(adaptive, truth),
        plot_comparison({'adaptive': adaptive, 'PID': pid}),
        plot_lyapunov({'ideal current (design assumption)': adaptive_ideal,
                       'motor and PI current loop': adaptive}),
    ]
    return dict(zip(FIGURE_NAMES, figures, strict=True))
