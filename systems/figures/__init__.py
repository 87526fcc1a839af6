"""Figures: pictures of responses and reports, one function per figure.

Each function takes closed-loop responses (`TimeResponseData` from
`systems.simulate`) or a report and returns a `matplotlib.figure.Figure`
with a title, axis labels with units and a legend.  They are made with
`matplotlib.pyplot`, so that a notebook shows them; a script saving many
of them should close each one (``plt.close(fig)``) after saving it.

Modules, by figure (each draws with `style`, the one style module):

* `responses`: figures 1, 2, 3, 5 and 7 (tracking, tracking error,
  current, observer error, loops compared);
* `voltage`: figure 4, the motor voltage and one step resolved;
* `estimates`: figure 6, the estimates, captioned from their data
  (`systems.analysis.estimates`);
* `lyapunov`: figure 8, the Lyapunov function V2;
* `paper_set`: the paper's eight figures by file name (`paper_figures`);
* `margins`: heat maps of a requirement's margin over two factors;
* `block_diagram`: a loop's block diagram, drawn from the loop object;
* `style`: styles, axes, labels.

A new figure is one function in the module of its kind (or a new module
here) and one line below.
"""

from systems import lazy
from systems.figures.block_diagram import plot_block_diagram
from systems.figures.estimates import plot_estimates
from systems.figures.lyapunov import plot_lyapunov
from systems.figures.margins import margin_heatmap
from systems.figures.paper_set import FIGURE_NAMES, paper_figures
from systems.figures.responses import (
    plot_comparison,
    plot_current,
    plot_observer_error,
    plot_tracking,
    plot_tracking_error,
)
from systems.figures.voltage import DRIVE_LIMIT, plot_voltage

__all__ = ['plot_tracking', 'plot_tracking_error', 'plot_current',
           'plot_voltage', 'plot_observer_error', 'plot_estimates',
           'plot_comparison', 'plot_lyapunov', 'paper_figures',
           'margin_heatmap', 'plot_block_diagram', 'FIGURE_NAMES',
           'DRIVE_LIMIT']

__getattr__ = lazy.attributes(__name__)
