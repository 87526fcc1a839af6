"""The figure functions: what a reader of each figure sees, and its facts.

One short run of the three loops (two set-points, 1 s each) and its step
resolved on a fine grid feed every test; the full scenario is exercised
once in ``test_cli.py``.
"""

import control as ct
import matplotlib.pyplot as plt
import numpy as np
import pytest
from matplotlib.figure import Figure

from systems import NOMINAL_GAINS, NOMINAL_PHYSICAL, NOMINAL_PLANT
from systems.analysis.estimates import estimate_travel, estimates_caption
from systems.analysis.metrics import lyapunov_rises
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
from systems.studies.paper import DETAIL_STEP, run_paper_scenario


@pytest.fixture(scope='module', autouse=True)
def headless():
    plt.switch_backend('Agg')


@pytest.fixture(scope='module')
def runs():
    return run_paper_scenario(setpoints=(1.0, -0.5), hold=1.0)


@pytest.fixture(scope='module')
def nominal_runs():
    return run_paper_scenario('nominal', setpoints=(1.0, -0.5), hold=1.0)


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


def suptitle(fig):
    """The figure's title, as drawn."""
    return next(text for text in fig.texts
                if text.get_text() == fig.get_suptitle())


def check_labelled(fig):
    """Title, axis labels, legends whole and never straddling.

    The title lies whole inside the figure; every axes has a y label, and
    an x label where it shows x tick labels (numbers without a unit are
    unreadable).  A legend sits inside its axes, or outside them (above)
    and inside the figure: never across the frame.
    """
    assert isinstance(fig, Figure)
    assert fig.get_suptitle().strip()
    fig.canvas.draw()
    canvas = fig.bbox
    title = suptitle(fig).get_window_extent()
    assert (title.x0 >= canvas.x0 and title.x1 <= canvas.x1
            and title.y1 <= canvas.y1), 'the title runs off the figure'
    for ax in fig.axes:
        assert ax.get_ylabel().strip(), 'an axis without a y label'
        numbered = ax.xaxis.get_visible() and any(
            tick.get_visible() and tick.get_text()
            for tick in ax.get_xticklabels())
        assert ax.get_xlabel().strip() or not numbered, (
            f'the axes of {ax.get_ylabel()!r} has x numbers and no x label')
        legend = ax.get_legend()
        if legend is None:
            continue
        box, frame = legend.get_window_extent(), ax.get_window_extent()
        inside = (box.x0 >= frame.x0 - 1 and box.x1 <= frame.x1 + 1
                  and box.y0 >= frame.y0 - 1 and box.y1 <= frame.y1 + 1)
        above = box.y0 >= frame.y1 - 1 and box.y1 <= canvas.y1 + 1
        assert inside or above, (
            f'the legend of {ax.get_ylabel()!r} straddles its axes')
    assert any(ax.get_legend() is not None for ax in fig.axes)


def response(time, outputs, v=None):
    """A response with the given outputs (and set-point `v`)."""
    t = np.asarray(time, dtype=float)
    v = np.zeros_like(t) if v is None else np.broadcast_to(v, t.shape)
    return ct.TimeResponseData(
        t, np.vstack([np.broadcast_to(y, t.shape) for y in outputs.values()]),
        inputs=v[np.newaxis], output_labels=list(outputs),
        input_labels=['v'])


def estimates_response(start, end, excursion=None):
    """Estimates moving linearly from `start` to `end` (fractions of the
    true values), with a bump of `excursion` in the middle."""
    t = np.linspace(0, 2, 201)
    true = {'a1': NOMINAL_PLANT['a1'], 'a2': NOMINAL_PLANT['a2'],
            'b0': NOMINAL_PLANT['b0'], 'p': 1 / NOMINAL_PLANT['b0']}
    bump = np.exp(-((t - 1) / 0.1)**2)
    outputs = {}
    for key, value in true.items():
        path = start + (end - start) * t / 2
        if excursion is not None:
            path = path + excursion * bump
        outputs[f'{key}_hat'] = value * path
    return response(t, outputs)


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
    # The set-point steps at the step's instant (given as steps): the
    # old level before it, the new one from it on.
    v = np.asarray(fine.inputs['v'])
    assert np.all(v[t < step - 1e-12] == v[0])
    assert np.all(v[t >= step - 1e-12] == v[-1]) and v[0] != v[-1]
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
    whole, close, lag, _ = fig.axes
    # The 1/e band is on the current error's axis, not the voltage's.
    texts = ' '.join(legend_texts(lag))
    assert f'1/e of it in {1e3 * decay:.1f} ms' in texts
    assert '$L/k_p$' in texts
    assert '[A]' in lag.get_ylabel() and 'i_{ref} - i' in lag.get_ylabel()
    assert not any('1/e' in text for text in legend_texts(close))
    assert line_with(lag, error)
    level = [line for line in lag.get_lines()
             if np.allclose(np.abs(line.get_ydata()),
                            np.abs(error[peak]) / np.e)]
    assert level, 'the 1/e level of the peak is drawn'


def test_voltage_marks_spikes_and_zooms_on_the_step(runs):
    resp = runs.adaptive
    fig = plot_voltage(resp, runs.step_detail, drive_limit=DRIVE_LIMIT)
    check_labelled(fig)
    whole, close, lag, setpoint = fig.axes
    assert '[V]' in whole.get_ylabel() and '[s]' in whole.get_xlabel()
    assert '[ms]' in lag.get_xlabel() and '[rad]' in setpoint.get_ylabel()
    assert close.get_xlabel() == lag.get_xlabel()    # both in ms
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
    assert fig.get_supxlabel() == estimates_caption(resp, NOMINAL_PLANT)


def percent(fraction):
    value = 100 * fraction
    return f'{value:.3g} %' if value >= 1 else f'{value:.2g} %'


@pytest.mark.parametrize('which', ['half', 'nominal'])
def test_estimates_caption_is_written_from_the_data(which, runs,
                                                    nominal_runs):
    resp = (runs if which == 'half' else nominal_runs).adaptive
    caption = estimates_caption(resp)
    travel = estimate_travel(resp)
    true = {'a1': NOMINAL_PLANT['a1'], 'a2': NOMINAL_PLANT['a2'],
            'b0': NOMINAL_PLANT['b0'], 'p': 1 / NOMINAL_PLANT['b0']}
    flat = ' '.join(caption.split())
    for t in travel:
        estimate = np.asarray(resp.outputs[f'{t.name}_hat'])
        scale = abs(true[t.name])
        assert t.start == pytest.approx(abs(estimate[0] - true[t.name])
                                        / scale)
        assert t.end == pytest.approx(abs(estimate[-1] - true[t.name])
                                      / scale)
        assert t.excursion == pytest.approx(
            np.max(np.abs(estimate - estimate[0])) / scale)
        assert (f'{t.name} {percent(t.start)} -> {percent(t.end)} '
                f'({percent(t.excursion)})') in flat
    if which == 'nominal':
        assert 'start at the true values' in flat
        for claim in ('far', 'persistently', 'adaptation gain'):
            assert claim not in flat
    else:
        # Half the true values: a2 and b0 barely move, p moves and comes
        # back; both causes are named, each beside the estimates it fits.
        assert all(t.end > 0.4 for t in travel)
        assert 'start at the true values' not in flat
        assert 'persistently exciting' in flat and 'adaptation gain' in flat
        assert 'to make the tracking error vanish' in flat


def test_estimates_caption_names_only_the_causes_the_data_shows():
    converging = ' '.join(estimates_caption(
        estimates_response(0.5, 1.0)).split())
    assert 'a1, a2, b0 and p converge, to within 0 %' in converging
    for claim in ('persistently', 'adaptation gain', 'vanish'):
        assert claim not in converging
    still = ' '.join(estimates_caption(
        estimates_response(0.5, 0.5)).split())
    assert 'barely move' in still and 'adaptation gain' in still
    assert 'persistently' not in still
    wandering = ' '.join(estimates_caption(
        estimates_response(0.5, 0.5, excursion=0.3)).split())
    assert 'persistently exciting' in wandering
    assert 'adaptation gain' not in wandering
    at_truth = ' '.join(estimates_caption(
        estimates_response(1.0, 1.0)).split())
    assert 'start at the true values and end within 0 %' in at_truth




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


def test_comparison_title_fits_with_long_labels(runs):
    loops = {'adaptive, interlaced design with its observer': runs.adaptive,
             'PID baseline with a feedforward of gravity': runs.pid,
             'adaptive with an ideal current source': runs.adaptive_ideal}
    fig = plot_comparison(loops)
    check_labelled(fig)
    fig.canvas.draw()
    title = suptitle(fig)
    assert all(name in title.get_text() for name in loops)
    assert title.get_window_extent().width <= fig.bbox.width
    # The title's lines stand above the panels, not over them.
    top = max(ax.get_tightbbox().y1 for ax in fig.axes)
    assert title.get_window_extent().y0 >= top - 1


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
    # Figure 4 has the resolved step: voltage and current error (and the
    # set-point's right axis).
    assert len(figures['4_voltage'].axes) == 4


def test_lyapunov_of_one_loop_that_never_rises_says_so(runs):
    fig = plot_lyapunov({'ideal current': runs.adaptive_ideal})
    check_labelled(fig)
    rises = fig.axes[1]
    assert 'never rises' in ' '.join(t.get_text() for t in rises.texts)
    assert legend_texts(rises) == ['ideal current: never rises']


def test_tracking_keeps_the_horizontal_line_off_the_frame():
    t = np.linspace(0, 2, 401)
    theta = 1.5 * (1 - np.exp(-3 * t))          # up to 1.5, below pi/2
    fig = plot_tracking(response(t, {'theta': theta, 'yr': theta}, 1.5))
    ax, = fig.axes
    low, high = ax.get_ylim()
    horizontal = [line for line in ax.get_lines()
                  if np.allclose(line.get_ydata(), np.pi / 2)]
    assert len(horizontal) == 1
    assert high - np.pi / 2 > 0.03 * (high - low)
    # -pi/2 is far from the curves: not drawn, the curves not squeezed.
    assert low > -0.5


def test_voltage_spikes_and_labels_are_whole_and_not_hidden(runs):
    fig = plot_voltage(runs.adaptive, runs.step_detail,
                       drive_limit=DRIVE_LIMIT)
    fig.canvas.draw()
    whole = fig.axes[0]
    frame = whole.get_window_extent()
    legends = [ax.get_legend().get_window_extent() for ax in fig.axes
               if ax.get_legend() is not None]
    spikes, = [line for line in whole.get_lines()
               if line.get_marker() == 'o']
    assert not spikes.get_clip_on()
    points = whole.transData.transform(spikes.get_xydata())
    assert len(points) >= 2                    # at t = 0 and at the step
    for x, y in points:
        assert frame.y0 < y < frame.y1
        assert not any(box.contains(x, y) for box in legends)
    labels = [text for text in whole.texts if text.get_text().endswith(' V')]
    assert len(labels) == len(points)
    for label in labels:
        box = label.get_window_extent()
        assert frame.x0 <= box.x0 and box.x1 <= frame.x1
        assert frame.y0 <= box.y0 and box.y1 <= frame.y1
        assert not any(box.overlaps(legend) for legend in legends)


def test_lyapunov_marker_at_the_start_is_inside_the_axes(runs):
    fig = plot_lyapunov({'motor and PI loop': runs.adaptive})
    level = fig.axes[0]
    start, end = level.get_xlim()
    t = np.asarray(runs.adaptive.time)
    assert start < t[0] and end == t[-1]
    fig.canvas.draw()
    frame = level.get_window_extent()
    marks = [line for line in level.get_lines()
             if line.get_marker() == '^' and len(line.get_xdata())]
    x0 = level.transData.transform((t[0], 0))[0]
    size = max(line.get_markersize() for line in marks) * fig.dpi / 72
    assert x0 - size / 2 >= frame.x0
