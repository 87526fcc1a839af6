"""Fast simulation of interconnected loops: one pass per right-hand side.

python-control evaluates an `InterconnectedSystem` by sweeping every
block's output function until the internal signals stop changing, on
every right-hand-side call, and rebuilds the outputs afterwards with one
such evaluation per time point.  `numpy_loop` reads the same
interconnect and what its blocks declare (`blocks.declaration`: direct
feedthrough, kernels) and derives, once, a `Diagram`: an evaluation order
in which one evaluation of each block per call suffices, and the cycles
that python-control's conservative reading of plain blocks makes, which
are swept as python-control sweeps them.  `NumpyLoop.simulate` then
integrates with `scipy.integrate.solve_ivp` exactly the equations
python-control integrates, and `NumpyLoop.simulate_batch` integrates
many parameter variants together as one system.  At the start of every
run the blocks declared without feedthrough are probed
(`probe_feedthrough`); an algebraic loop raises `AlgebraicLoopError`, a
solver failure `SimulationError` (both of `systems.errors`).

Parameters follow python-control exactly: each block sees
``{**block.params, **loop.params, **params}``.

Modules, by job:

* `graph`: the diagram (`Diagram`: blocks, signals, stages), the
  feedthrough cycles of a loop;
* `order`: the evaluation order and its cycle stages;
* `params`: python-control's parameter merge, packing for kernels, the
  variant axis;
* `inputs`: time points, inputs, initial states, interpolation;
* `evaluate`: block evaluation on floats (one run's right-hand side);
* `columns`: block evaluation over columns (time points, variants);
* `probe`: the check of declared feedthrough at the start of a run;
* `jacobian`: the Jacobian's structure, bands, finite differences;
* `stepping`: the stepping loop and its step check;
* `results`: outputs rebuilt, `TimeResponseData`;
* `batch`: variants integrated together;
* `loop`: `numpy_loop` and the `NumpyLoop` facade.
"""

from .graph import (
    BlockSlice,
    Diagram,
    Gather,
    NotCompilableError,
    Stage,
    feedthrough_cycles,
)
from .loop import NumpyLoop, numpy_loop
from .probe import probe_feedthrough
from .stepping import SOLVE_IVP_ONLY, VariantsFailedError, with_step_check

__all__ = ['numpy_loop', 'NumpyLoop', 'Diagram', 'BlockSlice', 'Stage',
           'Gather', 'NotCompilableError', 'VariantsFailedError',
           'feedthrough_cycles', 'probe_feedthrough', 'with_step_check',
           'SOLVE_IVP_ONLY']
