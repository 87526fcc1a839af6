"""The numpy path: python-control's equations, one pass per right-hand side.

python-control evaluates an `InterconnectedSystem` by sweeping every
block's output function until the internal signals stop changing, on
every right-hand-side call, and rebuilds the outputs afterwards with one
such evaluation per time point.  `numpy_loop` reads the same
interconnect and what its blocks declare (`blocks.declaration`: direct
feedthrough, kernels) and takes, once, its `systems.simulation.diagram`:
an evaluation order
in which one evaluation of each block per call suffices, and the cycles
that python-control's conservative reading of plain blocks makes, which
are swept as python-control sweeps them.  `NumpyLoop.simulate` then
integrates with `scipy.integrate.solve_ivp` exactly the equations
python-control integrates, and `NumpyLoop.simulate_batch` integrates
many parameter variants together as one system.  At the start of every
run the blocks declared without feedthrough are probed
(`systems.simulation.probe`); an algebraic loop raises `AlgebraicLoopError`, a
solver failure `SimulationError` (both of `systems.errors`).

Parameters follow python-control exactly: each block sees
``{**block.params, **loop.params, **params}``.

Modules, by job:

* `inputs`: time points, inputs, initial states, interpolation;
* `evaluate`: block evaluation on floats (one run's right-hand side);
* `columns`: block evaluation over columns (time points, variants);
* `scalar_calls`: kernels that call ``math`` refused, naming them;
* `jacobian`: the Jacobian's structure, bands, finite differences;
* `stepping`: the stepping loop and its step check;
* `results`: outputs rebuilt, `TimeResponseData`;
* `batch`: variants integrated together;
* `loop`: `numpy_loop` and the `NumpyLoop` facade.
"""

from systems import lazy
from systems.simulation.numpy_path.loop import NumpyLoop, numpy_loop
from systems.simulation.numpy_path.stepping import (
    SOLVE_IVP_ONLY,
    with_step_check,
)

__all__ = ['numpy_loop', 'NumpyLoop', 'with_step_check', 'SOLVE_IVP_ONLY']

__getattr__ = lazy.attributes(__name__)
