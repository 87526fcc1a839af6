"""What every explorer is made of: the slider, the figure, `interact`.

An `Explorer` is a figure that one parameter redraws: ``draw(value)``
simulates and sets the lines' data and the titles in place, and
`Explorer.update` renders the figure as PNG (what `interact` shows).  A
draw that fails (a run that diverges, a value a block refuses) leaves
the figure as it was: `update` puts back what the draw had changed and
raises its error, and `interact` shows the error under the figure.
The explorers of the lessons (`systems.widgets.lessons`,
`systems.widgets.digital`) are built on the helpers below: `stacked_axes`
(one column of axes on one time axis), `rescale` (limits to the new
data) and `drawn_explorer` (the explorer at its slider's first value).
"""

import base64
import io
import time
from collections.abc import Callable
from dataclasses import dataclass, field
from decimal import Decimal

import matplotlib.pyplot as plt
import numpy as np
from matplotlib.figure import Figure
from matplotlib.lines import Line2D
from matplotlib.text import Text

from systems.errors import SimulationError

__all__ = ['Explorer', 'Slider', 'readout_format', 'interact', 'PNG_DPI',
           'stacked_axes', 'rescale', 'drawn_explorer']

#: Resolution of the rendered figures [dots per inch].
PNG_DPI = 100


def readout_format(step):
    """The format that shows a slider's value to the decimals of `step`.

    ``readout_format(0.001)`` is ``'.3f'``, ``readout_format(0.25)`` is
    ``'.2f'`` and ``readout_format(2.0)`` is ``'.0f'``: two values one
    step apart never read the same.
    """
    exponent = Decimal(repr(float(step))).normalize().as_tuple().exponent
    return f'.{max(0, -exponent)}f'


@dataclass(frozen=True)
class Slider:
    """A slider's range: ``min <= value <= max`` in steps of `step`.

    Its `readout_format` shows the value to the decimals of the step.
    """

    description: str
    min: float
    max: float
    step: float
    value: float

    @property
    def readout_format(self):
        """Format of the value's readout (`readout_format` of the step)."""
        return readout_format(self.step)


@dataclass
class Explorer:
    """A figure that one parameter redraws.

    Attributes
    ----------
    figure : Figure
        The figure; its lines are updated in place.
    slider : Slider
        The parameter's range and first value.
    draw : callable
        ``draw(value)``: simulate and set the lines' data and the titles.
    value : float
        The value last drawn.
    png : bytes
        The figure for that value, rendered as PNG (what `interact` shows).
    redraw_time : float
        Seconds the last `update` took: simulations and rendering.
    """

    figure: Figure
    slider: Slider
    draw: Callable = field(repr=False)
    value: float = np.nan
    png: bytes = field(default=b'', repr=False)
    redraw_time: float = np.nan

    def update(self, value):
        """Simulate for `value`, redraw and render; returns the figure.

        Raises
        ------
        Exception
            What the draw raised (a `SimulationError` for a run that
            failed, a `ValueError` for a value a block refuses); the
            figure, `value` and `png` are then as they were.
        """
        tic = time.perf_counter()
        before = _Look(self.figure)
        try:
            self.draw(float(value))
        except BaseException:
            before.restore()
            raise
        buffer = io.BytesIO()
        self.figure.savefig(buffer, format='png', dpi=PNG_DPI)
        self.png = buffer.getvalue()
        self.value, self.redraw_time = float(value), time.perf_counter() - tic
        return self.figure


class _Look:
    """What a draw changes in a figure, to put back: its lines' data, its
    texts (titles, labels) and its axes' limits."""

    def __init__(self, figure):
        self.lines = [(line, np.array(line.get_xdata(), copy=True),
                       np.array(line.get_ydata(), copy=True))
                      for line in figure.findobj(Line2D)]
        self.texts = [(text, text.get_text())
                      for text in figure.findobj(Text)]
        self.limits = [(ax, ax.get_xlim(), ax.get_ylim())
                       for ax in figure.axes]

    def restore(self):
        for line, x, y in self.lines:
            line.set_data(x, y)
        for text, words in self.texts:
            text.set_text(words)
        for ax, x, y in self.limits:
            ax.set_xlim(x)
            ax.set_ylim(y)


def drawn_explorer(fig, slider, draw):
    """The `Explorer` of `fig`, drawn at the slider's first value.

    The figure is closed for pyplot: `interact` (or its output widget)
    shows it, not the notebook's inline backend a second time.
    """
    plt.close(fig)
    explorer = Explorer(fig, slider, draw)
    explorer.update(slider.value)
    return explorer


def interact(explorer):
    """A slider in front of the explorer's figure, or the figure alone.

    Returns the ipywidgets box (slider and output) that a notebook cell
    shows; without ipywidgets, the figure at the slider's first value.
    """
    try:
        import ipywidgets as widgets
    except ImportError:
        return explorer.figure
    spec = explorer.slider
    slider = widgets.FloatSlider(
        value=spec.value, min=spec.min, max=spec.max, step=spec.step,
        readout_format=spec.readout_format,
        description=spec.description, continuous_update=False,
        style={'description_width': 'initial'},
        layout=widgets.Layout(width='60%'))
    out = widgets.Output()

    def show():
        # The output's state is set, not displayed into (``with out``):
        # nbclient (``jupyter nbconvert --execute``) echoes what is
        # displayed into an Output widget back to the kernel, and a kernel
        # still reading the last echo when jupyter_client interrupts it to
        # shut it down logs "KeyboardInterrupt caught in kernel".
        png = base64.b64encode(explorer.png).decode('ascii')
        out.outputs = ({'output_type': 'display_data', 'metadata': {},
                        'data': {'image/png': png, 'text/plain':
                                 f'<figure at {spec.description} = '
                                 f'{explorer.value:g}>'}},)

    def changed(change):
        try:
            explorer.update(change['new'])
        except (SimulationError, ValueError) as error:
            show()          # the figure as it was, the error below it
            out.append_stdout(f"{spec.description} = {change['new']:g}: "
                              f"{type(error).__name__}: {error}\n")
            return
        show()

    slider.observe(changed, names='value')
    show()
    return widgets.VBox([slider, out])


def stacked_axes(nrows, height=2.6, title=None):
    """A figure of `nrows` axes in one column, sharing the time axis.

    Returns the figure and the 1-D array of its axes (gridded, the last
    one labelled with time).
    """
    fig, axes = plt.subplots(nrows, 1, sharex=True, squeeze=False,
                             figsize=(8, height * nrows),
                             layout='constrained')
    for ax in axes.flat:
        ax.grid(True, alpha=0.3)
    axes[-1, 0].set_xlabel('time $t$ [s]')
    if title:
        fig.suptitle(title)
    return fig, axes[:, 0]


def rescale(*axes):
    """Set each axes' limits to the data its lines hold now."""
    for ax in axes:
        ax.relim()
        ax.autoscale_view()
