"""The toolbox's face: closed loops, simulation, sweeps and requirements.

Every name here is the public name of what its room defines (see the
README's table of rooms); no name here is also one of the package's
modules, so that ``systems.verify`` is always the function and the rooms
are read as ``systems.requirements``, ``systems.studies.paper``, ...
(imported when first read, `systems.lazy`).

The face is lazy (the Scientific Python ecosystem's SPEC 1): a name is
imported from its room when it is first read, so that ``import systems``
costs nothing and the ``interlaced`` command answers ``--help`` at once.
`dir(systems)` lists every public name.

Rooms, from the bottom: `errors`, `loops`, `simulation`, `analysis`,
`requirements`, `sweeps`, `studies`, `figures`, `widgets`, `cli`.
"""

import importlib.metadata

from systems import lazy

try:
    #: The installed toolbox's version (None where it is not installed).
    __version__ = importlib.metadata.version('interlaced')
except importlib.metadata.PackageNotFoundError:
    __version__ = None

#: Each public name of the face, by the module that defines it.
_NAMES = {
    'systems.analysis.linear': ('loop_gain', 'linearize_loop', 'rest_point'),
    'systems.analysis.metrics': ('metrics', 'move_metrics', 'split_moves'),
    'systems.errors': ('UnknownNameError', 'SimulationError',
        'DivergenceError', 'AlgebraicLoopError', 'FeedthroughError',
        'SignalError', 'IncompleteSweepError', 'MeasureError', 'StoreError',
        'FingerprintError', 'ScalarKernelError', 'StoppedSweep'),
    'systems.loops.builders': ('MEASURED_SIGNALS', 'adaptive_loop',
        'closed_loop', 'pid_loop'),
    'systems.loops.digital': ('computation_delay',),
    'systems.loops.checks': ('check_loop', 'validate_params'),
    'systems.loops.comparisons': ('feedforward_pid_loop', 'comparison_loops',
        'COMPARISON_NAMES'),
    'systems.loops.initial': ('initial_state', 'takes_estimates'),
    'systems.loops.parameters': ('NOMINAL_ESTIMATES', 'NOMINAL_GAINS',
        'NOMINAL_PHYSICAL', 'NOMINAL_PLANT', 'pid_gains', 'plant_parameters'),
    'systems.loops.scenarios': ('PAPER_HOLD', 'PAPER_SETPOINTS',
        'setpoint_steps'),
    'systems.loops.variations': ('FACTORS', 'Variant', 'physical_variant',
        'physical_grid', 'random_variants'),
    'systems.requirements.report': ('VerifyReport',),
    'systems.requirements.verification': ('verify',),
    'systems.requirements.worst_plant': ('worst_case', 'WorstCase'),
    'systems.simulation.changes': ('payload_change', 'simulate_with_change'),
    'systems.simulation.options': ('DEFAULT_SOLVER', 'DEFAULT_TOLERANCES',
        'SimulationOptions'),
    'systems.simulation.simulator': ('simulate', 'simulate_batch'),
    'systems.sweeps.executors': ('RayExecutor',),
    'systems.sweeps.records': ('load_records', 'to_dataframe'),
    'systems.sweeps.sweep': ('sweep',),
}

__all__ = [name for names in _NAMES.values() for name in names]

__getattr__, __dir__ = lazy.face(__name__, _NAMES)

# ``python -m systems.verify``: the drive check, on your loop (--loop) or
# the toolbox's; ``systems.verify`` stays the function.
lazy.commands(__name__, {'verify': 'systems.studies.drive_check'})
