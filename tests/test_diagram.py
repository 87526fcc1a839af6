"""The block diagram is the loop's own connection structure."""

from itertools import pairwise

import matplotlib.pyplot as plt
import pytest
from matplotlib.transforms import Bbox

import systems
from systems.figures.block_diagram import plot_block_diagram, signal_edges


def test_edges_of_the_adaptive_loop():
    edges = signal_edges(systems.adaptive_loop())
    assert edges[('v (input)', 'reference')] == ['v']
    assert edges[('adaptive_law', 'kfilters')] == ['i_ref', 'n1', 'n2']
    assert edges[('arm', 'motor')] == ['omega']
    assert edges[('current_pi', 'motor')] == ['u']
    # The monitor observes and feeds nothing; no controller reads omega.
    assert not [key for key in edges if key[0] == 'monitor']
    for (_, destination), signals in edges.items():
        if destination in ('adaptive_law', 'kfilters'):
            assert 'omega' not in signals


def test_the_pid_loop_swaps_only_the_controller():
    adaptive = set(signal_edges(systems.adaptive_loop(monitor=False)))
    pid = set(signal_edges(systems.pid_loop()))
    plant = {('arm', 'motor'), ('motor', 'arm'), ('motor', 'current_pi'),
             ('current_pi', 'motor'), ('v (input)', 'reference')}
    assert plant <= adaptive and plant <= pid
    assert ('pid', 'current_pi') in pid


def test_plot_has_a_box_per_block():
    loop = systems.pid_loop()
    fig = plot_block_diagram(loop)
    texts = {t.get_text() for t in fig.axes[0].texts}
    assert {b.name for b in loop.syslist} | {'v (input)'} <= texts
    assert 'pid_loop' in fig.axes[0].get_title()


LOOPS = {'adaptive with its monitor': lambda: systems.adaptive_loop(),
         'ideal current': lambda: systems.adaptive_loop(ideal_current=True),
         'without the monitor': lambda: systems.adaptive_loop(monitor=False),
         'PID': lambda: systems.pid_loop()}


@pytest.fixture(scope='module', autouse=True)
def headless():
    plt.switch_backend('Agg')


@pytest.fixture(params=LOOPS, scope='module')
def drawn(request):
    """A drawn diagram: its arrows, block frames, block names, labels."""
    loop = LOOPS[request.param]()
    fig = plot_block_diagram(loop)
    fig.canvas.draw()
    ax, = fig.axes
    names = {b.name for b in loop.syslist} | {'v (input)'}
    arrows = [line.get_transform().transform_path(line.get_path())
              for line in ax.get_lines()]
    frames = [patch.get_window_extent() for patch in ax.patches]
    labels = [t for t in ax.texts
              if t.get_text() and t.get_text() not in names]
    yield loop, fig, arrows, frames, labels
    plt.close(fig)


def shrunk(box, pixels=1.5):
    return Bbox.from_extents(box.x0 + pixels, box.y0 + pixels,
                             box.x1 - pixels, box.y1 - pixels)


def test_every_arrow_has_its_label(drawn):
    loop, _, arrows, _, labels = drawn
    edges = signal_edges(loop)
    assert len(arrows) == len(edges)
    assert sorted(t.get_text() for t in labels) == sorted(
        ', '.join(s) if len(s) <= 4 else f'{s[0]}, ..., {s[-1]} ({len(s)})'
        for s in edges.values())


def test_no_label_sits_on_an_arrow_or_a_crossing(drawn):
    _, _, arrows, _, labels = drawn
    for label in labels:
        box = label.get_window_extent()
        assert not any(path.intersects_bbox(box, filled=False)
                       for path in arrows), (
            f'the label {label.get_text()!r} lies on an arrow')


def test_labels_are_apart_from_blocks_and_one_another(drawn):
    _, fig, _, frames, labels = drawn
    boxes = [label.get_window_extent() for label in labels]
    for k, box in enumerate(boxes):
        assert fig.bbox.contains(box.x0, box.y0)
        assert fig.bbox.contains(box.x1, box.y1)
        assert not any(box.overlaps(frame) for frame in frames)
        assert not any(box.overlaps(other) for other in boxes[k + 1:]), (
            f'the label {labels[k].get_text()!r} overlaps another')


def test_no_arrow_passes_through_a_block(drawn):
    _, _, arrows, frames, _ = drawn
    for path in arrows:
        assert not any(path.intersects_bbox(shrunk(frame), filled=False)
                       for frame in frames)


def test_no_arrow_runs_along_another(drawn):
    _, _, arrows, _, _ = drawn
    runs = [(round(p[axis], 1), sorted((p[1 - axis], q[1 - axis])), k)
            for k, path in enumerate(arrows)
            for p, q in pairwise(path.vertices)
            for axis in (0, 1) if abs(p[axis] - q[axis]) < 0.1]
    for k, (level, (low, high), arrow) in enumerate(runs):
        for other, (a, b), second in runs[k + 1:]:
            assert not (other == level and arrow != second
                        and min(high, b) - max(low, a) > 1), (
                'two arrows share a run')
