"""The notebooks' sliders: each callback redraws what its lesson shows."""

import base64
import re
import sys

import matplotlib.pyplot as plt
import numpy as np
import pytest

from systems import widgets


@pytest.fixture(scope='module', autouse=True)
def headless():
    plt.switch_backend('Agg')


def ydata(explorer):
    """Every line's data, to compare before and after an update."""
    return [np.array(line.get_ydata(), dtype=float).copy()
            for ax in explorer.figure.axes for line in ax.get_lines()]


def titles(explorer):
    return ' '.join(ax.get_title() for ax in explorer.figure.axes)


def redraw(explorer, value):
    before, png = ydata(explorer), explorer.png
    explorer.update(value)
    after = ydata(explorer)
    # What a student sees: the rendered figure, new for the new value.
    assert explorer.png.startswith(b'\x89PNG\r\n\x1a\n')
    assert explorer.png != png
    print(f"{explorer.slider.description} = {value:g}: redrawn in "
          f"{explorer.redraw_time:.3f} s")
    changed = [b.shape != a.shape or not np.array_equal(b, a)
               for b, a in zip(before, after, strict=True)]
    return any(changed)


# explorer, values to try, text of the title for the last value
CASES = {
    'reference_speed_explorer': ((8.0, 2.0), '2 rad/s'),
    'payload_explorer': ((0.0, 3.0), 'payload x3'),
    'current_loop_explorer': ((5.0, 2.0), 'kp = 2 V/A'),
    'drive_limit_explorer': ((40.0, 30.0), 'u_max = 30 V'),
    'sensor_noise_explorer': ((0.0, 0.006), 'noise_std = 0.006 rad'),
    'sample_period_explorer': ((5.0, 2.0), 'T = 2 ms (500 Hz)'),
    'computation_delay_explorer': ((1.0, 0.0), 'PID, no delay: IAE'),
}


#: The digital explorers: a sampled loop restarts its solver at every
#: sample, a minute's work on the numpy path (marker many_runs).
DIGITAL = {'sample_period_explorer', 'computation_delay_explorer'}
many_runs = pytest.mark.many_runs


@pytest.fixture(scope='module', params=[
    pytest.param(name, marks=many_runs) if name in DIGITAL else name
    for name in sorted(CASES)])
def case(request):
    explorer = getattr(widgets, request.param)()
    yield request.param, explorer
    plt.close(explorer.figure)


def test_each_value_redraws_the_lines_and_says_the_value(case):
    name, explorer = case
    spec = explorer.slider
    assert spec.min <= spec.value <= spec.max and spec.step > 0
    assert explorer.value == spec.value, 'drawn at the first value'
    values, title = CASES[name]
    for value in values:
        assert spec.min <= value <= spec.max
        assert redraw(explorer, value), f'{name}: nothing changed'
        assert explorer.value == value and np.isfinite(explorer.redraw_time)
    assert title in titles(explorer)
    for ax in explorer.figure.axes:
        assert ax.get_ylabel()


def test_reference_speed_raises_the_current_peak():
    explorer = widgets.reference_speed_explorer()
    peaks = []
    for w in (2.0, 4.0, 8.0):
        explorer.update(w)
        current = explorer.figure.axes[1]
        peaks.append(np.max(np.abs(current.get_lines()[0].get_ydata())))
    assert peaks == sorted(peaks) and peaks[-1] > 2 * peaks[0]
    plt.close(explorer.figure)


def test_slow_current_loop_lets_v2_rise():
    explorer = widgets.current_loop_explorer()
    largest = {}
    for kp in (25.0, 2.0):
        explorer.update(kp)
        V = explorer.figure.axes[0].get_lines()[0].get_ydata()
        largest[kp] = np.max(V)
    # From the true estimates V2(0) = 0: the nominal loop keeps it below
    # 1e-4, the 12.5 ms loop lets it grow to order 1 (notebook 03).
    assert largest[25.0] < 1e-4 < 1e-2 < largest[2.0]
    plt.close(explorer.figure)


def test_drive_limit_is_drawn_and_holds():
    explorer = widgets.drive_limit_explorer()
    explorer.update(30.0)
    voltage = explorer.figure.axes[1]
    limits = [line for line in voltage.get_lines()
              if np.allclose(np.abs(line.get_ydata()), 30.0)]
    assert len(limits) == 2
    for line in voltage.get_lines()[:2]:
        assert np.max(np.abs(line.get_ydata())) <= 30.0 + 1e-9
    plt.close(explorer.figure)


def shown_png(out):
    """The PNG an output widget shows: its one figure."""
    figure, = [item for item in out.outputs if 'data' in item]
    return base64.b64decode(figure['data']['image/png'])


def test_interact_gives_a_slider_or_the_figure(monkeypatch):
    explorer = widgets.payload_explorer()
    box = widgets.interact(explorer)
    ipywidgets = pytest.importorskip('ipywidgets')
    assert isinstance(box, ipywidgets.VBox)
    slider, out = box.children
    assert (slider.min, slider.max, slider.value) == (0.0, 3.0, 1.0)
    assert shown_png(out) == explorer.png
    slider.value = 2.0                     # what a student's drag does
    assert explorer.value == 2.0
    assert 'payload x2' in titles(explorer)
    assert shown_png(out) == explorer.png  # the figure under it, redrawn
    # Without ipywidgets: the figure alone, at the slider's first value.
    monkeypatch.setitem(sys.modules, 'ipywidgets', None)
    assert widgets.interact(widgets.payload_explorer()).__class__.__name__ \
        == 'Figure'
    plt.close('all')


def test_a_failed_update_leaves_the_figure_as_it_was():
    """A payload the adaptive loop cannot hold diverges after the PID's
    line was redrawn: the update raises, and every line, title and limit
    is as it was (before, one line of two was redrawn under the old
    title)."""
    explorer = widgets.payload_explorer()
    before, words, png = ydata(explorer), titles(explorer), explorer.png
    limits = [(ax.get_xlim(), ax.get_ylim()) for ax in explorer.figure.axes]
    with pytest.raises(widgets.base.SimulationError, match='diverged'):
        explorer.update(1e6)
    assert all(np.array_equal(a, b, equal_nan=True) for a, b in
               zip(before, ydata(explorer), strict=True))
    assert titles(explorer) == words
    assert [(ax.get_xlim(), ax.get_ylim())
            for ax in explorer.figure.axes] == limits
    assert (explorer.value, explorer.png) == (1.0, png)
    plt.close(explorer.figure)


def test_interact_shows_a_failed_update_under_the_figure():
    ipywidgets = pytest.importorskip('ipywidgets')
    explorer = widgets.payload_explorer()
    box = widgets.interact(explorer)
    assert isinstance(box, ipywidgets.VBox)
    slider, out = box.children
    slider.max = 1e6
    slider.value = 1e6
    assert explorer.value == 1.0          # the figure as it was
    assert shown_png(out) == explorer.png
    shown = ' '.join(str(item.get('text', '')) for item in out.outputs)
    assert 'DivergenceError' in shown and 'payload x' in shown
    plt.close('all')


@pytest.mark.parametrize('step, decimals', [(0.001, 3), (0.25, 2), (0.5, 1),
                                            (2.0, 0), (10.0, 0), (1e-4, 4)])
def test_readout_format_has_the_decimals_of_the_step(step, decimals):
    assert widgets.readout_format(step) == f'.{decimals}f'


def test_every_slider_reads_each_step_differently(case):
    _, explorer = case
    spec = explorer.slider
    steps = np.arange(spec.min, spec.max + spec.step / 2, spec.step)
    shown = [format(value, spec.readout_format) for value in steps]
    assert len(set(shown)) == len(shown), shown
    # The readout shows the value itself, not a rounded neighbour.
    assert all(float(text) == pytest.approx(value)
               for text, value in zip(shown, steps, strict=True))


def test_interact_gives_the_slider_its_readout_format():
    ipywidgets = pytest.importorskip('ipywidgets')
    box = widgets.interact(widgets.sensor_noise_explorer())
    slider = box.children[0]
    assert isinstance(slider, ipywidgets.FloatSlider)
    assert slider.readout_format == '.3f'
    assert format(slider.value, slider.readout_format) == '0.002'
    plt.close('all')


def test_noise_spread_is_measured_after_the_move_settled():
    explorer = widgets.sensor_noise_explorer()
    start, end = widgets.NOISE_WINDOW
    assert 0 < start < end <= widgets.NOISE_HOLD
    window = f'over {start:g}-{end:g} s'
    spreads = {}
    for noise_std in (0.0, 0.002):
        explorer.update(noise_std)
        title = explorer.figure.axes[0].get_title()
        assert window in title
        spreads[noise_std] = [float(x) for x in
                              re.findall(r'(\d+\.\d+) A', title)]
    # Without noise nothing is left of the move in the window; with
    # 0.002 rad the spread is the noise's, tenths of an ampere.
    assert spreads[0.0] == [0.0, 0.0]
    assert min(spreads[0.002]) > 0.1
    plt.close(explorer.figure)


def lines_of(ax):
    """The lines of an axes that hold data: label -> (x, y)."""
    return {line.get_label(): (np.asarray(line.get_xdata(), dtype=float),
                               np.asarray(line.get_ydata(), dtype=float))
            for line in ax.get_lines()}


@many_runs
def test_a_faster_sample_approaches_the_continuous_loop():
    explorer = widgets.sample_period_explorer()
    adaptive = explorer.figure.axes[0]
    gaps = {}
    for period_ms in (4.0, 1.0):
        explorer.update(period_ms)
        lines = lines_of(adaptive)
        continuous, digital = lines['continuous'][1], lines['digital'][1]
        gaps[period_ms] = np.max(np.abs(digital - continuous))
        assert f'T = {period_ms:g} ms' in adaptive.get_title()
    # Forward Euler is first order: a quarter of the period, about a
    # quarter of the distance to the continuous loop.
    assert gaps[1.0] < 0.5 * gaps[4.0]
    plt.close(explorer.figure)


@many_runs
def test_a_diverging_digital_loop_is_named_and_its_lines_emptied():
    explorer = widgets.sample_period_explorer()
    adaptive, pid, voltage = explorer.figure.axes
    explorer.update(10.0)        # forward Euler of the PID's filter: > 4 ms
    assert 'PID, T = 10 ms (100 Hz): diverged at t = ' in pid.get_title()
    assert 'PID diverged' in voltage.get_title()
    assert lines_of(pid)['digital'][1].size == 0
    assert lines_of(pid)['continuous'][1].size > 0     # still shown
    assert lines_of(voltage)['PID, digital'][1].size == 0
    # The other loop is drawn as usual, and the figure rendered.
    assert 'adaptive, T = 10 ms (100 Hz): IAE' in adaptive.get_title()
    assert np.all(np.isfinite(lines_of(adaptive)['digital'][1]))
    assert explorer.png.startswith(b'\x89PNG')
    # Back to a period where it runs: its lines come back.
    explorer.update(1.0)
    assert 'diverged' not in pid.get_title()
    assert lines_of(pid)['digital'][1].size > 0
    plt.close(explorer.figure)


@many_runs
def test_one_period_of_delay_tips_the_pid_over_at_4_ms():
    explorer = widgets.computation_delay_explorer(period=0.004)
    spec = explorer.slider
    assert (spec.min, spec.max, spec.step, spec.value) == (0, 1, 1, 0)
    adaptive, pid, _ = explorer.figure.axes
    # Without delay the solid lines are the dashed ones.
    for ax in (adaptive, pid):
        lines = lines_of(ax)
        np.testing.assert_array_equal(lines['no delay'][1],
                                      lines["the slider's delay"][1])
    explorer.update(1.0)
    assert 'PID, one period of delay: diverged at t = ' in pid.get_title()
    assert 'adaptive, one period of delay: IAE' in adaptive.get_title()
    assert 'Computation delay at T = 4 ms' in explorer.figure.texts[0] \
        .get_text()
    plt.close(explorer.figure)
