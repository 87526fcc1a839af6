"""What both evaluators read of a loop: its diagram and parameter merge.

The numpy path (`systems.simulation.numpy_path`) and the compiled path
(`systems.simulation.compiled`) evaluate the same interconnect in the same
order: `Diagram.of(loop)` reads the loop's blocks, signals and what the
blocks declare (`blocks.declaration`: feedthrough, kernels) and derives,
once, an evaluation order in which one evaluation of each block per call
suffices, with the cycles of direct feedthrough that are swept as
python-control sweeps them.

Modules, by job:

* `graph`: the diagram (`Diagram`: blocks, signals, stages), the
  feedthrough cycles of a loop;
* `order`: the evaluation order and its cycle stages;
* `params`: python-control's parameter merge, packing for kernels, the
  variant axis.
"""

from systems import lazy
from systems.simulation.diagram.graph import (
    BlockSlice,
    Diagram,
    Gather,
    Stage,
    feedthrough_cycles,
)

__all__ = ['Diagram', 'BlockSlice', 'Stage', 'Gather', 'feedthrough_cycles']

__getattr__ = lazy.attributes(__name__)
