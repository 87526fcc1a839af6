"""Sliders for the notebooks: one parameter, one figure, redrawn.

Each ``*_explorer`` function builds a figure for one lesson and returns an
`Explorer`: ``explorer.update(value)`` simulates again with `simulate`
(the toolbox's fastest path) and redraws the figure's lines in place;
`interact` puts a slider (ipywidgets) in front of it.  Without ipywidgets
(or headless) `interact` shows the figure at the slider's first value,
so a notebook runs anywhere; the tests call `update` directly.  Each
slider's readout shows the decimals of its step (`readout_format`).

Modules, by job:

* `base`: `Slider`, `Explorer`, `interact`, `readout_format` and the
  helpers every explorer is drawn with;
* `lessons`: the explorers of notebooks 01 to 04,
  `reference_speed_explorer` (01: the reference model's speed against
  the current peaks it takes), `payload_explorer` (02: the payload
  against both loops' response to a small step), `current_loop_explorer`
  (03: the current loop's ``kp`` against the Lyapunov function V2),
  `drive_limit_explorer` and `sensor_noise_explorer` (04: the drive's
  voltage limit and the angle sensor's noise);
* `digital`: the explorers of notebook 06, `sample_period_explorer` (the
  sample period of the digital adaptive loop and PID against their
  continuous versions) and `computation_delay_explorer` (a computation
  delay of one period, at a chosen period).

A new explorer is one function in the module of its notebook (or a new
module here) and one name below.
"""

from systems import lazy
from systems.widgets.base import (
    PNG_DPI,
    Explorer,
    Slider,
    interact,
    readout_format,
)
from systems.widgets.digital import (
    computation_delay_explorer,
    sample_period_explorer,
)
from systems.widgets.lessons import (
    NOISE_HOLD,
    NOISE_WINDOW,
    current_loop_explorer,
    drive_limit_explorer,
    payload_explorer,
    reference_speed_explorer,
    sensor_noise_explorer,
)

__all__ = ['Explorer', 'Slider', 'readout_format', 'interact',
           'reference_speed_explorer',
           'payload_explorer', 'current_loop_explorer',
           'drive_limit_explorer', 'sensor_noise_explorer', 'PNG_DPI',
           'NOISE_HOLD', 'NOISE_WINDOW', 'sample_period_explorer',
           'computation_delay_explorer']

__getattr__ = lazy.attributes(__name__)
