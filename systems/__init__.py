"""Closed loops, parameter sets, simulation and metrics for the arm."""

from .comparisons import (
    COMPARISON_NAMES,
    comparison_loops,
    feedforward_pid_loop,
)
from .dispatch import IncompleteSweepError, MeasureError
from .disturbances import payload_change, simulate_with_change
from .errors import (
    AlgebraicLoopError,
    DivergenceError,
    FeedthroughError,
    SignalError,
    SimulationError,
    UnknownNameError,
)
from .executors import RayExecutor
from .fingerprint import FingerprintError
from .initial import initial_state
from .linear import linearize_loop, loop_gain, rest_point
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
from .records import load_records, to_dataframe
from .scenarios import PAPER_HOLD, PAPER_SETPOINTS, setpoint_steps
from .simulation import (
    DEFAULT_SOLVER,
    DEFAULT_TOLERANCES,
    simulate,
    simulate_batch,
    takes_estimates,
    validate_params,
)
from .store import StoreError
from .sweep import sweep
from .validation import check_loop
from .variations import (
    FACTORS,
    Variant,
    physical_grid,
    physical_variant,
    random_variants,
)
from .verify import verify
from .verify_report import VerifyReport
from .worst_case import WorstCase, worst_case

__all__ = [
    'UnknownNameError', 'SimulationError', 'DivergenceError',
    'AlgebraicLoopError', 'FeedthroughError', 'SignalError',
    'initial_state', 'check_loop',
    'MEASURED_SIGNALS', 'adaptive_loop', 'closed_loop', 'pid_loop',
    'feedforward_pid_loop', 'comparison_loops',
    'COMPARISON_NAMES', 'loop_gain', 'linearize_loop', 'rest_point',
    'NOMINAL_ESTIMATES', 'NOMINAL_GAINS', 'NOMINAL_PHYSICAL', 'NOMINAL_PLANT',
    'pid_gains', 'plant_parameters', 'DEFAULT_SOLVER', 'DEFAULT_TOLERANCES',
    'simulate', 'simulate_batch', 'validate_params', 'takes_estimates',
    'metrics',
    'move_metrics', 'split_moves', 'PAPER_HOLD', 'PAPER_SETPOINTS',
    'setpoint_steps', 'sweep', 'load_records', 'to_dataframe',
    'IncompleteSweepError', 'MeasureError', 'StoreError', 'FingerprintError',
    'RayExecutor', 'FACTORS', 'Variant', 'physical_variant',
    'physical_grid', 'random_variants', 'payload_change',
    'simulate_with_change', 'verify', 'VerifyReport', 'worst_case',
    'WorstCase',
]
