"""The figure functions: what a reader of each figure sees.

One short run of the three loops (two set-points, 1 s each) feeds every
test; the full scenario is exercised once in ``test_cli.py``.
"""

import matplotlib.pyplot as plt
import numpy as np
import pytest
from matplotlib.figure import Figure

from systems import NOMINAL_GAINS, NOMINAL_PLANT
from systems.cli import run_paper_scenario
from systems.figures import (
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


@pytest.fixture(scope='module', autouse=True)
def headless():
    plt.switch_backend('Agg')


@pytest.fixture(scope='module')
def responses():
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
    """Title, and on every axis a y label with a unit and a time label."""
    assert isinstance(fig, Figure)
    assert fig.get_suptitle().strip()
    for ax in fig.axes:
        assert ax.get_ylabel().strip(), 'an axis without a y label'
        assert ax.get_legend() is not None, f'no legend on {ax.get_ylabel()}'


def time_labels(fig):
    return [ax.get_xlabel() for ax in fig.axes if ax.get_xlabel()]


def test_tracking_draws_angle_reference_and_setpoint(responses):
    resp = responses['adaptive']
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


def test_tracking_error_is_theta_minus_yr(responses):
    resp = responses['adaptive']
    fig = plot_tracking_error(resp)
    check_labelled(fig)
    ax, = fig.axes
    assert '[rad]' in ax.get_ylabel()
    assert line_with(ax, resp.outputs['theta'] - resp.outputs['yr'])


def test_current_draws_command_and_current(responses):
    resp = responses['adaptive']
    fig = plot_current(resp)
    check_labelled(fig)
    ax, = fig.axes
    assert '[A]' in ax.get_ylabel()
    texts = ' '.join(legend_texts(ax))
    assert 'command' in texts and 'armature current' in texts
    assert line_with(ax, resp.outputs['i'])
    assert line_with(ax, resp.outputs['i_ref'])


def test_voltage_marks_spikes_and_zooms_on_each_step(responses):
    resp = responses['adaptive']
    fig = plot_voltage(resp)
    check_labelled(fig)
    whole, close = fig.axes
    assert '[V]' in whole.get_ylabel() and '[s]' in whole.get_xlabel()
    assert '[ms]' in close.get_xlabel()
    u = np.asarray(resp.outputs['u'])
    assert line_with(whole, u), 'the whole voltage record is drawn'
    # The spike is drawn in full: the axis reaches the largest |u|.
    low, high = whole.get_ylim()
    assert low <= u.min() and high >= u.max()
    assert any('spike' in text for text in legend_texts(whole))
    # One zoomed line per set-point (the start and one step here).
    assert len(legend_texts(close)) == 2


def test_voltage_needs_a_loop_with_a_motor(responses):
    with pytest.raises(ValueError, match="no output 'u'"):
        plot_voltage(responses['adaptive_ideal'])


def test_observer_error_draws_eps2(responses):
    resp = responses['adaptive']
    fig = plot_observer_error(resp)
    check_labelled(fig)
    ax, = fig.axes
    assert '[rad/s]' in ax.get_ylabel()
    assert line_with(ax, resp.outputs['eps2'])


def test_estimates_against_true_values(responses):
    resp = responses['adaptive']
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


def test_comparison_one_line_per_loop(responses):
    pair = {'adaptive': responses['adaptive'], 'PID': responses['pid']}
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


def test_lyapunov_parts_and_identity(responses):
    loops = {'ideal current': responses['adaptive_ideal'],
             'motor and PI loop': responses['adaptive']}
    fig = plot_lyapunov(loops)
    check_labelled(fig)
    level, change, residual = fig.axes
    assert level.get_yscale() == 'log'
    assert legend_texts(change) == list(loops)

    # The dashed part is V2 minus the parameter-error part, computed here
    # independently from the estimates and the true plant.
    b0, gamma_p = NOMINAL_PLANT['b0'], NOMINAL_GAINS['gamma_p']
    for resp in loops.values():
        o = resp.outputs
        theta_tilde = np.vstack([NOMINAL_PLANT['a1'] - o['a1_hat'],
                                 NOMINAL_PLANT['a2'] - o['a2_hat'],
                                 b0 - o['b0_hat']])
        parameter_part = (np.sum(theta_tilde**2, axis=0)
                          / (2 * NOMINAL_GAINS['Gamma'])
                          + abs(b0) / (2 * gamma_p) * (1 / b0 - o['p_hat'])**2)
        dashed = [line for line in level.get_lines()
                  if line.get_linestyle() == '--']
        assert any(np.allclose(line.get_ydata(), o['V'] - parameter_part,
                               rtol=1e-6, atol=1e-12) for line in dashed)
        assert line_with(level, o['V'])

    # What the figure shows: with the ideal current V2 never increases and
    # the identity residual is zero to solver accuracy.
    ideal = loops['ideal current'].outputs['V']
    ideal_change, = line_with(change, ideal - ideal[0])
    assert np.all(np.diff(ideal_change.get_ydata()) <= 1e-9 * ideal[0])
    ideal_residual = residual.get_lines()[0].get_ydata()
    assert np.max(np.abs(ideal_residual)) < 1e-6 * ideal[0]


def test_paper_figures_makes_all_eight(responses):
    figures = paper_figures(**responses)
    assert tuple(figures) == FIGURE_NAMES
    titles = [fig.get_suptitle() for fig in figures.values()]
    assert len(set(titles)) == 8
    for fig in figures.values():
        check_labelled(fig)
        assert any('[s]' in label for label in time_labels(fig))
