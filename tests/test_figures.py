"""The figure functions: what a reader of each figure sees, and its facts.

One short run of the three loops (two set-points, 1 s each) and its step
resolved on a fine grid feed every test; the full scenario is exercised
once in ``test_cli.py``.
"""

import matplotlib.pyplot as plt
import numpy as np
import pytest
from matplotlib.figure import Figure

from systems import NOMINAL_GAINS, NOMINAL_PHYSICAL, NOMINAL_PLANT
from systems.figures import (
    DRIVE_LIMIT,
    FIGURE_NAMES,
    paper_figures,
    plot_comparison,
    plot_current,
    plot_estimates,
    plot_lyapunov,
    plot_observer_error,
    plot_tracking,
    plot_tracking_error,
    plot_voltage,
)
from systems.metrics import lyapunov_rises
from systems.paper import DETAIL_STEP, run_paper_scenario


@pytest.fixture(scope='module', autouse=True)
def headless():
    plt.switch_backend('Agg')


@pytest.fixture(scope='module')
def runs():
    return run_paper_scenario(setpoints=(1.0, -0.5), hold=1.0)


@pytest.fixture(autouse=True)
def close_figures():
    yield
    plt.close('all')


def legend_texts(ax):
    legend = ax.get_legend()
    return [] if legend is None else [t.get_text() for t in legend.texts]


def line_with(ax, ydata):
    """The lines of `ax` that draw exactly `ydata`."""
    return [line for line in ax.get_lines()
            if np.shape(line.get_ydata()) == np.shape(ydata)
            and np.allclose(line.get_ydata(), ydata)]


def check_labelled(fig):
    """Title, and on every axis a y label and a legend inside the axes."""
    assert isinstance(fig, Figure)
    assert fig.get_suptitle().strip()
    fig.canvas.draw()
    for ax in fig.axes:
        assert ax.get_ylabel().strip(), 'an axis without a y label'
        legend = ax.get_legend()
        if legend is None:
            continue
        box, frame = legend.get_window_extent(), ax.get_window_extent()
        assert (box.x0 >= frame.x0 - 1 and box.x1 <= frame.x1 + 1
                and box.y0 >= frame.y0 - 1 and box.y1 <= frame.y1 + 1), (
            f'the legend of {ax.get_ylabel()!r} spills out of its axes')
    assert any(ax.get_legend() is not None for ax in fig.axes)


def test_tracking_draws_angle_reference_and_setpoint(runs):
    resp = runs.adaptive
    fig = plot_tracking(resp)
    check_labelled(fig)
    ax, = fig.axes
    assert '[rad]' in ax.get_ylabel() and '[s]' in ax.get_xlabel()
    texts = ' '.join(legend_texts(ax))
    for name in ('set-point', 'reference trajectory', 'arm angle',
                 'horizontal'):
        assert name in texts
    assert line_with(ax, resp.outputs['theta'])
    assert line_with(ax, resp.outputs['yr'])


def test_tracking_error_is_theta_minus_yr(runs):
    resp = runs.adaptive
    fig = plot_tracking_error(resp)
    check_labelled(fig)
    ax, = fig.axes
    assert '[rad]' in ax.get_ylabel()
    assert line_with(ax, resp.outputs['theta'] - resp.outputs['yr'])


def test_current_draws_command_current_and_their_error(runs):
    resp = runs.adaptive
    fig = plot_current(resp)
    check_labelled(fig)
    current, lag = fig.axes
    assert '[A]' in current.get_ylabel() and '[A]' in lag.get_ylabel()
    texts = ' '.join(legend_texts(current))
    assert 'command' in texts and 'armature current' in texts
    assert line_with(current, resp.outputs['i'])
    assert line_with(current, resp.outputs['i_ref'])
    error = resp.outputs['i_ref'] - resp.outputs['i']
    assert line_with(lag, error)
    # The marked largest error is the largest |i_ref - i| of the record,
    # and it is not negligible: the current lags its command at a step.
    k = int(np.argmax(np.abs(error)))
    marked = [line for line in lag.get_lines() if len(line.get_xdata()) == 1]
    assert marked and marked[0].get_ydata()[0] == pytest.approx(error[k])
    assert abs(error[k]) > 0.1
    assert any(f'{error[k]:.2f} A' in text for text in legend_texts(lag))


def test_step_detail_resolves_the_voltage_decay(runs):
    step, fine = runs.step_detail
    t = np.asarray(fine.time)
    assert step == pytest.approx(1.0)            # the one step, 1 -> -0.5
    assert np.diff(t) == pytest.approx(DETAIL_STEP)
    # Several samples within the first 2 ms after the step: the decay,
    # which lasts a millisecond or two, is drawn by samples.
    after = (t > step) & (t <= step + 2e-3)
    assert np.count_nonzero(after) >= 10
    # The set-point's step is a ramp between two samples of the record.
    v = np.asarray(fine.inputs['v'])
    ramp = t[(v < v[0]) & (v > v[-1])]
    dt = runs.adaptive.time[1] - runs.adaptive.time[0]
    assert ramp.min() > step - dt - 1e-12 and ramp.max() < step
    # The same run: at the record's samples the fine run agrees with it.
    coarse = runs.adaptive
    k = np.flatnonzero((coarse.time >= t[0] - 1e-12)
                       & (coarse.time <= t[-1] + 1e-12))
    shared = np.rint((coarse.time[k] - t[0]) / DETAIL_STEP).astype(int)
    np.testing.assert_allclose(fine.time[shared], coarse.time[k], atol=1e-9)
    np.testing.assert_allclose(fine.outputs['u'][shared],
                               coarse.outputs['u'][k], rtol=1e-6, atol=1e-6)


def test_voltage_decay_is_the_current_loops_time_constant(runs):
    step, fine = runs.step_detail
    error = np.asarray(fine.outputs['i_ref'] - fine.outputs['i'])
    peak = int(np.argmax(np.abs(error)))
    below = np.flatnonzero(np.abs(error[peak:]) <= np.abs(error[peak]) / np.e)
    decay = fine.time[peak + below[0]] - fine.time[peak]
    # With Ti = L/R the current follows its command as a first-order lag
    # of time constant L/kp (1 ms); the command's own change after the
    # ramp shifts the 1/e time by a fraction of it.
    tau = NOMINAL_PHYSICAL['L'] / NOMINAL_GAINS['kp']
    assert 0.5 * tau < decay < 1.5 * tau
    fig = plot_voltage(runs.adaptive, runs.step_detail)
    close = fig.axes[1]
    texts = ' '.join(legend_texts(close))
    assert f'1/e in {1e3 * decay:.1f} ms' in texts
    assert '$L/k_p$' in texts


def test_voltage_marks_spikes_and_zooms_on_the_step(runs):
    resp = runs.adaptive
    fig = plot_voltage(resp, runs.step_detail, drive_limit=DRIVE_LIMIT)
    check_labelled(fig)
    whole, close, setpoint = fig.axes
    assert '[V]' in whole.get_ylabel() and '[s]' in whole.get_xlabel()
    assert '[ms]' in close.get_xlabel() and '[rad]' in setpoint.get_ylabel()
    u = np.asarray(resp.outputs['u'])
    assert line_with(whole, u), 'the whole voltage record is drawn'
    low, high = whole.get_ylim()
    assert low <= u.min() and high >= u.max()
    assert any('spike' in text for text in legend_texts(whole))
    # The drive limit, at +-24 V, said not to be simulated.
    limits = [line for line in whole.get_lines()
              if np.allclose(np.abs(line.get_ydata()), DRIVE_LIMIT)]
    assert len(limits) == 2
    assert any('not simulated' in text for text in legend_texts(whole))
    # The zoom draws the fine run's voltage and set-point, in ms.
    step, fine = runs.step_detail
    assert line_with(close, fine.outputs['u'])
    assert line_with(setpoint, fine.inputs['v'])
    ms = 1e3 * (fine.time - step)
    assert close.get_xlim() == pytest.approx((ms[0], ms[-1]))


def test_voltage_without_detail_has_one_panel(runs):
    fig = plot_voltage(runs.adaptive)
    check_labelled(fig)
    assert len(fig.axes) == 1


def test_voltage_needs_a_loop_with_a_motor(runs):
    with pytest.raises(ValueError, match="no output 'u'"):
        plot_voltage(runs.adaptive_ideal)


def test_observer_error_draws_eps2(runs):
    resp = runs.adaptive
    fig = plot_observer_error(resp)
    check_labelled(fig)
    ax, = fig.axes
    assert '[rad/s]' in ax.get_ylabel()
    assert line_with(ax, resp.outputs['eps2'])


def test_estimates_against_true_values_and_why_they_differ(runs):
    resp = runs.adaptive
    fig = plot_estimates(resp, NOMINAL_PLANT)
    check_labelled(fig)
    assert len(fig.axes) == 4
    true = [NOMINAL_PLANT['a1'], NOMINAL_PLANT['a2'], NOMINAL_PLANT['b0'],
            1 / NOMINAL_PLANT['b0']]
    for ax, signal, value in zip(fig.axes, ('a1_hat', 'a2_hat', 'b0_hat',
                                            'p_hat'), true, strict=True):
        assert ax.get_title() and '[' in ax.get_ylabel()
        assert line_with(ax, resp.outputs[signal])
        truth_lines = [line for line in ax.get_lines()
                       if np.allclose(line.get_ydata(), value)]
        assert truth_lines, f'no true-value line on the {signal} panel'
        low, high = ax.get_ylim()
        assert low < value < high
        assert any(f'{value:.4g}' in text for text in legend_texts(ax))
    note = fig.get_supxlabel()
    assert 'expected' in note and 'persistently exciting' in note


def test_comparison_one_line_per_loop(runs):
    pair = {'adaptive': runs.adaptive, 'PID': runs.pid}
    fig = plot_comparison(pair)
    check_labelled(fig)
    assert 'adaptive' in fig.get_suptitle() and 'PID' in fig.get_suptitle()
    angle, error, current = fig.axes
    for ax in (error, current):
        assert legend_texts(ax) == ['adaptive', 'PID']
    for resp in pair.values():
        assert line_with(angle, resp.outputs['theta'])
        assert line_with(error, resp.outputs['theta'] - resp.outputs['yr'])
        assert line_with(current, resp.outputs['i'])
    assert '[A]' in current.get_ylabel()


def test_lyapunov_shows_where_and_how_much_v2_rises(runs):
    loops = {'ideal current': runs.adaptive_ideal,
             'motor and PI loop': runs.adaptive}
    fig = plot_lyapunov(loops)
    check_labelled(fig)
    level, rises, residual = fig.axes
    ideal, real = (r.outputs['V'] for r in loops.values())
    # Upper panel: V2(t) - V2(0), not V2 itself (a flat line near V2(0)).
    assert line_with(level, ideal - ideal[0])
    assert line_with(level, real - real[0])
    assert level.get_yscale() == 'linear'
    # The design's claim, from the data: with an ideal current V2 never
    # rises; with the current loop it does, after the step.
    assert lyapunov_rises(runs.adaptive_ideal) == []
    assert np.all(np.diff(ideal) <= 1e-9 * ideal[0])
    stretches = lyapunov_rises(runs.adaptive)
    assert stretches
    top = max(stretches, key=lambda r: r.amount)
    assert 0.5 <= top.start <= 1.0 + 1e-9       # at the step at t = 1 s
    assert top.amount >= top.largest_step > 0
    assert rises.get_yscale() == 'log'
    drawn = [line for line in rises.get_lines() if len(line.get_ydata())]
    assert np.allclose(drawn[0].get_ydata(), [r.amount for r in stretches])
    assert drawn[1].get_ydata() == pytest.approx([top.amount])
    assert any(f'{top.amount:.3g}' in text and f'{top.largest_step:.3g}'
               in text for text in legend_texts(rises))
    assert any('never rises' in text for text in legend_texts(rises))
    # The rise axis fits the data (no decades of room for a legend).
    low, high = rises.get_ylim()
    amounts = [r.amount for r in stretches]
    assert min(amounts) / 10 < low < min(amounts)
    assert max(amounts) < high < 10 * max(amounts)
    # The identity residual: zero to solver accuracy with the ideal
    # current, not with the current loop.
    ideal_residual = residual.get_lines()[0].get_ydata()
    assert np.max(np.abs(ideal_residual)) < 1e-6 * ideal[0]
    assert np.max(np.abs(residual.get_lines()[1].get_ydata())) > \
        100 * np.max(np.abs(ideal_residual))


def test_lyapunov_on_a_log_scale_for_runs_from_zero(runs):
    fig = plot_lyapunov({'motor and PI loop': runs.adaptive}, scale='log')
    check_labelled(fig)
    assert fig.axes[0].get_yscale() == 'log'
    assert line_with(fig.axes[0], runs.adaptive.outputs['V'])
    with pytest.raises(ValueError, match='scale'):
        plot_lyapunov({'x': runs.adaptive}, scale='symlog')


def test_paper_figures_makes_all_eight(runs):
    figures = paper_figures(**runs._asdict())
    assert tuple(figures) == FIGURE_NAMES
    titles = [fig.get_suptitle() for fig in figures.values()]
    assert len(set(titles)) == 8
    for fig in figures.values():
        check_labelled(fig)
        assert any('[s]' in ax.get_xlabel() for ax in fig.axes)
    # Figure 4 has the resolved step.
    assert len(figures['4_voltage'].axes) == 3


def test_lyapunov_of_one_loop_that_never_rises_says_so(runs):
    fig = plot_lyapunov({'ideal current': runs.adaptive_ideal})
    check_labelled(fig)
    rises = fig.axes[1]
    assert 'never rises' in ' '.join(t.get_text() for t in rises.texts)
    assert legend_texts(rises) == ['ideal current: never rises']
