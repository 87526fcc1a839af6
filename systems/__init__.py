"""Closed loops, parameter sets, simulation and metrics for the arm."""

from .errors import UnknownNameError
from .loops import MEASURED_SIGNALS, adaptive_loop, closed_loop, pid_loop
from .parameters import (
                         NOMINAL_ESTIMATES,
                         NOMINAL_GAINS,
                         NOMINAL_PHYSICAL,
                         NOMINAL_PLANT,
                         pid_gains,
                         plant_parameters,
)
from .simulation import DEFAULT_SOLVER, DEFAULT_TOLERANCES, simulate

__all__ = ['UnknownNameError', 'MEASURED_SIGNALS', 'adaptive_loop',
           'closed_loop', 'pid_loop', 'NOMINAL_ESTIMATES', 'NOMINAL_GAINS',
           'NOMINAL_PHYSICAL', 'NOMINAL_PLANT', 'pid_gains',
           'plant_parameters', 'DEFAULT_SOLVER', 'DEFAULT_TOLERANCES',
           'simulate']
