"""Closed loops, parameter sets, simulation and metrics for the arm."""

from .disturbances import payload_change, simulate_with_change
from .errors import DivergenceError, SimulationError, UnknownNameError
from .loops import MEASURED_SIGNALS, adaptive_loop, closed_loop, pid_loop
from .metrics import metrics, move_metrics, split_moves
from .parameters import (
    NOMINAL_ESTIMATES,
    NOMINAL_GAINS,
    NOMINAL_PHYSICAL,
    NOMINAL_PLANT,
    pid_gains,
    plant_parameters,
)
from .scenarios import PAPER_HOLD, PAPER_SETPOINTS, setpoint_steps
from .simulation import (
    DEFAULT_SOLVER,
    DEFAULT_TOLERANCES,
    simulate,
    simulate_batch,
    takes_estimates,
    validate_params,
)
from .sweep import read_csv, records_to_rows, sweep, to_dataframe, write_csv
from .variations import (
    FACTORS,
    Variant,
    physical_grid,
    physical_variant,
    random_variants,
)

__all__ = [
    'UnknownNameError', 'SimulationError', 'DivergenceError',
    'MEASURED_SIGNALS', 'adaptive_loop', 'closed_loop', 'pid_loop',
    'NOMINAL_ESTIMATES', 'NOMINAL_GAINS', 'NOMINAL_PHYSICAL', 'NOMINAL_PLANT',
    'pid_gains', 'plant_parameters', 'DEFAULT_SOLVER', 'DEFAULT_TOLERANCES',
    'simulate', 'simulate_batch', 'validate_params', 'takes_estimates',
    'metrics',
    'move_metrics', 'split_moves', 'PAPER_HOLD', 'PAPER_SETPOINTS',
    'setpoint_steps', 'sweep', 'records_to_rows', 'write_csv', 'read_csv',
    'to_dataframe', 'FACTORS', 'Variant', 'physical_variant',
    'physical_grid', 'random_variants', 'payload_change',
    'simulate_with_change',
]
