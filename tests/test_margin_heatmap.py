"""The heat map of a requirement's margin: every failure red and every
pass blue, however small, and the boundary along the cells' edges.

The reports here are made by hand (`VerifyReport` of given margins): what
is drawn follows from the margins alone.
"""

import matplotlib
import numpy as np
import pytest
from matplotlib.collections import LineCollection

from systems.figures.margins import margin_heatmap, sign_edges
from systems.requirements import peak
from systems.requirements.report import VerifyReport

matplotlib.use('Agg')

PAYLOADS, FRICTIONS = (0.0, 1.0, 3.0), (1.0, 5.0)
#: margins[friction level][payload level], in V: a large pass next to a
#: small failure, a margin of exactly 0 (the limit met), a run that
#: diverged.
MARGINS = np.array([[113.0, -0.7, 0.0],
                    [2.0, -7.0, -np.inf]])


def report_of(margins):
    """A report of one loop over payload x friction with these margins."""
    values = [{'payload': p, 'friction': f} for f in FRICTIONS
              for p in PAYLOADS]
    return VerifyReport(
        loops=('adaptive',), variants=[dict(v) for v in values],
        requirements=(('voltage', peak('u', 24.0)),),
        margins=np.asarray(margins, dtype=float).reshape(1, -1, 1),
        errors=((None,) * len(values),), resolution=None, records=[],
        values=(tuple(values),))


def test_sign_edges_lie_between_a_pass_and_a_failure():
    # Cell centres on the integers: edges on the half-integers.
    edges = sign_edges(MARGINS)
    assert sorted(edges) == sorted([
        ((0.5, -0.5), (0.5, 0.5)),      # 113 | -0.7, bottom row
        ((1.5, -0.5), (1.5, 0.5)),      # -0.7 | 0 (0 is met)
        ((0.5, 0.5), (0.5, 1.5)),       # 2 | -7, top row
        ((1.5, 0.5), (2.5, 0.5)),       # 0 below -inf
    ])
    # Same-sign neighbours (-0.7 below -7) share no boundary.
    assert ((0.5, 0.5), (1.5, 0.5)) not in edges


def test_no_edge_next_to_a_cell_without_a_run():
    assert sign_edges([[1.0, np.nan, -1.0]]) == []
    assert sign_edges([[1.0, 2.0], [3.0, 4.0]]) == []


@pytest.fixture(scope='module')
def panel():
    fig = margin_heatmap(report_of(MARGINS), 'voltage')
    ax = next(ax for ax in fig.axes if ax.get_title() == 'adaptive')
    yield ax
    matplotlib.pyplot.close(fig)


def cell_colours(ax):
    image = ax.images[0]
    return image.to_rgba(image.get_array())[..., :3]


def test_a_small_failure_is_red_next_to_a_large_pass(panel):
    colours = cell_colours(panel)
    red, blue = colours[..., 0], colours[..., 2]
    fails = np.array([[False, True, False], [False, True, True]])
    # Every failing cell is redder than blue, every passing one bluer,
    # and none is near white, the -0.7 V failure included.
    assert np.all((red > blue + 0.1) == fails)
    assert np.all((blue > red + 0.1) == ~fails)
    assert np.min(np.linalg.norm(1.0 - colours, axis=-1)) > 0.3
    # Deeper with the size of the margin: -7 V deeper than -0.7 V.
    assert colours[1, 1].sum() < colours[0, 1].sum()


def test_the_boundary_is_drawn_on_the_cell_edges(panel):
    lines = [c for c in panel.collections if isinstance(c, LineCollection)]
    assert len(lines) == 1
    drawn = sorted(tuple(map(tuple, segment))
                   for segment in lines[0].get_segments())
    assert drawn == sorted(sign_edges(MARGINS))
    points = np.concatenate(lines[0].get_segments())
    assert np.all(np.mod(points, 1.0) == 0.5)


def test_every_cell_says_its_margin(panel):
    texts = [text.get_text() for text in panel.texts]
    assert texts == ['113', '-0.7', '0', '2', '-7', 'x']


def test_a_map_that_all_passes_has_no_boundary():
    fig = margin_heatmap(report_of(np.abs(MARGINS[np.isfinite(MARGINS)])
                                   .tolist() + [1.0]), 'voltage')
    ax = next(ax for ax in fig.axes if ax.get_title() == 'adaptive')
    assert not ax.collections
    colours = cell_colours(ax)
    assert np.all(colours[..., 2] > colours[..., 0])
    matplotlib.pyplot.close(fig)
