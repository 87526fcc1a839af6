"""Closed loops, parameter sets, simulation and metrics for the arm."""

from .errors import UnknownNameError
from .loops import MEASURED_SIGNALS, adaptive_loop, closed_loop, pid_loop
from .metrics import metrics
from .parameters import (
                         NOMINAL_ESTIMATES,
                         NOMINAL_GAINS,
                         NOMINAL_PHYSICAL,
                         NOMINAL_PLANT,
                         pid_gains,
                         plant_parameters,
)
from .scenarios import PAPER_HOLD, PAPER_SETPOINTS, setpoint_steps
from .simulation import DEFAULT_SOLVER, DEFAULT_TOLERANCES, simulate

__all__ = ['UnknownNameError', 'MEASURED_SIGNALS', 'adaptive_loop',
           'closed_loop', 'pid_loop', 'NOMINAL_ESTIMATES', 'NOMINAL_GAINS',
           'NOMINAL_PHYSICAL', 'NOMINAL_PLANT', 'pid_gains',
           'plant_parameters', 'DEFAULT_SOLVER', 'DEFAULT_TOLERANCES',
           'simulate', 'metrics', 'PAPER_HOLD', 'PAPER_SETPOINTS',
           'setpoint_steps']
